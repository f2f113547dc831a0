"""Raw scans in the ``grindcell`` command: simulate clouds, calibrate from them, show the paper's
Section IV-A figures, and load any dataset as centres (fitted from its clouds if it has them)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from libcal.fitting import ScannerNoise
from libcal.identification import CalibrationResult
from schemas.calibration import (
    CalibrationDataset,
    FitCheck,
    RejectedScan,
    ScanApproach,
)
from services.cli._fit_gate import GateOptions, gate_or_exit
from services.cli._report import format_table, mm
from services.io import (
    CLOUD_FORMATS,
    CalibrationData,
    CloudFormat,
    ScanData,
    about_file,
    clouds_folder,
    dataset_to_data,
    has_clouds,
    load_scan_dataset,
    read_document,
    result_to_document,
    result_with,
    save_document,
    save_scan_dataset,
    scans_from_dataset,
)
from services.workflows import (
    DEFAULT_REPEATABILITY,
    FittedScans,
    PaperRow,
    ScanCalibrationRun,
    calibrate_scans,
    centre_data,
    fit_dataset_scans,
    rejection_lines,
)

if TYPE_CHECKING:
    from services.workflows import ScanSettings, SimulatedRun

CloudsOpt = Annotated[
    bool,
    typer.Option(
        "--clouds",
        help="Write one point cloud per pose into <output stem>.clouds/ instead of centres.",
    ),
]
CloudFormatOpt = Annotated[
    CloudFormat,
    typer.Option("--cloud-format", help=f"Cloud file format: {', '.join(CLOUD_FORMATS)}."),
]
PitchScaleOpt = Annotated[
    float,
    typer.Option("--pitch-scale", min=1.0, help="Coarsen the scanner's pixel grid (faster, fewer points)."),
]
BadScansOpt = Annotated[
    int,
    typer.Option(
        "--bad-scans",
        min=0,
        help="Replace this many training scans by bad ones (empty, planar, NaN, wrong size, in turn).",
    ),
]
ApproachOpt = Annotated[
    ScanApproach,
    typer.Option("--approach", help="Raw scans: fitted centres (two-stage) or all points (direct)."),
]


def save_scan_run(
    run: SimulatedRun, settings: ScanSettings, dataset: Path, truth: Path, holdout: Path
) -> list[str]:
    """Scan ``run`` and write its datasets (clouds beside them) and ground truth; what was written."""
    held = holdout if run.holdout is not None else None
    from services.workflows import simulate_scans  # the simulation stack: not at calibrate's start-up

    scans = simulate_scans(
        run, settings, clouds_folder(dataset), None if held is None else clouds_folder(held)
    )
    lines = []
    for path, data in ((dataset, scans.train), (held, scans.holdout)):
        if path is not None and data is not None:
            save_scan_dataset(path, data)
            lines += [f"wrote {path}", f"wrote {path.parent / clouds_folder(path)}/ ({len(data.ids)} clouds)"]
    save_document(truth, run.truth_document())
    lines.append(f"wrote {truth}")
    lines += [f"bad scan {name}: {kind}" for name, kind in scans.bad.items()]
    return lines


def references_clouds(dataset: Path) -> bool:
    """Whether the dataset file's observations reference clouds (refusing a mix of both)."""
    doc, _ = read_document(dataset, CalibrationDataset)
    with about_file(dataset):
        return has_clouds(doc)


#: ``--scanner-noise``: the scanner's noise model for the sphere fits of raw scans.
ScannerNoiseOpt = Annotated[
    str | None,
    typer.Option(
        "--scanner-noise",
        help="Raw scans: weight each sphere fit by the scanner's noise model, "
        "'RAY_NEAR,RAY_FAR,LATERAL_NEAR,LATERAL_FAR[,DEPTH_NEAR,DEPTH_FAR]' in mm (σ along the view "
        "ray and across it at the near and far depth, linear in between; depths default 150,350). "
        "Without it the fits are unweighted.",
    ),
]


def parse_scanner_noise(text: str | None) -> ScannerNoise | None:
    """The noise model of ``--scanner-noise`` (None when not given).

    Raises
    ------
    ValueError
        Naming the option: not 4 or 6 comma-separated numbers, or values the model refuses.
    """
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (4, 6):
        raise ValueError(
            f"--scanner-noise: expected 4 or 6 comma-separated numbers in mm "
            f"(ray near, ray far, lateral near, lateral far[, depth near, depth far]), got {text!r}"
        )
    depth = (values[4], values[5]) if len(values) == 6 else (150.0, 350.0)
    try:
        return ScannerNoise(
            sigma_ray=(values[0], values[1]), sigma_lateral=(values[2], values[3]), depth=depth
        )
    except ValueError as exc:
        raise ValueError(f"--scanner-noise: {exc}") from exc


