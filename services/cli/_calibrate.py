"""``grindcell calibrate``: a dataset (fitted centres or raw scans) → a judged result file.

Its own module so that calibrating imports the calibration code and the files it reads and
writes, not the simulation, comparison and export stacks of ``services.cli.main`` (issue 16:
``grindcell calibrate`` of 80 poses ≤ 1 s wall; ``tests/test_startup_imports.py`` holds it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from libcal.identification import CalibrationResult
from schemas.calibration import CalibrationMethod, FitCheck
from services.cli._failures import exit_on_bad_input
from services.cli._fit_gate import AcceptOpt, GateOptions, fit_check_line, gate_or_exit
from services.cli._options import JsonOpt, MaxAngleOpt, MaxLengthOpt, RepOpt, SigmaOpt
from services.cli._precision import warning_lines
from services.cli._report import Steps, calibration_json, calibration_summary, note
from services.cli._scans import (
    ApproachOpt,
    ScannerNoiseOpt,
    calibrate_scan_file,
    parse_scanner_noise,
    references_clouds,
    scans_json,
    scans_summary,
)
from services.io import about_file, load_dataset, result_to_document, save_document
from services.workflows import (
    MAX_ANGLE_SIGMA,
    MAX_LENGTH_SIGMA,
    ScanCalibrationRun,
    SigmaLimits,
    calibrate,
    controller_mismatch,
    result_warnings,
)
from services.workflows.calibrate import CONTROLLER_MISMATCH_MM, Robust
from services.workflows.registry import DEFAULT_METHOD, methods_help

__all__ = ["Calibrated", "calibrate_command", "calibrate_file"]


@dataclass(frozen=True)
class Calibrated:
    """A calibration written: the result and its fit check."""

    result: CalibrationResult
    check: FitCheck


def calibrate_file(
    dataset: Path,
    output: Path,
    method: CalibrationMethod,
    robust: Robust,
    fix: list[str],
    gate: GateOptions,
    outlier_rejection: bool = True,
    max_iterations: int = 50,
) -> Calibrated:
    """Load ``dataset``, calibrate it, judge the fit (NO-GO: exit 3, nothing written unless
    ``gate.accept_warnings``), write the result document to ``output``."""
    data, digest = load_dataset(dataset)
    mismatch = controller_mismatch(data)
    if mismatch is not None and mismatch > CONTROLLER_MISMATCH_MM:
        note(
            f"warning: {dataset}: observations' T_B_E differ from the robot model by up to "
            f"{mismatch:.3f} mm — is this the robot model the controller uses?"
        )
    with about_file(dataset):
        result = calibrate(
            data,
            method,
            robust=robust,
            fix=fix,
            outlier_rejection=outlier_rejection,
            max_iterations=max_iterations,
        )
    check = gate_or_exit(result, data.observations.centre_cov, gate)
    save_document(output, result_to_document(result, data.ids, digest, fit_check=check))
    return Calibrated(result, check)


def calibrate_command(
    dataset: Annotated[Path, typer.Argument(help="Calibration dataset file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Result file to write.")],
    method: Annotated[CalibrationMethod, typer.Option("--method", help=methods_help())] = DEFAULT_METHOD,
    robust: Annotated[Robust, typer.Option("--robust", help="Robust loss (identified only).")] = "none",
    fix: Annotated[
        list[str] | None,
        typer.Option("--fix", help="Hold this parameter at the prior (repeatable)."),
    ] = None,
    approach: ApproachOpt = "two-stage",
    repeatability: RepOpt = 0.11,
    max_length_sigma: MaxLengthOpt = MAX_LENGTH_SIGMA,
    max_angle_sigma: MaxAngleOpt = MAX_ANGLE_SIGMA,
    centre_sigma: SigmaOpt = 0.015,
    accept_warnings: AcceptOpt = False,
    max_iterations: Annotated[
        int, typer.Option("--max-iterations", min=1, help="Levenberg–Marquardt iterations (identified).")
    ] = 50,
    outlier_rejection: Annotated[
        bool,
        typer.Option(
            "--outlier-rejection/--no-outlier-rejection",
            help="Leave out poses (whole scans) whose centre is a gross error (identified; on by default).",
        ),
    ] = True,
    scanner_noise: ScannerNoiseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Calibrate a dataset and write the result file.

    A dataset of raw scans (clouds) is fitted scan by scan; rejected scans are listed, recorded
    in the result, and left out. --approach applies to raw scans only; --repeatability is added
    to fitted scans' covariance. Warns (stderr) of every estimated parameter whose fitted σ is
    over --max-length-sigma / --max-angle-sigma: the poses left it poorly determined.

    The fit is then judged: not converged, or residuals inconsistent with the noise (a two-sided
    χ² test at p < 1e-3 against the dataset's centre_cov, else against --centre-sigma and
    --repeatability) is a NO-GO: every reason is printed, nothing is written and the exit code is
    3, unless --accept-warnings (the verdict is then recorded in the result).
    Poses whose centre is a gross error are found by a robust fit and a studentised test
    (χ²₃ > 21.11, α = 1e-4 per pose), listed, recorded in the result and left out of the fit
    (--no-outlier-rejection: kept, and then the χ² test above is what catches them).
    --scanner-noise declares the scanner's noise model (σ along the view ray and across it):
    each raw scan's sphere fit is then weighted by it (without it: unweighted).
    --json prints the summary as data (mm): the fit, its fit_check record, the scans record of raw
    scans, the σ warnings and the file written (null after a NO-GO, exit 3).
    """
    limits = SigmaLimits(max_length_sigma, max_angle_sigma)
    gate = GateOptions(centre_sigma, repeatability, accept_warnings, limits, as_json)
    scans: ScanCalibrationRun | None = None
    with exit_on_bad_input():
        steps = Steps(1)
        noise = parse_scanner_noise(scanner_noise)
        if references_clouds(dataset):
            if method != "identified" or robust != "none":
                raise ValueError("method: raw scans are calibrated with identified only, without --robust")
            steps(f"fitting every scan of {dataset}, calibrating ({approach})")
            run = calibrate_scan_file(
                dataset, output, approach, repeatability, fix or [], gate, outlier_rejection, noise
            )
            result, check, scans = run.result, run.check, run.run
        else:
            if noise is not None:
                raise ValueError("--scanner-noise: weights sphere fits, so it applies to raw scans only")
            steps(f"calibrating {dataset} with {method}")
            done = calibrate_file(
                dataset, output, method, robust, fix or [], gate, outlier_rejection, max_iterations
            )
            result, check = done.result, done.check
    warnings = warning_lines(result_warnings(result, limits), "the fit")
    for line in warnings:
        note(line)
    if as_json:
        data = {
            **calibration_json(result),
            "fit_check": check.model_dump(mode="json"),
            "scans": None if scans is None else scans_json(scans),
            "warnings": warnings,
            "output": str(output),
        }
        typer.echo(json.dumps(data, indent=2))
        return
    typer.echo(calibration_summary(result))
    typer.echo(fit_check_line(check))
    if scans is not None:
        typer.echo(scans_summary(scans))
    typer.echo(f"wrote {output}")
