"""A cell set-up: what planning and simulation need besides the robot, and a default for any robot."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from libcal._validation import FloatArray, as_array, as_transform
from libcal.cell import CellModel
from libcal.frames import invert, make_transform
from libcal.kinematics import RobotModel, link_frames
from libcal.planning._cells import PAPER_C_E, PAPER_T_S_B, UR10_C_E, UR10_T_S_B
from libcal.planning._collision import Box, seed_cell_obstacles
from libcal.robots import load_robot
from libcal.volume import MeasurementVolume

#: The generic set-up aims at this fraction of the arm's length beyond the shoulder.
GENERIC_REACH_FRACTION = 0.5
#: The generic set-up's sphere centre on the flange, mm in {E}: 150 mm out, 14 mm off the flange
#: axis. Exactly on the axis, the fit is nearly degenerate (condition number ~4e5 against ~1e3,
#: and 50 Levenberg–Marquardt iterations without meeting the tolerance against 5, measured on the
#: IRB6650S, a UR10 and a KR210-class arm with 60 poses), so the simulated sphere sits off it.
GENERIC_C_E = (10.0, -10.0, 150.0)


@dataclass(frozen=True, eq=False)
class CellSetup:
    """Where the scanner and the sphere are, what the scanner sees, and what is in the way.

    Attributes
    ----------
    T_S_B : (4, 4) robot base {B} into scanner {S}, mm — a guess (calibration estimates it).
    c_E : (3,) sphere centre in the flange frame {E}, mm — a guess.
    volume : the scanner's measurement volume in {S}.
    obstacles : collision boxes in {B} (may be empty).
    link_radius : the robot's links are kept this far from every box, mm.
    description : where the set-up comes from, in words.
    """

    T_S_B: FloatArray
    c_E: FloatArray
    volume: MeasurementVolume = field(default_factory=MeasurementVolume)
    obstacles: tuple[Box, ...] = ()
    link_radius: float = 120.0
    description: str = ""

    def __post_init__(self) -> None:
        if not self.link_radius >= 0:
            raise ValueError(f"link_radius: must not be negative, got {self.link_radius}")
        object.__setattr__(self, "T_S_B", as_transform(self.T_S_B, "T_S_B"))
        object.__setattr__(self, "c_E", as_array(self.c_E, (3,), "c_E"))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    def cell(self, robot: RobotModel) -> CellModel:
        """``robot`` placed by this set-up's ``T_S_B`` and ``c_E``."""
        return CellModel(robot, self.T_S_B, self.c_E)


def scanner_looking_at(
    scanner_B: FloatArray, target_B: FloatArray, down_B: FloatArray | None = None
) -> FloatArray:
    """``T_S_B`` (4, 4) of a scanner at ``scanner_B`` (3,) mm in {B} looking at ``target_B`` (3,) mm.

    The viewing axis +z_S points from the scanner to the target; +y_S is as close to ``down_B``
    (default −z_B, the image's "down") as the viewing axis allows, and x_S = y_S × z_S. Looking
    straight along ``down_B`` (or against it), −x_B serves as "down" instead.

    Raises
    ------
    ValueError
        The two points coincide (less than 1 mm apart), or ``down_B`` is zero.
    """
    s = as_array(scanner_B, (3,), "scanner_B")
    t = as_array(target_B, (3,), "target_B")
    down = np.array([0.0, 0.0, -1.0]) if down_B is None else as_array(down_B, (3,), "down_B")
    if np.linalg.norm(t - s) < 1.0:
        raise ValueError(f"look-at: the scanner {s.tolist()} and the target {t.tolist()} mm coincide")
    if np.linalg.norm(down) == 0:
        raise ValueError("down_B: must not be zero")
    z = (t - s) / np.linalg.norm(t - s)
    y = down - (down @ z) * z
    if np.linalg.norm(y) < 1e-6 * np.linalg.norm(down):
        alt = np.array([-1.0, 0.0, 0.0])
        y = alt - (alt @ z) * z
    y /= np.linalg.norm(y)
    R_B_S = np.column_stack([np.cross(y, z), y, z])
    return invert(make_transform(R_B_S, s))


def generic_setup(robot: RobotModel, volume: MeasurementVolume | None = None) -> CellSetup:
    """A default set-up for any robot, from its geometry alone.

    The sphere sits at :data:`GENERIC_C_E` (150 mm out on the flange). The point looked at lies
    in front of the robot (+x_B) at the height of the shoulder (the origin of joint 2 at zero
    readings), :data:`GENERIC_REACH_FRACTION` of the arm's length beyond the shoulder, where the
    length is the sum of ``hypot(a_{i-1}, d_i)`` over the rows after joint 2. The scanner stands
    further out along +x_B, the middle of the measurement volume away, looking back at that point,
    so the flange is seen from the sphere's side with the stem pointing back towards the robot.

    Parameters
    ----------
    robot : RobotModel with at least two joints.
    volume : the measurement volume in {S} (default :class:`MeasurementVolume`).
    """
    vol = MeasurementVolume() if volume is None else volume
    if robot.n_joints < 2:
        raise ValueError(f"robot: {robot.name!r} has {robot.n_joints} joint; a set-up needs 2 or more")
    shoulder = link_frames(robot, np.zeros((1, robot.n_joints)))[0, 2, :3, 3]
    arm = float(np.sum(np.hypot(robot.a[2:], robot.d[2:])))
    radial = float(np.hypot(shoulder[0], shoulder[1]))
    target = np.array([radial + GENERIC_REACH_FRACTION * arm, 0.0, float(shoulder[2])])
    depth = 0.5 * (vol.near + vol.far)
    scanner = target + np.array([depth, 0.0, 0.0])
    return CellSetup(
        scanner_looking_at(scanner, target),
        np.array(GENERIC_C_E),
        vol,
        description=f"generic default for {robot.name}: scanner at {np.round(scanner).tolist()} mm "
        f"in the base frame, looking back along -x at {np.round(target).tolist()} mm; sphere "
        f"at {list(GENERIC_C_E)} mm on the flange",
    )


def seed_setup() -> CellSetup:
    """The seed paper's cell: IV-A ``T_S_B`` and ``c_E``, the default volume, its obstacles."""
    obstacles = seed_cell_obstacles(CellModel(load_robot("abb-irb6650s"), PAPER_T_S_B, PAPER_C_E))
    return CellSetup(
        PAPER_T_S_B,
        PAPER_C_E,
        obstacles=obstacles,
        description="the seed paper's cell (IV-A T_S_B and c_E; scanner housing, floor, belt grinder)",
    )


def ur10_setup() -> CellSetup:
    """The UR10 cell: :data:`~libcal.planning.UR10_T_S_B`, ``UR10_C_E``, no obstacles."""
    return CellSetup(
        UR10_T_S_B,
        UR10_C_E,
        description="the UR10 cell: scanner 950 mm in front of the base, 200 mm up, looking back",
    )


#: Robot model name → its shipped cell set-up. Robots not listed get :func:`generic_setup`.
BUILTIN_SETUPS: Mapping[str, Callable[[], CellSetup]] = MappingProxyType(
    {"abb-irb6650s": seed_setup, "ur10": ur10_setup}
)


def default_setup(robot: RobotModel) -> CellSetup:
    """The built-in set-up of a robot named like a shipped cell (:data:`BUILTIN_SETUPS`), else
    :func:`generic_setup`."""
    make = BUILTIN_SETUPS.get(robot.name)
    return make() if make is not None else generic_setup(robot)
