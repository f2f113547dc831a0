"""Planning calibration poses for a built-in cell before the robot moves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal import CellModel, MeasurementVolume
from libcal.planning import Box, PosePlan, plan_poses, seed_cell_obstacles
from libcal.simulation import paper_cell, repeatability_sigma, ur10_cell
from schemas.planning import Criterion
from services.workflows.simulate import RobotName

#: Per-axis centre noise (mm) the prediction assumes by default: the simulation's defaults,
#: scanner 0.015 mm and robot repeatability 0.11 mm (ISO 9283), together.
DEFAULT_PLAN_SIGMA = float(np.hypot(0.015, repeatability_sigma(0.11)))


@dataclass(frozen=True)
class PlanSettings:
    """How to plan.

    Attributes
    ----------
    robot : built-in cell; ``abb-irb6650s`` is the seed paper's (its prior ``T_S_B``, ``c_E`` and
        the seed cell's obstacles: scanner housing, floor, belt grinder), ``ur10`` the UR10 cell
        (no obstacles).
    poses : poses to plan.
    criterion : ``"i"`` (least mean prediction variance) or ``"d"`` (D-optimal).
    seed : seed of the candidate draw.
    candidates : reachable, visible candidates drawn before collision filtering.
    sigma : per-axis centre noise for the predicted accuracy, mm.
    """

    robot: RobotName = "abb-irb6650s"
    poses: int = 40
    criterion: Criterion = "i"
    seed: int = 0
    candidates: int = 1500
    sigma: float = DEFAULT_PLAN_SIGMA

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


def seed_cell(robot: RobotName) -> tuple[CellModel, tuple[Box, ...]]:
    """The prior cell of a built-in robot (as the controller knows it) and its obstacles in {B}."""
    if robot == "abb-irb6650s":
        nominal = paper_cell()[1]
        return nominal, seed_cell_obstacles(nominal)
    # The UR10 cell's nominal model does not depend on the generator (only its true errors do).
    return ur10_cell(np.random.default_rng(0))[1], ()


def plan_cell(settings: PlanSettings) -> PlannedCell:
    """Plan ``settings.poses`` poses in the built-in cell, candidates from ``default_rng(seed)``.

    Raises
    ------
    ValueError
        Too few poses for the identifiable parameters, or too few collision-free candidates.
    """
    nominal, obstacles = seed_cell(settings.robot)
    volume = MeasurementVolume()
    plan = plan_poses(
        nominal,
        volume,
        settings.poses,
        np.random.default_rng(settings.seed),
        obstacles=obstacles,
        n_candidates=settings.candidates,
        criterion=settings.criterion,
        sigma=settings.sigma,
    )
    return PlannedCell(settings, nominal, volume, obstacles, plan)
