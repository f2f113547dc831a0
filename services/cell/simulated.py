"""The simulated cell the adapters and the solver share: any robot (a name or a file), any set-up.

``GRINDCELL_ROBOT_MODEL`` names a built-in robot or a robot file, ``GRINDCELL_ROBOT_SETUP`` a
cell-set-up file (default: the robot's built-in cell or the generic one) and
``GRINDCELL_ROBOT_TRUTH_SEED`` seeds the true DH errors of a robot other than the seed paper's.
The robot adapter, the scanner adapter and the calibration solver read the same variables, so
the robot that moves, the robot the scanner sees and the solver's prior are one model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import Field, model_validator

from libcal import CellModel, RobotModel
from libcal.planning import CellSetup, default_setup
from libcal.robots import SEED_ROBOT, available_robots, load_robot
from libcal.simulation import true_robot
from services.bus import BusSettings


def _robot_and_setup(robot: str, setup: Path | None) -> tuple[RobotModel, CellSetup]:
    """The robot ``robot`` names in the set-up file ``setup`` (default: the robot's default).

    The common case — a built-in robot in its own cell — needs libcal alone; files are read by
    ``services.io``, imported only then (it costs a service about 2 s of start-up).
    """
    if setup is None and robot in available_robots():
        model = load_robot(robot)
        return model, default_setup(model)
    from services.io import DocumentError
    from services.workflows.setups import resolve_cell

    try:
        cell = resolve_cell(robot, setup)
    except DocumentError as exc:
        raise ValueError(str(exc)) from exc
    return cell.robot, cell.setup


class SimulatedCellSettings(BusSettings):
    """The bus, and which robot in which set-up the simulated cell has."""

    robot_model: str = Field(
        default=SEED_ROBOT,
        description=f"Built-in robot ({', '.join(available_robots())}) or a robot file (JSON).",
    )
    robot_setup: Path | None = Field(
        default=None,
        description="Cell-set-up file (grindcell setup new) [default: the robot's built-in cell or "
        "a generic one].",
    )
    robot_truth_seed: int = Field(
        default=0, description="Seeds the simulated true DH errors (robots other than abb-irb6650s)."
    )

    @model_validator(mode="after")
    def _resolvable(self) -> SimulatedCellSettings:
        self.robot_and_setup()
        return self

    def robot_and_setup(self) -> tuple[RobotModel, CellSetup]:
        """The robot model and its set-up.

        Raises
        ------
        ValueError
            Neither a built-in robot nor a valid robot file, or a bad set-up file (naming it).
        """
        return _robot_and_setup(self.robot_model, self.robot_setup)

    def nominal(self) -> CellModel:
        """The robot placed by its set-up: the cell as its controller (and the solver) knows it."""
        robot, setup = self.robot_and_setup()
        return setup.cell(robot)


def simulated_cell(settings: SimulatedCellSettings) -> tuple[CellModel, CellModel]:
    """``(true, nominal)``: the robot in its set-up with its true DH errors, and as designed."""
    nominal = settings.nominal()
    true_model = true_robot(nominal.robot, np.random.default_rng(settings.robot_truth_seed))
    return CellModel(true_model, nominal.T_S_B, nominal.c_E), nominal
