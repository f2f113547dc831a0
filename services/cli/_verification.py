"""``grindcell verify`` and ``grindcell recheck``: is a calibration good enough, is it still valid?

Both answer a question with their exit code: 0 yes (accepted; no drift), 1 no (rejected; drift
detected), 2 the input could not be used.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from libcal.verification import AcceptanceThresholds, AcceptanceVerdict
from schemas.calibration import CalibrationResultDocument
from schemas.verification import CalibrationRef
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt, ResultArg
from services.cli._report import FIGURE_HEADERS, Steps, figure_cells, format_table, mm, note
from services.cli._scans import load_measured
from services.io import (
    about_file,
    acceptance_record,
    document_data,
    holdout_record,
    load_dataset,
    load_result,
    load_thresholds,
    recheck_report,
    result_content_sha256,
    result_with,
    save_document,
)
from services.workflows import Verification, recheck_data, rejection_lines, scan_metrics, verify
from services.workflows.archived import repeatability_of

DatasetArg = Annotated[Path, typer.Argument(help="Dataset file.")]


def _thresholds(file: Path | None, overrides: dict[str, float | None]) -> AcceptanceThresholds:
    """Thresholds from ``file`` (default: libcal's), with the options that were given on top."""
    base = load_thresholds(file) if file is not None else AcceptanceThresholds()
    given = {k: v for k, v in overrides.items() if v is not None}
    for name, value in given.items():
        if value <= 0:
            raise ValueError(f"--{name.replace('_', '-')}: must be positive, got {value}")
    return AcceptanceThresholds(**{**base.as_dict(), **given})


def verdict_text(verdict: AcceptanceVerdict) -> str:
    """The checks as a table and the verdict in one line."""
    rows = [
        [c.name, f"{c.value:.4g}", f"{c.limit:.4g}", "pass" if c.passed else "FAIL"] for c in verdict.checks
    ]
    table = format_table(["check", "value", "limit", ""], rows)
    failed = ", ".join(c.name for c in verdict.failed)
    line = "verdict      GO: accepted" if verdict.accepted else f"verdict      NO-GO: failed {failed}"
    return f"{table}\n{line}"


def verification_text(v: Verification) -> str:
    """The k-fold figures per fold and pooled, the hold-out set's, then the verdict."""
    rows = [[f"fold {i + 1}", *figure_cells(f)] for i, f in enumerate(v.crossval.folds)]
    rows.append(["pooled", *figure_cells(v.crossval.pooled)])
    if v.holdout is not None:
        rows.append(["hold-out set", *figure_cells(v.holdout)])
    figures = format_table([f"k-fold (k = {v.crossval.k}), measured", *FIGURE_HEADERS], rows)
    return f"{figures}\n\n{verdict_text(v.verdict)}"


def _verified_copy(
    doc: CalibrationResultDocument, v: Verification, holdout_sha: str | None
) -> CalibrationResultDocument:
    """``doc`` with the verdict and figures recorded; a stored version number does not carry over."""
    return result_with(
        doc,
        without={"version"},
        acceptance=acceptance_record(v.verdict),
        holdout=holdout_record(
            v.crossval, kfold_seed=v.seed, holdout=v.holdout, holdout_dataset_sha256=holdout_sha
        ),
    )


def verify_command(
    result: ResultArg,
    dataset: Annotated[Path, typer.Argument(help="The dataset the result was fitted to.")],
    k: Annotated[int, typer.Option("--k", min=2, help="Folds of the cross-validation.")] = 5,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the fold shuffle.")] = 0,
    holdout: Annotated[
        Path | None, typer.Option("--holdout", help="A dataset of poses not used in the fit.")
    ] = None,
    thresholds_file: Annotated[
        Path | None,
        typer.Option("--thresholds-file", help="Thresholds (grindcell.acceptance-thresholds/1)."),
    ] = None,
    holdout_rms_max: Annotated[float | None, typer.Option("--holdout-rms-max", help="mm")] = None,
    holdout_max_max: Annotated[float | None, typer.Option("--holdout-max-max", help="mm")] = None,
    residual_rms_max: Annotated[float | None, typer.Option("--residual-rms-max", help="mm")] = None,
    condition_number_max: Annotated[float | None, typer.Option("--condition-number-max")] = None,
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="Write a copy of the result with the verdict recorded."),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """k-fold (and hold-out) figures and the go/no-go verdict of a calibration.

    The held-out checks use the hold-out set if given, else the pooled k-fold figures (both
    against measured centres, noise included). Thresholds: libcal's defaults, or the file, with
    the limit options on top. A dataset of raw scans is fitted scan by scan (the accepted centres
    are cross-validated) and adds the checks of the seed paper's e and e_std on its points.
    Exit code 0: accepted; 1: rejected; 2: unusable input.
    """
    with exit_on_bad_input():
        thresholds = _thresholds(
            thresholds_file,
            {
                "holdout_rms_max": holdout_rms_max,
                "holdout_max_max": holdout_max_max,
                "residual_rms_max": residual_rms_max,
                "condition_number_max": condition_number_max,
            },
        )
        steps = Steps(2)
        lib, doc = load_result(result)
        measured = load_measured(dataset, repeatability_of(doc))
        data, digest = measured.data, measured.digest
        for line in rejection_lines(measured.rejected):
            note(f"rejected scan {line}")
        if digest != doc.dataset_sha256:
            note(
                f"warning: {dataset} is not the dataset {result} was fitted to: the k-fold figures "
                "are of the method on these poses"
            )
        held, held_sha = None, None
        if holdout is not None:
            held_set = load_measured(holdout, repeatability_of(doc))
            held, held_sha = held_set.data, held_set.digest
        steps(f"{k}-fold cross-validation of {doc.method} on {dataset}")
        with about_file(dataset):
            paper = None
            if measured.scans is not None and measured.fitted is not None:
                paper = scan_metrics(lib.model, measured.scans, measured.fitted)
            v = verify(lib, data, thresholds, k=k, seed=seed, holdout=held, paper=paper)
        steps("judging")
        verified = _verified_copy(doc, v, held_sha)
        if output is not None:
            save_document(output, verified)
    if as_json:
        out = {"result": str(result), "dataset": str(dataset), "accepted": v.verdict.accepted}
        out |= {k_: document_data(verified)[k_] for k_ in ("acceptance", "holdout")}
        out["output"] = None if output is None else str(output)
        typer.echo(json.dumps(out, indent=2))
    else:
        typer.echo(verification_text(v))
        if output is not None:
            typer.echo(f"wrote {output}")
    if not v.verdict.accepted:
        raise typer.Exit(EXIT_NEGATIVE)


def recheck_command(
    result: ResultArg,
    dataset: Annotated[Path, typer.Argument(help="Fresh scans (a handful of poses).")],
    alpha: Annotated[
        float,
        typer.Option("--alpha", min=0.0, max=1.0, help="False-alarm rate."),
    ] = 0.01,
    sigma: Annotated[
        float | None,
        typer.Option("--sigma", min=0.0, help="Centre noise per axis, mm [default: from the fit]."),
    ] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="Write the report (grindcell.recheck-report/1).")
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Does a stored calibration still explain fresh scans? A χ² test with its p-value.

    Exit code 0: no significant change; 1: drift detected (p < alpha); 2: unusable input.
    """
    with exit_on_bad_input():
        Steps(1)(f"re-checking {result} on {dataset}")
        lib, doc = load_result(result)
        data, digest = load_dataset(dataset)
        with about_file(dataset):
            check, s = recheck_data(lib, data, alpha=alpha, sigma=sigma)
        ref = CalibrationRef(cell_id=doc.cell_id, version=doc.version, sha256=result_content_sha256(doc))
        report = recheck_report(check, ref, digest, s)
        if output is not None:
            save_document(output, report)
    if as_json:
        typer.echo(json.dumps(document_data(report), indent=2))
    else:
        off = ", ".join(f"{mm(o)} ± {mm(e)}" for o, e in zip(check.offset, check.offset_sigma, strict=True))
        typer.echo(
            "\n".join(
                [
                    f"re-check     {check.n} poses, RMS {mm(check.rms)} mm, σ = {mm(s)} mm per axis",
                    f"test         χ² = {check.chi2:.2f} on {check.dof} dof, p = {check.p_value:.3g}, "
                    f"α = {check.alpha}",
                    f"offset       ({off}) mm in {{S}}",
                    f"verdict      {check.message}",
                ]
            )
        )
        if output is not None:
            typer.echo(f"wrote {output}")
    if check.drift_detected:
        raise typer.Exit(EXIT_NEGATIVE)
