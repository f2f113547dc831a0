"""Simulated calibration runs: a true cell, a pose set, noisy measurements, held-out poses."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import assert_never, get_args

import numpy as np

from libcal import CellModel, FloatArray, MeasurementVolume
from libcal.identification import Observations
from libcal.kinematics import forward_kinematics
from libcal.planning import physical_poses, uniform_joint_poses
from libcal.simulation import equal_posture_pairs, measure_centres
from schemas.truth import GroundTruth, PoseSet
from services.io import CalibrationData, default_ids, truth_to_document
from services.workflows.registry import DEFAULT_ROBOT
from services.workflows.setups import RobotCell, check_setup, resolve_cell, true_robot

POSE_SETS: tuple[PoseSet, ...] = get_args(PoseSet)


@dataclass(frozen=True)
class SimulationSettings:
    """How to simulate a run.

    Attributes
    ----------
    robot : a built-in robot name or the path of a robot file. ``abb-irb6650s`` has the seed
        paper's Table II errors; every other robot random DH errors drawn from ``seed``
        (:func:`~services.workflows.setups.true_robot`).
    setup : a cell-set-up file (``T_S_B``, ``c_E``, volume); default the robot's built-in set-up
        or the generic one (:func:`~services.workflows.setups.default_setup`). The true cell
        stands where the set-up says.
    poses : training poses N (even for ``paper-pairs``).
    pose_set : ``physical`` (sphere inside the scanner volume, by IK), ``uniform`` (seed §IV:
        uniform joint readings), ``paper-pairs`` (equal-posture pairs, as reference-6 needs) or
        ``planned`` (the joint targets ``planned``, e.g. of a pose plan).
    centre_sigma : scanner noise per axis of the sphere centre, mm.
    repeatability : robot repeatability, ISO 9283 RP, mm.
    seed : seed of the one ``numpy.random.Generator`` behind everything.
    holdout : extra poses K from the same generator, measured the same way, not for fitting
        (physical poses when ``pose_set`` is ``planned``).
    planned : (N, n) joint targets, rad, for ``pose_set="planned"`` (then ``poses`` = N).
    """

    robot: str = DEFAULT_ROBOT
    poses: int = 80
    pose_set: PoseSet = "physical"
    centre_sigma: float = 0.015
    repeatability: float = 0.11
    seed: int = 0
    holdout: int = 0
    planned: tuple[tuple[float, ...], ...] | None = None
    setup: Path | None = None

    def __post_init__(self) -> None:
        if self.pose_set not in POSE_SETS:
            raise ValueError(f"pose_set: unknown {self.pose_set!r}; choose one of {list(POSE_SETS)}")
        if self.poses < 1 or self.holdout < 0:
            raise ValueError(
                f"poses, holdout: need poses ≥ 1 and holdout ≥ 0, got {self.poses}, {self.holdout}"
            )
        if self.pose_set == "paper-pairs" and self.poses % 2:
            raise ValueError(f"poses: paper-pairs needs an even number of poses, got {self.poses}")
        if self.centre_sigma < 0 or self.repeatability < 0:
            raise ValueError("centre_sigma, repeatability: must not be negative")
        if (self.pose_set == "planned") != (self.planned is not None):
            raise ValueError("pose_set: 'planned' goes with planned joint targets (--plan), and only it")
        if self.planned is not None and len(self.planned) != self.poses:
            raise ValueError(f"poses: {self.poses} for {len(self.planned)} planned targets")


@dataclass(frozen=True, eq=False)
class SimulatedRun:
    """A simulated run: the truth, the model the controller uses, and what was measured.

    ``train`` holds N poses (pairs for ``paper-pairs``); ``holdout`` K further poses, or None.
    """

    settings: SimulationSettings
    true: CellModel
    nominal: CellModel
    cell: RobotCell
    train: CalibrationData
    holdout: CalibrationData | None

    def truth_document(self) -> GroundTruth:
        """The ground truth of this run as a document."""
        s = self.settings
        return truth_to_document(
            self.true,
            robot_name=self.nominal.robot.name,
            pose_set=s.pose_set,
            centre_sigma=s.centre_sigma,
            repeatability=s.repeatability,
            seed=s.seed,
        )


def _poses(
    nominal: CellModel, volume: MeasurementVolume, pose_set: PoseSet, n: int, rng: np.random.Generator
) -> FloatArray:
    """``n`` joint readings ``(n, 6)`` rad of ``pose_set``; pairs are consecutive rows. Every
    :data:`~schemas.truth.PoseSet` has its case (mypy checks it: ``assert_never``)."""
    match pose_set:
        case "physical" | "planned":
            return physical_poses(nominal, volume, n, rng)
        case "uniform":
            return uniform_joint_poses(nominal.robot, n, rng)
        case "paper-pairs":
            pairs = equal_posture_pairs(nominal.robot, (n + 1) // 2, rng)
            return np.asarray(pairs.reshape(-1, nominal.robot.n_joints)[:n])
        case _:
            assert_never(pose_set)


def _planned(nominal: CellModel, planned: tuple[tuple[float, ...], ...]) -> FloatArray:
    """Planned joint targets ``(N, n)`` rad, checked against the robot's joints and limits."""
    robot = nominal.robot
    q = np.array(planned, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != robot.n_joints or not robot.within_limits(q).all():
        raise ValueError(f"planned: targets must have {robot.n_joints} joints inside {robot.name}'s limits")
    return q


def _measured(
    run: SimulationSettings,
    true: CellModel,
    nominal: CellModel,
    q: FloatArray,
    prefix: str,
    rng: np.random.Generator,
    pairs: np.ndarray | None,
) -> CalibrationData:
    """Noisy centres at ``q`` as :class:`CalibrationData` with the controller's ``T_B_E``."""
    centres = measure_centres(true, q, rng, centre_sigma=run.centre_sigma, repeatability=run.repeatability)
    return CalibrationData(
        robot=nominal.robot,
        observations=Observations(q, centres, pairs=pairs),
        ids=default_ids(prefix, len(q)),
        T_B_E=forward_kinematics(nominal.robot, q),
        metadata={"simulated": True, "pose_set": run.pose_set, "seed": run.seed},
    )


def simulate(settings: SimulationSettings, cell: RobotCell | None = None) -> SimulatedRun:
    """Simulate a calibration run; everything random comes from ``default_rng(settings.seed)``.

    ``cell`` (e.g. a pose plan's robot and set-up) replaces ``settings.robot`` and ``setup``.

    Raises
    ------
    ValueError
        Unknown robot, or a set-up in which the robot cannot show the sphere to the scanner.
    DocumentError
        A bad robot or set-up file.
    """
    rng = np.random.default_rng(settings.seed)
    cell = resolve_cell(settings.robot, settings.setup) if cell is None else cell
    if settings.pose_set in ("physical", "planned"):
        # A quick look, on a generator of its own, before a long search in a set-up that cannot work.
        check_setup(cell, np.random.default_rng((settings.seed, 2)), obstacles=False)
    nominal = cell.nominal
    true = CellModel(true_robot(cell.robot, rng), nominal.T_S_B, nominal.c_E)
    volume = cell.setup.volume
    q = (
        _planned(nominal, settings.planned)
        if settings.planned is not None
        else _poses(nominal, volume, settings.pose_set, settings.poses, rng)
    )
    pairs = None
    if settings.pose_set == "paper-pairs":
        pairs = np.arange(settings.poses).reshape(-1, 2)
    train = _measured(settings, true, nominal, q, "p", rng, pairs)
    holdout = None
    if settings.holdout:
        q_h = _poses(nominal, volume, settings.pose_set, settings.holdout, rng)
        holdout = _measured(settings, true, nominal, q_h, "h", rng, None)
    return SimulatedRun(settings, true, nominal, cell, train, holdout)
