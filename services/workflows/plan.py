"""Planning calibration poses for any robot and set-up before the robot moves."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from libcal import CellModel, MeasurementVolume
from libcal.noise import repeatability_sigma
from libcal.planning import Box, PosePlan, plan_poses
from schemas.planning import Criterion
from services.workflows.registry import DEFAULT_ROBOT
from services.workflows.setups import RobotCell, check_setup, resolve_cell

#: Per-axis centre noise (mm) the prediction assumes by default: the simulation's defaults,
#: scanner 0.015 mm and robot repeatability 0.11 mm (ISO 9283), together.
DEFAULT_PLAN_SIGMA = float(np.hypot(0.015, repeatability_sigma(0.11)))


@dataclass(frozen=True)
class PlanSettings:
    """How to plan.

    Attributes
    ----------
    robot : a built-in robot name or a robot file. ``abb-irb6650s`` plans in the seed paper's
        cell (its prior ``T_S_B``, ``c_E`` and obstacles: scanner housing, floor, belt grinder),
        ``ur10`` in the UR10 cell (no obstacles), any other robot in the generic set-up.
    setup : a cell-set-up file replacing that default (scanner pose, sphere, volume, obstacles).
    poses : poses to plan.
    criterion : ``"i"`` (least mean prediction variance) or ``"d"`` (D-optimal).
    seed : seed of the candidate draw.
    candidates : reachable, visible candidates drawn before collision filtering.
    sigma : per-axis centre noise for the predicted accuracy, mm.
    """

    robot: str = DEFAULT_ROBOT
    poses: int = 40
    criterion: Criterion = "i"
    seed: int = 0
    candidates: int = 1500
    sigma: float = DEFAULT_PLAN_SIGMA
    setup: Path | None = None

    def __post_init__(self) -> None:
        if self.criterion not in ("i", "d"):
            raise ValueError(f"criterion: unknown {self.criterion!r}; choose 'i' or 'd'")
        if self.candidates < self.poses or self.sigma <= 0:
            raise ValueError(
                f"candidates, sigma: need candidates ≥ poses and sigma > 0, got {self.candidates}, "
                f"{self.sigma}"
            )


@dataclass(frozen=True, eq=False)
class PlannedCell:
    """A plan and what it was made for: the prior cell, the volume and the obstacles."""

    settings: PlanSettings
    nominal: CellModel
    volume: MeasurementVolume
    obstacles: tuple[Box, ...]
    plan: PosePlan
    link_radius: float = 120.0


def plan_cell(settings: PlanSettings, cell: RobotCell | None = None) -> PlannedCell:
    """Plan ``settings.poses`` poses for the robot in its set-up, candidates from ``default_rng(seed)``.

    ``cell`` replaces ``settings.robot`` and ``settings.setup`` when given.

    Raises
    ------
    ValueError
        Unknown robot; too few poses for the identifiable parameters; too few collision-free
        candidates; or a set-up in which the robot cannot show the sphere to the scanner.
    DocumentError
        A bad robot or set-up file.
    """
    cell = resolve_cell(settings.robot, settings.setup) if cell is None else cell
    nominal, volume, obstacles = cell.nominal, cell.setup.volume, cell.setup.obstacles
    check_setup(cell, np.random.default_rng((settings.seed, 2)))
    plan = plan_poses(
        nominal,
        volume,
        settings.poses,
        np.random.default_rng(settings.seed),
        obstacles=obstacles,
        n_candidates=settings.candidates,
        criterion=settings.criterion,
        sigma=settings.sigma,
        link_radius=cell.setup.link_radius,
    )
    return PlannedCell(settings, nominal, volume, obstacles, plan, cell.setup.link_radius)