@dataclass(frozen=True, eq=False)
class ScanFileRun:
    """A raw-scan calibration written: the run and its fit check."""

    run: ScanCalibrationRun
    check: FitCheck

    @property
    def result(self) -> CalibrationResult:
        """The calibration."""
        return self.run.result


def calibrate_scan_file(
    dataset: Path,
    output: Path,
    approach: ScanApproach,
    repeatability: float,
    fix: list[str],
    gate: GateOptions,
    outlier_rejection: bool = True,
    noise: ScannerNoise | None = None,
) -> ScanFileRun:
    """Load a dataset of raw scans, calibrate from them (whole scans that are gross errors left
    out unless ``outlier_rejection`` is off), judge the fit against the fitted centres' covariance
    (NO-GO: exit 3 unless accepted), write the result with its scans record."""
    data, digest = load_scan_dataset(dataset)
    with about_file(dataset):
        run = calibrate_scans(
            data,
            approach,
            repeatability=repeatability,
            fix=fix,
            outlier_rejection=outlier_rejection,
            noise=noise,
        )
    check = gate_or_exit(run.result, run.fitted.centre_cov, gate)
    doc = result_to_document(run.result, run.ids, digest, fit_check=check)
    save_document(output, result_with(doc, scans=run.record.model_dump(mode="json")))
    return ScanFileRun(run, check)


def scans_json(run: ScanCalibrationRun) -> dict[str, Any]:
    """The scans record (:class:`schemas.calibration.ScanRecord`) and how many were used, as
    ``--json`` data."""
    return {**run.record.model_dump(mode="json"), "used": len(run.ids)}


def scans_summary(run: ScanCalibrationRun) -> str:
    """The approach, how many scans were used, and one line per rejected scan."""
    r = run.record
    lines = [f"scans        {len(run.ids)} of {r.scans} used ({r.approach}), {len(r.rejected)} rejected"]
    lines += [f"rejected     {line}" for line in rejection_lines(r.rejected)]
    return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class Measured:
    """A dataset file as centres: given, or fitted from its clouds (accepted scans only)."""

    data: CalibrationData
    digest: str
    scans: ScanData | None = None
    fitted: FittedScans | None = None

    @property
    def rejected(self) -> tuple[RejectedScan, ...]:
        """The scans left out (none for a dataset of centres)."""
        return () if self.fitted is None else self.fitted.rejected


def load_measured(dataset: Path, repeatability: float = DEFAULT_REPEATABILITY) -> Measured:
    """Read ``dataset``; if it has clouds, fit and judge every scan.

    Raises
    ------
    DocumentError
        A bad dataset file, a mix of clouds and centres, a missing cloud file, or too few
        accepted scans to work with.
    """
    doc, digest = read_document(dataset, CalibrationDataset)
    with about_file(dataset):
        if not has_clouds(doc):
            return Measured(dataset_to_data(doc), digest)
        scans = scans_from_dataset(doc, dataset.parent)
        fitted = fit_dataset_scans(scans, repeatability)
        return Measured(centre_data(scans, fitted), digest, scans, fitted)


def paper_table(rows: tuple[PaperRow, ...]) -> str:
    """The paper's figures per model (mm) beside the paper's own e and e_std."""
    headers = ["Section IV-A, mm", "diameter", "e", "e_max+", "e_max-", "e_std", "paper e", "paper e_std"]
    cells = [
        [
            r.label,
            mm(r.metrics.diameter),
            mm(r.metrics.e),
            f"{r.metrics.e_max_plus:+.4f}",
            f"{r.metrics.e_max_minus:+.4f}",
            mm(r.metrics.e_std),
            "" if r.paper_e is None else mm(r.paper_e),
            "" if r.paper_std is None else mm(r.paper_std),
        ]
        for r in rows
    ]
    return format_table(headers, cells)


def paper_json(rows: tuple[PaperRow, ...]) -> list[dict[str, Any]]:
    """``rows`` as JSON objects (mm)."""
    return [
        {
            "label": r.label,
            **{k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in asdict(r.metrics).items()},
            "paper_e": r.paper_e,
            "paper_std": r.paper_std,
        }
        for r in rows
    ]
