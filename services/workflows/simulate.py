"""Simulated calibration runs: a true cell, a pose set, noisy measurements, held-out poses."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from libcal import CellModel, MeasurementVolume
from libcal._validation import FloatArray
from libcal.identification import Observations
from libcal.kinematics import forward_kinematics
from libcal.simulation import (
    equal_posture_pairs,
    measure_centres,
    paper_cell,
    physical_poses,
    uniform_joint_poses,
    ur10_cell,
)
from schemas.truth import GroundTruth, PoseSet
from services.io import CalibrationData, default_ids, truth_to_document

RobotName = Literal["abb-irb6650s", "ur10"]
ROBOTS: tuple[RobotName, ...] = get_args(RobotName)
POSE_SETS: tuple[PoseSet, ...] = get_args(PoseSet)


@dataclass(frozen=True)
class SimulationSettings:
    """How to simulate a run.

    Attributes
    ----------
    robot : built-in robot; ``abb-irb6650s`` is the seed paper's cell (Table II errors, IV-A
        ``T_S_B`` and ``c_E``), ``ur10`` a UR10 with random DH errors drawn from ``seed``.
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

    robot: RobotName = "abb-irb6650s"
    poses: int = 80
    pose_set: PoseSet = "physical"
    centre_sigma: float = 0.015
    repeatability: float = 0.11
    seed: int = 0
    holdout: int = 0
    planned: tuple[tuple[float, ...], ...] | None = None

    def __post_init__(self) -> None:
        if self.robot not in ROBOTS:
            raise ValueError(f"robot: unknown {self.robot!r}; choose one of {list(ROBOTS)}")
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
    train: CalibrationData
    holdout: CalibrationData | None

    def truth_document(self) -> GroundTruth:
        """The ground truth of this run as a document."""
        s = self.settings
        return truth_to_document(
            self.true,
            robot_name=s.robot,
            pose_set=s.pose_set,
            centre_sigma=s.centre_sigma,
            repeatability=s.repeatability,
            seed=s.seed,
        )


def _cells(robot: RobotName, rng: np.random.Generator) -> tuple[CellModel, CellModel]:
    """``(true, nominal)`` for the built-in robot."""
    return paper_cell() if robot == "abb-irb6650s" else ur10_cell(rng)


def _poses(nominal: CellModel, pose_set: PoseSet, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` joint readings ``(n, 6)`` rad of ``pose_set``; pairs are consecutive rows."""
    if pose_set in ("physical", "planned"):
        return physical_poses(nominal, MeasurementVolume(), n, rng)
    if pose_set == "uniform":
        return uniform_joint_poses(nominal.robot, n, rng)
    pairs = equal_posture_pairs(nominal.robot, (n + 1) // 2, rng)
    return np.asarray(pairs.reshape(-1, nominal.robot.n_joints)[:n])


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


def simulate(settings: SimulationSettings) -> SimulatedRun:
    """Simulate a calibration run; everything random comes from ``default_rng(settings.seed)``."""
    rng = np.random.default_rng(settings.seed)
    true, nominal = _cells(settings.robot, rng)
    q = (
        _planned(nominal, settings.planned)
        if settings.planned is not None
        else _poses(nominal, settings.pose_set, settings.poses, rng)
    )
    pairs = None
    if settings.pose_set == "paper-pairs":
        pairs = np.arange(settings.poses).reshape(-1, 2)
    train = _measured(settings, true, nominal, q, "p", rng, pairs)
    holdout = None
    if settings.holdout:
        q_h = _poses(nominal, settings.pose_set, settings.holdout, rng)
        holdout = _measured(settings, true, nominal, q_h, "h", rng, None)
    return SimulatedRun(settings, true, nominal, train, holdout)
