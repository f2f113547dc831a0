"""Pose plans: libcal's :class:`~libcal.planning.PosePlan` and its cell ↔ the pose-plan document."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

import libcal
from libcal import CellModel, FloatArray, MeasurementVolume
from libcal.planning import Box, CellSetup
from libcal.planning import PosePlan as LibPlan
from schemas.planning import PosePlan
from services.io._cell import cell_from_pose, pose_fields, robot_from_spec
from services.io._dataset import default_ids
from services.io._documents import load_document
from services.io._errors import about_file
from services.io._setup import box_fields, box_from_spec, volume_from_spec


@dataclass(frozen=True, eq=False)
class PlanData:
    """A pose plan as libcal objects.

    Attributes
    ----------
    nominal : the controller's robot placed by the prior ``T_S_B``, ``c_E`` (mm).
    volume : the scanner's measurement volume in {S}.
    obstacles : collision boxes in {B}.
    q : (N, n) joint targets in visiting order, rad.
    ids : N target names, in order.
    link_radius : the links' clearance from every box, mm.
    """

    nominal: CellModel
    volume: MeasurementVolume
    obstacles: tuple[Box, ...]
    q: FloatArray
    ids: tuple[str, ...]
    link_radius: float = 120.0

    @property
    def setup(self) -> CellSetup:
        """The set-up the plan was made for: the prior ``T_S_B``, ``c_E``, volume and obstacles."""
        return CellSetup(
            self.nominal.T_S_B,
            self.nominal.c_E,
            self.volume,
            self.obstacles,
            self.link_radius,
            "the pose plan's set-up",
        )


def plan_to_document(
    nominal: CellModel,
    volume: MeasurementVolume,
    obstacles: Sequence[Box],
    plan: LibPlan,
    *,
    seed: int | None,
    link_radius: float = 120.0,
    sphere_diameter: float = 60.0,
) -> PosePlan:
    """The pose-plan document of ``plan``, made for ``nominal`` in ``volume`` among ``obstacles``.

    Targets are named ``p000``, ``p001``, … in visiting order, as simulated datasets name poses.
    """
    return PosePlan.model_validate(
        {
            "robot": nominal.robot.to_dict(),
            "prior": pose_fields(nominal),
            "volume": asdict(volume),
            "obstacles": [box_fields(b) for b in obstacles],
            "link_radius": link_radius,
            "sphere_diameter": sphere_diameter,
            "criterion": plan.criterion,
            "criterion_value": plan.criterion_value,
            "sigma": plan.sigma,
            "predicted_rms": plan.predicted_rms,
            "travel": plan.travel,
            "n_candidates": plan.n_candidates,
            "identified": list(plan.identified),
            "predicted_std": plan.predicted_std.tolist(),
            "targets": [
                {"id": i, "q": q.tolist()} for i, q in zip(default_ids("p", len(plan.q)), plan.q, strict=True)
            ],
            "seed": seed,
            "software_version": libcal.__version__,
            "created": datetime.now(UTC),
        }
    )


def plan_from_document(doc: PosePlan) -> PlanData:
    """The libcal objects of a validated pose plan."""
    return PlanData(
        nominal=cell_from_pose(robot_from_spec(doc.robot), doc.prior),
        volume=volume_from_spec(doc.volume),
        obstacles=tuple(box_from_spec(b) for b in doc.obstacles),
        q=np.array([t.q for t in doc.targets]),
        ids=tuple(t.id for t in doc.targets),
        link_radius=doc.link_radius,
    )


def load_plan(path: Path) -> tuple[PlanData, PosePlan]:
    """Read the pose-plan file ``path``: its libcal objects and the document."""
    doc = load_document(path, PosePlan)
    with about_file(path):
        return plan_from_document(doc), doc
