"""Scanner handlers: simulate the scan of the sphere or blade the robot holds, or replay recorded clouds."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from libcal import CellModel
from libcal.blade import Blade, Mesh
from libcal.frames import invert
from libcal.kinematics import forward_kinematics
from libcal.simulation import BladeScanner, scan_area, scan_blade
from schemas.motion import RobotState
from schemas.scan import ScanReply, ScanRequest
from services.bus import Refused
from services.io import DocumentError
from services.io.pointclouds import CLOUD_SUFFIXES, read_cloud

#: File types the replay scanner reads.


def _true_flange(state: RobotState) -> np.ndarray:
    """The robot's true flange pose ``T_B_E`` (4, 4), or :class:`Refused` when it reports none."""
    if state.simulated_T_B_E is None:
        raise Refused(
            "the robot reports no simulated flange pose: the simulated scanner needs the simulated robot"
        )
    return np.asarray(state.simulated_T_B_E)


def sphere_scan(
    state: RobotState, true: CellModel, rng: np.random.Generator, pitch_scale: float
) -> np.ndarray:
    """The area scan ``(M, 3)`` float32 mm in {S} of the criterion sphere at the robot's true pose.

    The sphere centre is ``T_S_B · T_B_E,true · c_E``; the stem points from it to the flange.

    Raises
    ------
    Refused
        The robot reports no simulated truth (a simulated scanner needs the simulated robot).
    """
    T_S_E = true.T_S_B @ _true_flange(state)
    centre = T_S_E[:3, :3] @ true.c_E + T_S_E[:3, 3]
    stem = T_S_E[:3, 3] - centre
    cloud = scan_area(centre, stem / np.linalg.norm(stem), rng, pitch_scale=pitch_scale)
    return np.asarray(cloud.points, dtype=np.float32)


def seen_cell(state: RobotState, true: CellModel) -> CellModel:
    """The true cell as the scanner sees it at ``state``: the robot's repeatability scatter (its
    true flange pose minus the true kinematics at the joint readings) folded into ``T_S_B``, so
    the true kinematics at ``state.q`` put the flange exactly where the simulated robot has it.

    Raises
    ------
    Refused
        The robot reports no simulated truth (a simulated scanner needs the simulated robot).
    """
    q = np.asarray(state.q, dtype=np.float64)[None]
    scatter = _true_flange(state) @ invert(forward_kinematics(true.robot, q)[0])
    return CellModel(robot=true.robot, T_S_B=true.T_S_B @ scatter, c_E=true.c_E)


def blade_scan(
    state: RobotState,
    true: CellModel,
    blade: Blade,
    T_E_W: np.ndarray,
    fixture_E: Mesh,
    scanner: BladeScanner,
    rng: np.random.Generator,
) -> np.ndarray:
    """The ray-cast scan ``(M, 3)`` float32 mm in {S} of the clamped blade at the robot's true pose.

    ``T_E_W`` (4, 4) is the blade's true clamping, ``fixture_E`` the clamping fixture in {E}
    (clutter). ``libcal.simulation.scan_blade`` places the flange by the true kinematics at the
    joint readings; the robot's repeatability scatter (its true pose minus that) is folded into
    the scanner pose, so the scan sees the flange exactly where the simulated robot has it.

    Raises
    ------
    Refused
        The robot reports no simulated truth (a simulated scanner needs the simulated robot).
    """
    q = np.asarray(state.q, dtype=np.float64)[None]
    scan = scan_blade(seen_cell(state, true), q, blade.mesh, T_E_W, rng, scanner=scanner, fixture_E=fixture_E)
    return np.asarray(scan.points_S, dtype=np.float32)


class ReplayScanner:
    """Replays the cloud files of a folder in name order, one per request: every format of
    :func:`services.io.read_cloud` (PLY, PCD, E57, NPY, XYZ/CSV/TXT; mm, in {S})."""

    def __init__(self, folder: Path) -> None:
        files: Sequence[Path] = sorted(p for p in folder.iterdir() if p.suffix.lower() in CLOUD_SUFFIXES)
        if not files:
            raise ValueError(f"{folder}: no {'/'.join(CLOUD_SUFFIXES)} files to replay")
        self._files = list(files)
        self._next = 0
        self._lock = threading.Lock()

    def next(self) -> tuple[np.ndarray, str]:
        """The next cloud ``(M, 3)`` float32 and its file name; :class:`Refused` when all are used."""
        with self._lock:
            if self._next >= len(self._files):
                raise Refused(f"replay: all {len(self._files)} files have been sent")
            path = self._files[self._next]
            self._next += 1
        try:
            points = read_cloud(path)
        except DocumentError as exc:  # this request fails with the file's problem; the next may not
            raise Refused(f"replay: {exc}") from exc
        return np.asarray(points, dtype=np.float32), path.name


def scan_reply(request: ScanRequest, source: str) -> ScanReply:
    """The reply header of a scan taken now."""
    return ScanReply(request_id=request.request_id, source=source, acquired=datetime.now(UTC))
