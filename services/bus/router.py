"""``python -m services.bus.router CONFIG``: a Zenoh router in this process, for a local secure cell.

``CONFIG`` is a JSON router configuration (:func:`services.bus.acl.loopback_router_config`: the
deployment's access-control policy, username/password from a dictionary file). It routes until
SIGTERM or SIGINT, then closes under a deadline. The services, the gateway and the operator's
commands join it as authenticated clients.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from pathlib import Path
from types import FrameType

import zenoh

from services.bus.session import close_session
from services.logs import setup_logging

log = logging.getLogger(__name__)


def main(argv: list[str] | None = None) -> None:
    """Route until SIGTERM; exit 2 with one line if the configuration cannot be used."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    args = parser.parse_args(argv)
    setup_logging("WARNING", "auto")
    try:
        conf = zenoh.Config.from_json5(json.dumps(json.loads(args.config.read_text(encoding="utf-8"))))
        session = zenoh.open(conf)
    except (OSError, ValueError, zenoh.ZError) as exc:
        print(f"grindcell bus router: {args.config}: {str(exc).splitlines()[0]}", file=sys.stderr)
        raise SystemExit(2) from None
    stopping = threading.Event()

    def stop(signum: int, frame: FrameType | None) -> None:
        stopping.set()

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    while not stopping.wait(0.5):
        continue
    close_session(session, 2.0)


if __name__ == "__main__":
    main()
