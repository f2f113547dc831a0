"""``python -m services.scanner_adapter``: a scanner on the bus (``scanner/scan`` queryable).

The simulated scanner asks the robot adapter where the robot is (``robot/state``) for every scan
and scans what the request's ``target`` says the robot holds: the sphere, or the blade.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import zenoh

from libcal.simulation import BladeScanner, clamp_fixture, random_clamping
from schemas.motion import RobotState, StateRequest
from schemas.scan import ScanRequest
from schemas.topics import Topics
from services.bus import Frame, Route, ServiceHost, bus_session, request
from services.bus.rpc import Reply
from services.cell.blades import named_blade
from services.cell.simulated import simulated_cell
from services.config import startup
from services.scanner_adapter.handlers import ReplayScanner, blade_scan, scan_reply, sphere_scan
from services.scanner_adapter.settings import ScannerAdapterSettings


def _simulated(session: zenoh.Session, topics: Topics, settings: ScannerAdapterSettings) -> Any:
    true, _ = simulated_cell(settings)
    from libcal.path import nominal_blade_clamping  # libcal.path is heavy: loaded by the service only

    rng = np.random.default_rng(settings.scanner_seed)
    blade = named_blade(settings.scanner_blade, settings)
    T_E_W = random_clamping(nominal_blade_clamping(), np.random.default_rng(settings.scanner_clamping_seed))
    fixture = clamp_fixture(blade.spec)
    scanner = BladeScanner(n_x=settings.scanner_blade_rays[0], n_y=settings.scanner_blade_rays[1])

    def scan(frame: Frame[Any]) -> Reply:
        req: ScanRequest = frame.message
        state = request(
            session,
            topics.robot_state,
            StateRequest(request_id=req.request_id),
            (RobotState,),
            settings.request_timeout_s,
        ).message
        if req.target == "blade":
            points = blade_scan(state, true, blade, T_E_W, fixture, scanner, rng)
            return scan_reply(req, f"simulated:blade:{blade.spec.name}"), {"points": points}
        points = sphere_scan(state, true, rng, req.pitch_scale or settings.scanner_pitch_scale)
        return scan_reply(req, "simulated:sphere"), {"points": points}

    return scan


def _replay(settings: ScannerAdapterSettings) -> Any:
    assert settings.scanner_replay_dir is not None  # the settings validator guarantees it
    scanner = ReplayScanner(settings.scanner_replay_dir)

    def scan(frame: Frame[Any]) -> Reply:
        points, name = scanner.next()
        return scan_reply(frame.message, f"replay:{name}"), {"points": points}

    return scan


def main() -> None:
    """Serve ``scanner/scan`` until SIGTERM."""
    settings = startup(ScannerAdapterSettings, "scanner_adapter")
    topics = Topics(settings.cell_id)
    with bus_session(settings) as session, ServiceHost(session, topics, "scanner_adapter") as host:
        simulated = settings.scanner_mode == "simulated"
        scan = _simulated(session, topics, settings) if simulated else _replay(settings)
        host.serve(Route(topics.scanner_scan, (ScanRequest,), scan))
        host.wait()


if __name__ == "__main__":
    main()
