"""Ground truth of a simulation: the true :class:`CellModel` ↔ the ground-truth document."""

from __future__ import annotations

from pathlib import Path

from libcal import CellModel
from schemas.truth import GroundTruth, NoiseSettings, PoseSet
from services.io._cell import cell_from_spec, cell_to_spec
from services.io._documents import load_document
from services.io._errors import about_file


def truth_to_document(
    true: CellModel,
    *,
    robot_name: str,
    pose_set: PoseSet,
    centre_sigma: float,
    repeatability: float,
    seed: int,
) -> GroundTruth:
    """The ground-truth document: true cell, how poses were drawn, noise (mm) and seed."""
    return GroundTruth(
        cell=cell_to_spec(true),
        robot_name=robot_name,
        pose_set=pose_set,
        noise=NoiseSettings(centre_sigma=centre_sigma, repeatability=repeatability),
        seed=seed,
    )


def load_truth(path: Path) -> tuple[CellModel, GroundTruth]:
    """Read the ground-truth file ``path``: the true cell model and the document."""
    doc = load_document(path, GroundTruth)
    with about_file(path):
        return cell_from_spec(doc.cell), doc
