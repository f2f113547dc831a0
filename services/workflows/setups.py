"""The robot and the set-up a command works on: a built-in name or a file, for any robot.

One registry (:data:`libcal.planning.BUILTIN_SETUPS`, beside the built-in robots in libcal) holds
the cells shipped with grindcell, keyed by the robot model's name; every other robot gets
:func:`libcal.planning.generic_setup`. The simulated truth of the seed robot is the seed paper's
Table II (:data:`libcal.simulation.TRUE_DH_ERRORS`); any other robot's is
:func:`libcal.simulation.random_dh_errors` drawn from the run's seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from libcal import CellModel, FloatArray, MeasurementVolume, RobotModel
from libcal.frames import invert, transform_points
from libcal.planning import (
    BUILTIN_SETUPS,
    Box,
    CellSetup,
    default_setup,
    generic_setup,
    in_collision,
    physical_poses,
    scanner_looking_at,
)
from libcal.simulation import TRUE_DH_ERRORS, true_robot
from services.io import load_setup, resolve_robot
from services.workflows.registry import ROBOT_HELP

__all__ = [
    "BUILTIN_SETUPS",
    "ROBOT_HELP",
    "SETUP_CHECK_POSES",
    "TRUE_DH_ERRORS",
    "RobotCell",
    "SetupChanges",
    "check_setup",
    "default_setup",
    "make_setup",
    "resolve_cell",
    "true_robot",
]


@dataclass(frozen=True, eq=False)
class RobotCell:
    """A robot model and the set-up it works in."""

    robot: RobotModel
    setup: CellSetup

    @property
    def nominal(self) -> CellModel:
        """The robot placed by the set-up's ``T_S_B`` and ``c_E`` (the controller's model)."""
        return self.setup.cell(self.robot)


def resolve_cell(robot: str, setup: Path | None = None) -> RobotCell:
    """The robot ``robot`` names (a built-in name or a robot file) in the set-up file ``setup``
    (default: :func:`default_setup`).

    Raises
    ------
    ValueError
        ``robot`` is neither a built-in name nor a file.
    DocumentError
        The robot file or the set-up file is not valid (naming the file and field).
    """
    model = resolve_robot(robot)
    return RobotCell(model, default_setup(model) if setup is None else load_setup(setup)[0])


#: Poses :func:`check_setup` asks the robot to reach before a set-up is believed.
SETUP_CHECK_POSES = 12


@dataclass(frozen=True)
class SetupChanges:
    """What a user changes of a robot's default set-up (None: keep), mm in {B} / {E} / {S}.

    ``obstacles`` replace the default's; a changed scanner pose drops the default's obstacles
    (they may be placed from the scanner, as the seed cell's scanner housing is) unless given.
    """

    scanner_at: FloatArray | None = None
    look_at: FloatArray | None = None
    c_E: FloatArray | None = None
    volume: MeasurementVolume | None = None
    obstacles: tuple[Box, ...] | None = None


def make_setup(robot: RobotModel, changes: SetupChanges) -> CellSetup:
    """The robot's default set-up (:func:`default_setup`) with ``changes`` applied.

    The scanner is placed at ``scanner_at`` looking at ``look_at`` (default: the point the
    generic set-up looks at); ``look_at`` alone keeps the scanner where the default has it.

    Raises
    ------
    ValueError
        Coinciding scanner and look-at points, or a bad volume or box.
    """
    base = default_setup(robot)
    volume = base.volume if changes.volume is None else changes.volume
    T_S_B, moved = base.T_S_B, changes.scanner_at is not None or changes.look_at is not None
    if moved:
        generic = generic_setup(robot, volume)
        scanner = invert(base.T_S_B)[:3, 3] if changes.scanner_at is None else changes.scanner_at
        target = _generic_target(generic) if changes.look_at is None else changes.look_at
        T_S_B = scanner_looking_at(scanner, target)
    obstacles = changes.obstacles
    if obstacles is None:
        obstacles = () if moved else base.obstacles
    c_E = base.c_E if changes.c_E is None else changes.c_E
    what = "changed: " + ", ".join(
        name
        for name, value in (
            ("scanner pose", T_S_B is not base.T_S_B),
            ("sphere c_E", changes.c_E is not None),
            ("volume", changes.volume is not None),
            ("obstacles", changes.obstacles is not None),
        )
        if value
    )
    description = base.description if what == "changed: " else f"{base.description}; {what}"
    return CellSetup(T_S_B, c_E, volume, tuple(obstacles), base.link_radius, description)


def _generic_target(generic: CellSetup) -> FloatArray:
    """The point (3,) mm in {B} the generic set-up's scanner looks at (middle of its volume)."""
    depth = 0.5 * (generic.volume.near + generic.volume.far)
    return np.asarray(transform_points(invert(generic.T_S_B), np.array([0.0, 0.0, depth])))


def check_setup(
    cell: RobotCell, rng: np.random.Generator, n: int = SETUP_CHECK_POSES, *, obstacles: bool = True
) -> FloatArray:
    """``n`` poses (n, n_joints) rad that show the sphere to the scanner in ``cell`` (and clear the
    obstacles, if ``obstacles``): a quick check, before a long search, that the set-up fits.

    Raises
    ------
    ValueError
        The robot cannot put the sphere inside the volume (scanner looking away, out of reach),
        or every such pose hits an obstacle.
    """
    q = physical_poses(cell.nominal, cell.setup.volume, 4 * n, rng)
    if obstacles and cell.setup.obstacles:
        q = q[~in_collision(cell.nominal, q, cell.setup.obstacles, cell.setup.link_radius)]
        if len(q) < n:
            names = ", ".join(b.name for b in cell.setup.obstacles)
            raise ValueError(
                f"obstacles: only {len(q)} of {4 * n} poses that show the sphere clear the boxes "
                f"({names}); check their positions and sizes (mm, in the base frame)"
            )
    return np.asarray(q[:n])
