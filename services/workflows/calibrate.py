"""Calibrating a dataset with one of the three methods."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from libcal import CellModel
from libcal.identification import CalibrationResult, RobustLoss, calibrate_identified, linear_initial_model
from libcal.kinematics import forward_kinematics
from schemas.calibration import CalibrationMethod
from services.io import CalibrationData
from services.workflows.registry import DEFAULT_METHOD, METHODS, method_info

#: The robust losses of ``identified`` (libcal's own names).
Robust = RobustLoss
#: Controller flange positions further than this (mm) from the dataset's robot model are reported.
CONTROLLER_MISMATCH_MM = 0.05


def prior_model(data: CalibrationData) -> CellModel:
    """The model a calibration starts from: the dataset's prior, or a closed-form guess.

    Without a prior in the file, ``T_S_B`` comes from seed eq. (21–26) and ``c_E`` from eq. (3),
    both on the nominal robot (:func:`libcal.identification.linear_initial_model`).
    """
    if data.prior is not None:
        return data.prior
    return linear_initial_model(CellModel(data.robot, np.eye(4), np.zeros(3)), data.observations)


def calibrate(
    data: CalibrationData,
    method: CalibrationMethod = DEFAULT_METHOD,
    *,
    robust: Robust = "none",
    fix: Sequence[str] = (),
    outlier_rejection: bool = True,
    max_iterations: int = 50,
) -> CalibrationResult:
    """Calibrate ``data`` with ``method``; ``robust``, ``fix``, ``max_iterations`` (of
    Levenberg–Marquardt) and switching ``outlier_rejection`` off apply to ``identified`` only (its
    gross-error test is on by default; the one-step methods have none).

    Every method starts from :func:`prior_model` and reports its deltas against it. ``paper``
    differences the dataset's pairs (or consecutive observations), which must differ in flange
    orientation; ``reference-6`` needs them of equal orientation.

    Raises
    ------
    ValueError
        Unknown method, options the method does not take, or what the method itself refuses
        (too few poses, too little variety, missing equal-posture pairs, …).
    """
    if method not in METHODS:
        raise ValueError(f"method: unknown {method!r}; choose one of {list(METHODS)}")
    prior = prior_model(data)
    one_step = method_info(method).one_step
    if one_step is None:
        return calibrate_identified(
            data.observations,
            prior,
            initial="prior",
            robust=robust,
            fix=fix,
            outlier_rejection=outlier_rejection,
            max_iterations=max_iterations,
        )
    if robust != "none" or fix or not outlier_rejection:
        raise ValueError(
            f"method: --robust, --fix and --no-outlier-rejection apply to 'identified' only, not {method!r}"
        )
    return one_step(data.observations, prior)


def controller_mismatch(data: CalibrationData) -> float | None:
    """Largest distance (mm) between the controller's flange positions and the file's robot model.

    ``data.T_B_E`` are the flange poses the controller reported; forward kinematics of
    ``data.robot`` at the same readings should reproduce them. A large value means the dataset's
    robot model is not the one the controller uses. None when the dataset has no ``T_B_E``.
    """
    if data.T_B_E is None:
        return None
    fk = forward_kinematics(data.robot, data.observations.q)
    return float(np.max(np.linalg.norm(fk[:, :3, 3] - data.T_B_E[:, :3, 3], axis=1)))
