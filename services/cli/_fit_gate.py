"""The fit's own go/no-go on the command line: print every reason, refuse (exit 3) or, asked to,
write the result with the verdict recorded."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Annotated

import typer

from libcal import FloatArray
from libcal.identification import CalibrationResult
from schemas.calibration import FitCheck
from services.cli._failures import EXIT_NO_GO
from services.cli._precision import warning_lines
from services.cli._report import calibration_json, calibration_summary, note
from services.io import fit_check_record
from services.workflows import (
    DEFAULT_CENTRE_SIGMA,
    DEFAULT_REPEATABILITY,
    SigmaLimits,
    judge_fit,
    result_warnings,
)

AcceptOpt = Annotated[
    bool,
    typer.Option(
        "--accept-warnings",
        help="Write a NO-GO result anyway, its verdict and reasons recorded in it (exit 0).",
    ),
]


@dataclass(frozen=True)
class GateOptions:
    """The noise a fit is judged against (when the data declares none), whether a NO-GO is written,
    and the σ limits whose excess a refusal names as a likely cause (poses that left parameters
    poorly determined); ``as_json``: a refusal's summary on stdout is ``--json`` data."""

    centre_sigma: float = DEFAULT_CENTRE_SIGMA
    repeatability: float = DEFAULT_REPEATABILITY
    accept_warnings: bool = False
    sigma_limits: SigmaLimits | None = None
    as_json: bool = False


def gate_or_exit(result: CalibrationResult, centre_cov: FloatArray | None, options: GateOptions) -> FitCheck:
    """Judge ``result`` (:func:`services.workflows.judge_fit`) and return the record to write.

    A NO-GO prints the calibration summary (stdout) and each reason (stderr), and exits with
    :data:`EXIT_NO_GO` before anything is written, unless ``options.accept_warnings``. With
    ``options.as_json`` the refusal's summary is :func:`calibration_json` with the ``fit_check``
    record and ``"output": null``; a NO-GO written on request is left to the caller's output.
    """
    verdict = judge_fit(
        result, centre_cov, centre_sigma=options.centre_sigma, repeatability=options.repeatability
    )
    record = fit_check_record(
        verdict.reasons, verdict.consistency, verdict.noise, accepted_warnings=options.accept_warnings
    )
    if not verdict.go:
        if not options.as_json:
            typer.echo(calibration_summary(result))
        elif not options.accept_warnings:
            refused = {
                **calibration_json(result),
                "fit_check": record.model_dump(mode="json"),
                "output": None,
            }
            typer.echo(json.dumps(refused, indent=2))
        for reason in verdict.reasons:
            note(f"NO-GO {reason.name}: {reason.message}")
        if verdict.consistency is not None:
            note(f"(the residuals were tested against {verdict.noise})")
        if not options.accept_warnings:
            if options.sigma_limits is not None:
                for line in warning_lines(result_warnings(result, options.sigma_limits), "the fit"):
                    note(line)
            note(
                "grindcell: the fit is not to be believed; nothing written "
                "(--accept-warnings writes it with the verdict recorded)"
            )
            raise typer.Exit(EXIT_NO_GO)
        note("warning: --accept-warnings: writing the NO-GO result, its reasons recorded in it")
    return record


def fit_check_line(check: FitCheck) -> str:
    """One line for the calibration summary: the verdict and the χ² figures."""
    chi2 = (
        ""
        if check.chi2 is None
        else f": χ² {check.chi2:.4g} on {check.dof} dof, p = {check.p_value:.2g} against {check.noise}"
    )
    written = " (written by --accept-warnings)" if check.accepted_warnings else ""
    return f"fit check    {check.verdict.upper()}{written}{chi2}"
