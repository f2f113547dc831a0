"""Robot target files (CSV): desired flange poses in, corrected joint and Cartesian targets out.

Poses are rows of position ``x, y, z`` (mm) and quaternion ``qx, qy, qz, qw`` (x, y, z, w) of the
flange {E} in the robot base {B}, i.e. ``T_B_E``. A header row names the columns; optional:

* ``id``;
* the taught joint readings ``q1 … qn`` (rad, all or none): their arm configuration is kept;
* for a target taught as a pose only, its configuration: ABB confdata ``cf1, cf4, cf6, cfx``
  (integers, all four or none; cfx 0–7 is the branch, cf1/cf4/cf6 the quadrants of axes 1, 4, 6)
  and/or a ``branch`` id 0–7 (see :mod:`libcal.kinematics._configuration`). Where both are given
  they must agree.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from libcal import FloatArray
from libcal.export import CorrectedTargets
from services.io._errors import DocumentError
from services.io._files import read_user_text, write_text

POSE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "qx", "qy", "qz", "qw")

#: ABB confdata columns of a target file (all four or none).
CONFDATA_COLUMNS: tuple[str, ...] = ("cf1", "cf4", "cf6", "cfx")

#: A quaternion whose norm differs from 1 by more than this is refused, not normalised.
QUATERNION_NORM_TOL = 1e-4


@dataclass(frozen=True, eq=False)
class TargetPoses:
    """Desired flange poses read from a CSV file.

    Attributes
    ----------
    ids : N row names (the ``id`` column, or ``t000``, ``t001``, …).
    lines : N line numbers of the rows in the file (the header is line 1).
    T_B_E : (N, 4, 4) desired flange poses in {B}, mm.
    q_near : (N, n) taught joint readings, rad, or None.
    branch : (N,) int taught branch ids 0–7 (from ``branch`` or ``cfx``), or None.
    quadrants : (N, 3) int taught ABB quadrants cf1, cf4, cf6, or None.
    """

    ids: tuple[str, ...]
    lines: tuple[int, ...]
    T_B_E: FloatArray
    q_near: FloatArray | None
    branch: np.ndarray | None = None
    quadrants: np.ndarray | None = None


def poses_from_xyz_quat(xyz: FloatArray, quat_xyzw: FloatArray) -> FloatArray:
    """Transforms ``(N, 4, 4)`` from positions ``(N, 3)`` mm and unit quaternions ``(N, 4)`` (x, y, z, w)."""
    from scipy.spatial.transform import Rotation  # as in libcal.frames: 0.3 s, only when used

    T = np.tile(np.eye(4), (len(xyz), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(quat_xyzw).as_matrix()
    T[:, :3, 3] = xyz
    return T


def poses_to_xyz_quat(T: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Positions ``(N, 3)`` mm and quaternions ``(N, 4)`` (x, y, z, w; w ≥ 0) of transforms ``(N, 4, 4)``."""
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(T[:, :3, :3]).as_quat()
    quat *= np.where(quat[:, 3:] < 0, -1.0, 1.0)
    return np.asarray(T[:, :3, 3]), np.asarray(quat)


def _number(path: Path, line: int, column: str, text: str | None) -> float:
    try:
        value = float(text if text is not None else "")
    except ValueError:
        raise DocumentError(path, f"line {line}, column {column}: not a number ({text!r})") from None
    if not np.isfinite(value):
        raise DocumentError(path, f"line {line}, column {column}: not finite ({text!r})")
    return value


def _integer(
    path: Path, line: int, column: str, text: str | None, lo: int | None = None, hi: int | None = None
) -> int:
    try:
        value = int((text or "").strip())
    except ValueError:
        raise DocumentError(path, f"line {line}, column {column}: not an integer ({text!r})") from None
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise DocumentError(path, f"line {line}, column {column}: {value} is outside {lo}..{hi}")
    return value


