"""``python -m emulators.abb_rws --version rws1|rws2``: serve until stdin closes or SIGTERM.

The simulated robot comes from the robot adapter's settings (``GRINDCELL_ROBOT_*``: model,
set-up, truth seed, seed, repeatability, time scale), so it is the robot the simulated adapter
would have. Once listening it prints one JSON line to stdout — ``{"ready": true, "url":
"abb-rws1://127.0.0.1:PORT", "ca": …}`` (``ca``: the self-signed certificate, RWS 2.0) — then
reads switches from stdin, one a line (see :meth:`Controller.command`), answering ``ok <switch>``
or ``error <why>``.

``--egm HOST:PORT`` streams the simulated robot's motion (moves and sweeps) as the controller's
EGM feedback to that UDP address, as a real controller configured per ``docs/scanners.md`` does
(``EgmSender`` of the robot adapter, ``--egm-rate`` Hz, ``--egm-clock-offset`` s: the
controller's clock minus this host's).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
import threading
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from emulators.abb_rws.controller import Controller
from emulators.abb_rws.server import EmulatorServer
from emulators.abb_rws.tls import self_signed
from services.cell.simulated import simulated_cell
from services.robot_adapter.driver import SimulatedRobot
from services.robot_adapter.egm.sender import EgmSender
from services.robot_adapter.settings import RobotAdapterSettings


def _exit(signum: int, frame: object) -> None:
    raise SystemExit(0)


def _udp_target(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def main(argv: list[str] | None = None) -> None:
    """Parse, start the RAPID task and the server, print readiness, obey switches."""
    parser = argparse.ArgumentParser(prog="python -m emulators.abb_rws", description=__doc__.split("\n")[0])
    parser.add_argument("--version", choices=("rws1", "rws2"), required=True)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0, help="0: the system picks (printed)")
    parser.add_argument("--user", default="Default User")
    parser.add_argument("--password", default="robotics")
    parser.add_argument("--switch", action="append", default=[], help="a switch applied at start")
    parser.add_argument("--egm", type=_udp_target, help="HOST:PORT to stream EGM feedback to")
    parser.add_argument("--egm-rate", type=float, default=250.0, help="Hz")
    parser.add_argument("--egm-clock-offset", type=float, default=0.0, help="s")
    args = parser.parse_args(argv)

    settings = RobotAdapterSettings()
    true, nominal = simulated_cell(settings)
    robot = SimulatedRobot(
        true,
        nominal,
        np.random.default_rng(settings.robot_seed),
        speed=settings.robot_speed,
        time_scale=settings.robot_time_scale,
        repeatability=settings.robot_repeatability,
    )
    controller = Controller(robot)
    for word in args.switch:
        controller.command(word)
    server = EmulatorServer((args.host, args.port), args.version, controller, args.user, args.password)
    with tempfile.TemporaryDirectory(prefix="rws-emulator-") as tmp, ExitStack() as stack:
        if args.egm is not None:
            stack.enter_context(
                EgmSender(args.egm, robot.read, rate=args.egm_rate, clock_offset=args.egm_clock_offset)
            )
        ca = None
        if args.version == "rws2":
            cert, context = self_signed(Path(tmp))
            server.socket = context.wrap_socket(server.socket, server_side=True)
            ca = str(cert)
        controller.start()
        threading.Thread(target=server.serve_forever, daemon=True).start()
        signal.signal(signal.SIGTERM, _exit)
        port = server.server_address[1]
        print(
            json.dumps({"ready": True, "url": f"abb-{args.version}://{args.host}:{port}", "ca": ca}),
            flush=True,
        )
        try:
            for line in sys.stdin:
                if not line.strip():
                    continue
                try:
                    print(f"ok {controller.command(line.strip())}", flush=True)
                except ValueError as exc:
                    print(f"error {exc}", flush=True)
        finally:
            controller.stop()
            server.shutdown()


if __name__ == "__main__":
    main()
