"""Robot models from what a user has: a vendor table → a robot; what a robot is and what a
sphere-centre calibration of it can identify. Plain functions over libcal; no files, no printing."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from libcal import CellModel, FloatArray, RobotModel
from libcal.frames import euler_xyz_deg_to_matrix, make_transform
from libcal.identification import choose_parameters
from libcal.kinematics import (
    has_spherical_wrist_layout,
    link_frames,
    sphere_centre_jacobian,
    standard_to_modified_dh,
)
from libcal.planning import uniform_joint_poses
from services.io._robot_table import ANGLE_SCALE, LENGTH_SCALE, AngleUnit, LengthUnit, RobotTable

Convention = Literal["standard", "modified"]
CONVENTIONS: tuple[Convention, ...] = ("standard", "modified")

#: Reach outside this range (mm) is not an industrial robot's: a unit was probably declared wrongly.
PLAUSIBLE_REACH_MM = (150.0, 6000.0)
#: Readings sampled for the reach and for the identifiability analysis.
REACH_SAMPLES = 4000
IDENTIFIABILITY_POSES = 60
#: A generic cell for the identifiability analysis: the sphere off the flange axis, a scanner
#: turned against the base (its pose only rotates the rows; it cannot change what is identifiable).
GENERIC_C_E = np.array([12.0, -8.0, 150.0])
GENERIC_T_S_B = make_transform(
    euler_xyz_deg_to_matrix(np.array([-91.0, -8.0, -1.0])), np.array([-1000.0, 1500.0, 1500.0])
)


def robot_from_table(
    table: RobotTable,
    *,
    name: str,
    convention: Convention,
    source: str,
    repeatability_mm: float | None = None,
    rng: np.random.Generator,
) -> RobotModel:
    """The modified-DH robot of a vendor table (standard DH converted exactly).

    ``metadata`` records the source, the units the table was written in, the convention, the
    repeatability (if given) and the reach sampled from the model (mm).

    Raises
    ------
    ValueError
        A standard table whose last row has ``a_n`` or ``α_n`` ≠ 0 (naming the row), or an empty name.
    """
    if not name.strip():
        raise ValueError("name: the robot needs a name")
    if convention == "standard":
        m = standard_to_modified_dh(table.a, table.alpha, table.d, table.theta_offset)
        a, alpha, d = m.a, m.alpha, m.d
    else:
        a, alpha, d = table.a, table.alpha, table.d
    metadata: dict[str, Any] = {
        "source": source,
        "table": f"{convention} DH in {table.length_unit} and {table.angle_unit}",
    }
    if repeatability_mm is not None:
        metadata["repeatability_mm"] = float(repeatability_mm)
    robot = RobotModel(
        name=name,
        a=a,
        alpha=alpha,
        d=d,
        theta_offset=table.theta_offset,
        joint_limits=table.joint_limits,
        direction=table.direction,
        metadata=metadata,
    )
    return replace(robot, metadata={**metadata, "reach_mm": round(sampled_reach(robot, rng), 1)})


def sampled_reach(robot: RobotModel, rng: np.random.Generator, n: int = REACH_SAMPLES) -> float:
    """Largest distance mm from joint 1's axis over the zero reading and ``n`` readings drawn inside
    the limits (a lower bound of the reach, close for n in the thousands) — of the wrist centre
    for a spherical wrist (as KUKA, ABB and FANUC state reach), else of the flange origin."""
    q = np.vstack(
        [np.clip(np.zeros(robot.n_joints), *robot.joint_limits.T), uniform_joint_poses(robot, n, rng)]
    )
    frames = link_frames(robot, q)
    z1, o1 = frames[:, 1, :3, 2], frames[:, 1, :3, 3]
    r = frames[:, -1, :3, 3] - o1
    if spherical_wrist(robot):
        r = frames[:, -2, :3, 3] - o1  # frame n-1's origin is the wrist centre
    radial = r - np.sum(r * z1, axis=1)[:, None] * z1
    return float(np.max(np.linalg.norm(radial, axis=1)))


@dataclass(frozen=True)
class RobotCheck:
    """What a robot is, and what a sphere-centre calibration of it can identify.

    Attributes
    ----------
    reach_mm : sampled reach (``reach_point`` from joint 1's axis), mm.
    reach_point : ``"wrist centre"`` (spherical wrist) or ``"flange"``.
    stated_reach_mm : the file's ``metadata.reach_mm`` if any.
    spherical_wrist : the last three axes meet in one point.
    closed_form_ik : the layout :func:`libcal.kinematics.analytic_ik` solves.
    parallel_axes : consecutive joint pairs (1-based) whose axes are parallel.
    directions : per joint ±1.
    identified : parameter names a sphere-centre calibration estimates (generic cell).
    fixed : ``(name, reason)`` of the others.
    rank : of the identification Jacobian.
    warnings : implausible figures, each with the likely cause.
    """

    name: str
    n_joints: int
    reach_mm: float
    reach_point: str
    stated_reach_mm: float | None
    spherical_wrist: bool
    closed_form_ik: bool
    parallel_axes: tuple[tuple[int, int], ...]
    directions: tuple[int, ...]
    identified: tuple[str, ...]
    fixed: tuple[tuple[str, str], ...]
    rank: int
    warnings: tuple[str, ...]

    @property
    def plausible(self) -> bool:
        """No warnings."""
        return not self.warnings


def spherical_wrist(robot: RobotModel) -> bool:
    """Whether axes n-2, n-1, n meet in one point (modified DH: a_{n-2} = a_{n-1} = d_{n-1} = 0 and
    the axes not parallel)."""
    if robot.n_joints < 3:
        return False
    a, al, d = robot.a, robot.alpha, robot.d
    meet = abs(a[-2]) < 1e-9 and abs(a[-1]) < 1e-9 and abs(d[-2]) < 1e-9
    return bool(meet and abs(np.sin(al[-2])) > 1e-9 and abs(np.sin(al[-1])) > 1e-9)


def check_robot(robot: RobotModel, rng: np.random.Generator) -> RobotCheck:
    """Reach, wrist, parallel axes, directions and the identifiable set of ``robot``.

    The identifiable set is that of a generic cell (``IDENTIFIABILITY_POSES`` readings drawn over
    the joint ranges, the sphere ``GENERIC_C_E`` off the flange, scanner pose ``GENERIC_T_S_B``) by
    :func:`libcal.identification.choose_parameters`: T_S_B, c_E and the DH parameters they do not
    duplicate.
    """
    reach = sampled_reach(robot, rng)
    stated = robot.metadata.get("reach_mm")
    warnings = []
    lo, hi = PLAUSIBLE_REACH_MM
    if not lo <= reach <= hi:
        hint = "lengths in metres declared as mm?" if reach < lo else "lengths in mm declared as metres?"
        warnings.append(
            f"reach {reach:.4g} mm is implausible for an industrial robot ({lo:g}–{hi:g} mm): {hint}"
        )
    if isinstance(stated, int | float) and not 0.8 * float(stated) <= reach <= 1.2 * float(stated):
        warnings.append(
            f"reach {reach:.1f} mm differs from the stated {float(stated):g} mm by more than 20 %"
        )
    parallel = tuple((i, i + 1) for i in range(1, robot.n_joints) if abs(np.sin(robot.alpha[i])) < 1e-9)
    cell = CellModel(robot, GENERIC_T_S_B, GENERIC_C_E)
    q = uniform_joint_poses(robot, IDENTIFIABILITY_POSES, rng)
    _, J = sphere_centre_jacobian(robot, q, cell.T_S_B, cell.c_E)
    choice = choose_parameters(J.reshape(-1, J.shape[-1]), cell)
    return RobotCheck(
        name=robot.name,
        n_joints=robot.n_joints,
        reach_mm=reach,
        reach_point="wrist centre" if spherical_wrist(robot) else "flange",
        stated_reach_mm=float(stated) if isinstance(stated, int | float) else None,
        spherical_wrist=spherical_wrist(robot),
        closed_form_ik=has_spherical_wrist_layout(robot),
        parallel_axes=parallel,
        directions=tuple(int(s) for s in robot.direction),
        identified=choice.free,
        fixed=tuple((f.name, f.reason) for f in choice.fixed),
        rank=choice.rank,
        warnings=tuple(warnings),
    )


@dataclass(frozen=True)
class RobotView:
    """A robot's modified-DH table in the user's units and the flange at the zero reading.

    ``rows`` (n, 7): ``a_{i-1}, α_{i-1}, d_i, θoff_i, q_min, q_max, direction`` in ``length_unit``
    / ``angle_unit``; ``T_B_E_zero`` (4, 4) with the translation in ``length_unit``;
    ``turn_axes`` (n, 3): the axis about which a positive reading of joint i turns right-handed
    (``direction_i · z_i``) in {B} at the zero reading, and ``axis_points`` (n, 3) a point on it
    (``length_unit``).
    """

    name: str
    rows: FloatArray
    T_B_E_zero: FloatArray
    turn_axes: FloatArray
    axis_points: FloatArray
    length_unit: LengthUnit
    angle_unit: AngleUnit


def view_robot(robot: RobotModel, length_unit: LengthUnit = "mm", angle_unit: AngleUnit = "deg") -> RobotView:
    """The table and the flange pose at the zero reading, in ``length_unit`` / ``angle_unit``."""
    ls, ang = 1.0 / LENGTH_SCALE[length_unit], 1.0 / ANGLE_SCALE[angle_unit]
    rows = np.column_stack(
        [
            robot.a * ls,
            robot.alpha * ang,
            robot.d * ls,
            robot.theta_offset * ang,
            robot.joint_limits * ang,
            robot.direction,
        ]
    )
    frames = link_frames(robot, np.zeros(robot.n_joints))[0]
    T = frames[-1].copy()
    T[:3, 3] *= ls
    turn = frames[1:, :3, 2] * robot.direction[:, None]
    return RobotView(robot.name, rows, T, turn, frames[1:, :3, 3] * ls, length_unit, angle_unit)
