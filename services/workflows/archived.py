"""A finished job's result, judged and stored: k-fold verdict on the archived scans, then the store."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from libcal.verification import AcceptanceThresholds
from schemas.calibration import CalibrationDataset, CalibrationResultDocument
from services.io import (
    acceptance_record,
    holdout_record,
    read_document,
    result_from_document,
    result_with,
    scans_from_dataset,
)
from services.store import CalibrationStore, StoredCalibration
from services.workflows.fit_check import DEFAULT_REPEATABILITY
from services.workflows.scans import FittedScans, ScanData, centre_data, fit_dataset_scans, scan_metrics
from services.workflows.verify import verify


@dataclass(frozen=True, eq=False)
class ArchivedScans:
    """A job's archived dataset with every scan fitted and judged."""

    scans: ScanData
    fitted: FittedScans


def load_scans(dataset: Path, repeatability: float = DEFAULT_REPEATABILITY) -> ArchivedScans:
    """Read the dataset a solver archived (``dataset.json`` beside ``clouds/``) and fit its scans."""
    doc, _ = read_document(dataset, CalibrationDataset)
    scans = scans_from_dataset(doc, dataset.parent)
    return ArchivedScans(scans, fit_dataset_scans(scans, repeatability))


def repeatability_of(doc: CalibrationResultDocument) -> float:
    """The repeatability a raw-scan result assumed, or :data:`DEFAULT_REPEATABILITY`."""
    return DEFAULT_REPEATABILITY if doc.scans is None else doc.scans.repeatability


def verify_and_store(
    store: CalibrationStore, cell_id: str, doc: CalibrationResultDocument, dataset: Path, k: int
) -> tuple[StoredCalibration, str | None]:
    """Cross-validate ``doc`` on its archived scans (k folds, seed 0), record the verdict with the
    paper's e and e_std checks, and store it as the next version of ``cell_id``.

    A result the folds cannot refit (too few poses for k folds) is stored without a verdict;
    the second item then says why (such a calibration can only be activated by force).
    """
    lib, _ = result_from_document(doc)
    archived = load_scans(dataset, repeatability_of(doc))
    data = centre_data(archived.scans, archived.fitted)
    paper = scan_metrics(lib.model, archived.scans, archived.fitted)
    try:
        v = verify(lib, data, AcceptanceThresholds(), k=k, seed=0, paper=paper)
    except ValueError as exc:
        return store.add(doc, cell=cell_id).stored, f"not verified: {exc}"
    verified = result_with(
        doc,
        without={"version"},
        acceptance=acceptance_record(v.verdict),
        holdout=holdout_record(v.crossval, kfold_seed=0),
    )
    return store.add(verified, cell=cell_id).stored, None
