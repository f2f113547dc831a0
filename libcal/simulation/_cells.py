"""True cells for simulation: the seed paper's set-up, and random DH errors for any robot."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np

from libcal._types import FloatArray
from libcal.cell import CellModel
from libcal.kinematics import RobotModel
from libcal.planning._cells import PAPER_C_E, PAPER_T_S_B, UR10_C_E, UR10_T_S_B
from libcal.robots import load_robot

#: Seed Table II, rows i = 1..6: Δa_{i-1} mm, Δα_{i-1} rad, Δd_i mm, Δθ_i rad.
PAPER_TABLE_II = np.array(
    [
        [0.0006, -0.0017, 0.3310, -0.0035],
        [0.2187, 0.0036, 0.0024, 0.0000],
        [0.6428, 0.0001, 0.0000, 0.0015],
        [0.1279, 0.0028, 0.4710, 0.0023],
        [0.0000, 0.0003, 0.0010, -0.0007],
        [0.0016, -0.0018, 0.2042, 0.0102],
    ]
)


def paper_dh_errors() -> FloatArray:
    """Table II as a DH error vector ``(24,)`` in :attr:`RobotModel.dh_params` order."""
    return np.asarray(PAPER_TABLE_II.T.reshape(-1))


def paper_cell() -> tuple[CellModel, CellModel]:
    """The seed's simulated cell: ``(true, nominal)`` — IRB6650S with Table II errors, IV-A pose."""
    nominal_robot = load_robot("abb-irb6650s")
    true = CellModel(nominal_robot.with_errors(paper_dh_errors()), PAPER_T_S_B, PAPER_C_E)
    nominal = CellModel(nominal_robot, PAPER_T_S_B, PAPER_C_E)
    return true, nominal


def random_dh_errors(
    robot: RobotModel,
    rng: np.random.Generator,
    length_sigma: float = 0.3,
    angle_sigma: float = 1e-3,
) -> FloatArray:
    """Gaussian DH errors ``(4n,)``: lengths (a, d) σ ``length_sigma`` mm, angles σ rad."""
    n = robot.n_joints
    sigma = np.concatenate([np.full(n, length_sigma), np.full(n, angle_sigma)] * 2)
    return np.asarray(rng.normal(0.0, 1.0, 4 * n) * sigma)


#: Robot model name → the DH errors (4n,) of its simulated truth; others get :func:`random_dh_errors`.
TRUE_DH_ERRORS: Mapping[str, Callable[[], FloatArray]] = MappingProxyType({"abb-irb6650s": paper_dh_errors})


def true_robot(robot: RobotModel, rng: np.random.Generator) -> RobotModel:
    """The simulated true robot: the registered errors (:data:`TRUE_DH_ERRORS`: the seed robot's
    Table II), else random DH errors drawn from ``rng``."""
    errors = TRUE_DH_ERRORS.get(robot.name)
    return robot.with_errors(errors() if errors is not None else random_dh_errors(robot, rng))


def ur10_cell(rng: np.random.Generator) -> tuple[CellModel, CellModel]:
    """A second, unlike cell ``(true, nominal)``: a UR10 with random DH errors, placed by
    :data:`UR10_T_S_B` and :data:`UR10_C_E`.
    """
    robot = load_robot("ur10")
    true = CellModel(robot.with_errors(random_dh_errors(robot, rng)), UR10_T_S_B, UR10_C_E)
    return true, CellModel(robot, UR10_T_S_B, UR10_C_E)
