"""``python -m services.scanner_adapter``: a scanner on the bus (``scanner/scan`` queryable).

The simulated scanner asks the robot adapter where the robot is (``robot/state``) for every scan
and scans what the request's ``target`` says the robot holds: the sphere, or the blade. The
export-folder scanner writes the robot's pose into each trigger; the profiles scanner has the robot
adapter sweep about the pose (``robot/sweep``) while it records, and assembles the sweep at the
robot's reported flange pose.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import zenoh

from libcal.simulation import BladeScanner, clamp_fixture, random_clamping
from schemas.motion import RobotState, StateRequest, SweepReply, SweepRequest
from schemas.scan import ScanRequest
from schemas.topics import Topics
from services.bus import BusError, Frame, Refused, Route, ServiceHost, bus_session, request
from services.bus.rpc import Reply
from services.cell.blades import named_blade
from services.cell.simulated import simulated_cell
from services.config import startup
from services.robot_adapter.egm import EgmReceiver
from services.scanner_adapter.export_folder import ExportFolderScanner
from services.scanner_adapter.handlers import ReplayScanner, blade_scan, scan_reply, seen_cell, sphere_scan
from services.scanner_adapter.profiles import (
    ProfileScanner,
    ProfileSource,
    SimulatedProfiler,
    sweep_amplitude,
)
from services.scanner_adapter.settings import ScannerAdapterSettings


def _robot_pose(
    session: zenoh.Session, topics: Topics, settings: ScannerAdapterSettings, rid: str
) -> RobotState:
    return request(
        session, topics.robot_state, StateRequest(request_id=rid), (RobotState,), settings.request_timeout_s
    ).message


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
        state = _robot_pose(session, topics, settings, req.request_id)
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


def _export_folder(session: zenoh.Session, topics: Topics, settings: ScannerAdapterSettings) -> Any:
    assert settings.scanner_export_dir is not None  # the settings validator guarantees it
    scanner = ExportFolderScanner(settings.scanner_export_dir, settings.scanner_export_timeout_s)

    def scan(frame: Frame[Any]) -> Reply:
        req: ScanRequest = frame.message
        state = _robot_pose(session, topics, settings, req.request_id)
        points, name = scanner.scan(req.request_id, {"q": list(state.q), "T_B_E": state.T_B_E})
        return scan_reply(req, f"export-folder:{name}"), {"points": points}

    return scan


def _profiles(
    session: zenoh.Session, topics: Topics, settings: ScannerAdapterSettings, egm: EgmReceiver
) -> Any:
    true, nominal = simulated_cell(settings)
    rng = np.random.default_rng(settings.scanner_seed)
    offset = settings.scanner_profiler_clock_offset_s
    swing = settings.scanner_profiler_swing
    fixed = (
        None
        if swing is None
        else SimulatedProfiler(
            true.robot, true, np.asarray(swing[0]), np.asarray(swing[1]), swing[2], swing[3], offset, rng
        )
    )
    scanner = ProfileScanner(
        egm,
        fixed,
        nominal.T_S_B,
        rng,
        sweep_s=settings.scanner_sweep_s,
        latency=settings.scanner_latency_s,
    )

    def robot_sweep(req: ScanRequest, state: RobotState) -> ProfileSource:
        """Have the robot sweep about ``state``; the profiler that saw it."""
        q_ref = np.asarray(state.q)
        dq = sweep_amplitude(nominal, q_ref, settings.scanner_sweep_reach_mm)
        message = SweepRequest(request_id=req.request_id, dq=tuple(dq), duration_s=settings.scanner_sweep_s)
        try:
            reply: SweepReply = request(
                session,
                topics.robot_sweep,
                message,
                (SweepReply,),
                settings.scanner_sweep_s + settings.request_timeout_s,
            ).message
        except BusError as exc:
            raise Refused(f"profiles: the robot's sweep failed: {exc}") from exc
        seen, started = seen_cell(state, true), reply.started.timestamp()
        return SimulatedProfiler(
            seen.robot, seen, q_ref, dq, reply.duration_s, started, offset, rng, once=True
        )

    def scan(frame: Frame[Any]) -> Reply:
        req: ScanRequest = frame.message
        state = _robot_pose(session, topics, settings, req.request_id)
        if state.T_B_E is None:
            raise Refused("profiles: the robot reports no flange pose to assemble the sweep at")
        sweep = None if fixed is not None else (lambda: robot_sweep(req, state))
        result = scanner.scan(np.asarray(state.T_B_E), sweep)
        return scan_reply(req, result.source), {"points": result.points}

    return scan


def main() -> None:
    """Serve ``scanner/scan`` until SIGTERM."""
    settings = startup(ScannerAdapterSettings, "scanner_adapter")
    topics = Topics(settings.cell_id)
    with bus_session(settings) as session, ServiceHost(session, topics, "scanner_adapter") as host:
        mode = settings.scanner_mode
        if mode == "profiles":
            with EgmReceiver(
                settings.scanner_egm_host,
                settings.scanner_egm_port,
                max_delay=settings.scanner_egm_max_delay_s,
            ) as egm:
                host.serve(
                    Route(topics.scanner_scan, (ScanRequest,), _profiles(session, topics, settings, egm))
                )
                host.wait()
            return
        if mode == "export-folder":
            scan = _export_folder(session, topics, settings)
        else:
            scan = _simulated(session, topics, settings) if mode == "simulated" else _replay(settings)
        host.serve(Route(topics.scanner_scan, (ScanRequest,), scan))
        host.wait()


if __name__ == "__main__":
    main()