def read_targets(path: Path, n_joints: int) -> TargetPoses:
    """Read the target CSV ``path`` for a robot of ``n_joints`` joints.

    Raises
    ------
    DocumentError
        Naming the file, the line and the column: no such file, a missing column, a value that is
        not a number, a quaternion that is not of unit norm, a branch or cfx outside 0–7 or the two
        disagreeing, some but not all of cf1, cf4, cf6, cfx, no rows.
    """
    text = read_user_text(path, "utf-8")
    reader = csv.DictReader(io.StringIO(text, newline=""), skipinitialspace=True)
    header = [h.strip() for h in reader.fieldnames or []]
    reader.fieldnames = header
    missing = [c for c in POSE_COLUMNS if c not in header]
    if missing:
        raise DocumentError(path, f"line 1: missing column{'s' * (len(missing) > 1)} {', '.join(missing)}")
    seed_cols = [f"q{j + 1}" for j in range(n_joints)]
    given = [c for c in seed_cols if c in header]
    if given and len(given) != n_joints:
        raise DocumentError(path, f"line 1: seed joint columns must be all of {', '.join(seed_cols)} or none")
    conf_given = [c for c in CONFDATA_COLUMNS if c in header]
    if conf_given and len(conf_given) != len(CONFDATA_COLUMNS):
        raise DocumentError(
            path, f"line 1: confdata columns must be all of {', '.join(CONFDATA_COLUMNS)} or none"
        )
    has_branch = "branch" in header
    ids: list[str] = []
    lines: list[int] = []
    poses: list[list[float]] = []
    seeds: list[list[float]] = []
    branches: list[int] = []
    quadrants: list[list[int]] = []
    for k, row in enumerate(reader):
        line = reader.line_num
        values = [_number(path, line, c, row.get(c)) for c in POSE_COLUMNS]
        norm = float(np.linalg.norm(values[3:]))
        if abs(norm - 1.0) > QUATERNION_NORM_TOL:
            raise DocumentError(
                path,
                f"line {line}, columns qx..qw: quaternion norm {norm:.6g} is not 1 (±{QUATERNION_NORM_TOL})",
            )
        poses.append(values)
        seeds.append([_number(path, line, c, row.get(c)) for c in given])
        if conf_given:
            quadrants.append([_integer(path, line, c, row.get(c)) for c in CONFDATA_COLUMNS[:3]])
            cfx = _integer(path, line, "cfx", row.get("cfx"), 0, 7)
        if has_branch:
            b = _integer(path, line, "branch", row.get("branch"), 0, 7)
            if conf_given and b != cfx:
                raise DocumentError(path, f"line {line}, column branch: {b} disagrees with cfx {cfx}")
        if conf_given or has_branch:
            branches.append(cfx if conf_given else b)
        ids.append((row.get("id") or "").strip() or f"t{k:03d}")
        lines.append(line)
    if not poses:
        raise DocumentError(path, "no target rows")
    arr = np.array(poses)
    return TargetPoses(
        ids=tuple(ids),
        lines=tuple(lines),
        T_B_E=poses_from_xyz_quat(arr[:, :3], arr[:, 3:] / np.linalg.norm(arr[:, 3:], axis=1, keepdims=True)),
        q_near=np.array(seeds) if given else None,
        branch=np.array(branches, dtype=np.int64) if branches else None,
        quadrants=np.array(quadrants, dtype=np.int64) if quadrants else None,
    )


def _fmt(values: Sequence[float]) -> list[str]:
    return [repr(float(v)) for v in values]


def corrected_csv(ids: Sequence[str], corrected: CorrectedTargets, confdata: np.ndarray | None = None) -> str:
    """CSV text of corrected targets, one row per desired pose, in order.

    Columns: ``id, reachable, q1 … qn`` (joint targets on the calibrated model, rad), ``x, y, z,
    qx, qy, qz, qw`` (the same target as the controller's nominal model sees it: the Cartesian
    command, mm, in {B}), ``position_error_mm`` (flange distance left on the calibrated model),
    ``configuration`` (kept, free, changed, refused or unreachable), ``branch`` (0–7 of the
    corrected joints), ``cf1, cf4, cf6, cfx`` (their ABB confdata, when ``confdata`` ``(N, 4)`` is
    given) and ``change`` (what changes, or would change, from the taught configuration).
    Unreachable and refused rows keep their id, error and configuration but leave the targets
    empty: nothing is clipped and no configuration is changed silently.
    """
    n = corrected.q.shape[1]
    out = io.StringIO(newline="")
    writer = csv.writer(out, lineterminator="\n")
    conf_cols = list(CONFDATA_COLUMNS) if confdata is not None else []
    writer.writerow(
        [
            "id",
            "reachable",
            *(f"q{j + 1}" for j in range(n)),
            *POSE_COLUMNS,
            "position_error_mm",
            "configuration",
            "branch",
            *conf_cols,
            "change",
        ]
    )
    xyz, quat = poses_to_xyz_quat(corrected.T_B_E_command)
    for i, name in enumerate(ids):
        ok = bool(corrected.reachable[i])
        cells = [*_fmt(corrected.q[i]), *_fmt(xyz[i]), *_fmt(quat[i])] if ok else [""] * (n + 7)
        conf = [str(int(v)) for v in confdata[i]] if confdata is not None and ok else [""] * len(conf_cols)
        branch = str(int(corrected.branch[i])) if ok and corrected.branch[i] >= 0 else ""
        writer.writerow(
            [
                name,
                str(ok).lower(),
                *cells,
                repr(float(corrected.position_error[i])),
                corrected.configuration[i],
                branch,
                *conf,
                corrected.change[i],
            ]
        )
    return out.getvalue()


def write_corrected(
    path: Path, ids: Sequence[str], corrected: CorrectedTargets, confdata: np.ndarray | None = None
) -> None:
    """Write :func:`corrected_csv` to ``path`` atomically."""
    write_text(path, corrected_csv(ids, corrected, confdata))
