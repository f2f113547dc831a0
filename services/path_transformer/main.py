"""``python -m services.path_transformer``: blade registration and path transformation on the bus.

Serves ``path/transform``, one request at a time; a request that scans drives the robot and
scanner adapters through ``robot/move``, ``robot/state`` and ``scanner/scan`` (target ``blade``).
"""

from __future__ import annotations

from typing import Any

from schemas.path_transform import PathTransformRequest
from schemas.topics import Topics
from services.bus import Frame, Route, ServiceHost, bus_session
from services.bus.rpc import Reply
from services.cell.remote import BusCell
from services.config import startup
from services.path_transformer.handlers import ModelCache, PathTransformer
from services.path_transformer.settings import PathTransformerSettings
from services.store import CalibrationStore, data_dir


def main() -> None:
    """Serve path transforms until SIGTERM; a scan in progress is cancelled on the way out."""
    settings = startup(PathTransformerSettings, "path_transformer")
    topics = Topics(settings.cell_id)
    with bus_session(settings) as session, ServiceHost(session, topics, "path_transformer") as host:
        cell = BusCell(
            session,
            topics,
            "transform",
            move_timeout_s=settings.transformer_move_timeout_s,
            state_timeout_s=settings.request_timeout_s,
            scan_timeout_s=settings.transformer_scan_timeout_s,
        )
        transformer = PathTransformer(
            settings,
            CalibrationStore(data_dir(settings.data_dir)),
            ModelCache(settings.transformer_model_spacing, settings.transformer_model_seed),
            cell,
        )

        def handle(frame: Frame[Any]) -> Reply:
            return transformer.handle(frame.message, frame.arrays)

        host.serve(Route(topics.path_transform, (PathTransformRequest,), handle))
        host.wait()
        cell.cancel.cancel()


if __name__ == "__main__":
    main()
