"""The ``grindcell`` command: simulate, plan, calibrate, evaluate, verify, store, re-check,
export and correct; blade, scan-blade, register, check-views and path — files in and out.

Progress goes to stderr, tables and ``--json`` output to stdout. Exit codes: 0 done (and the answer
is yes); 1 the command ran and the answer is no (``verify``: rejected, ``recheck``: drift,
``correct``: unreachable targets, or targets refused because they would need another arm
configuration, ``store active``: none active, ``register``: refused, ``path``:
infeasible waypoints, no check view accepted, or a robot program's approach or retract out of
reach above the belt, ``check-views``: a strip out of reach, ``robot
validate``: an implausible robot, e.g. lengths in metres declared as mm, ``check-poses``: a
parameter's predicted σ over the limits); 2 a bad file or degenerate data (including a set-up in
which the robot cannot show the sphere to the scanner), reported in one line naming the file and
field (``robot new`` / ``robot import``: the row and column, or the joint, and nothing is
written) — among them data that cannot be what it claims (``dataset import``, ``calibrate`` and
every dataset read: joint readings outside the robot's limits, degrees given as radians, metres
given as mm; the fix is printed); 3 ``calibrate``: NO-GO, a fit not to be believed (not converged,
or its χ² inconsistent with the declared or expected noise), each reason printed and nothing
written (``--accept-warnings`` writes it with the verdict recorded and exits 0). Typer's own usage
errors exit 2 as well. ``plan`` and ``calibrate`` warn of σ over the limits on stderr and still exit 0.
``cell up --scanner URL`` exits 2 on a URL it cannot use, naming the problem, before anything starts.

Every command that takes ``--robot`` takes a built-in robot name or a robot file, and
``--setup`` a cell-set-up file (``grindcell setup new``); ``verify``, ``correct`` and
``check-views`` read the robot from the result files they are given.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from libcal.identification import CalibrationResult
from schemas.calibration import CalibrationMethod, FitCheck
from schemas.truth import PoseSet
from services.cli._failures import exit_on_bad_input
from services.cli._fit_gate import AcceptOpt, GateOptions, fit_check_line, gate_or_exit
from services.cli._options import (
    JsonOpt,
    MaxAngleOpt,
    MaxLengthOpt,
    RepOpt,
    RobotOpt,
    SeedOpt,
    SetupOpt,
    SigmaOpt,
)
from services.cli._precision import warning_lines
from services.cli._report import (
    FIGURE_HEADERS,
    Steps,
    calibration_summary,
    figure_cells,
    figures_json,
    format_table,
    mm,
    note,
)
from services.cli._scans import (
    ApproachOpt,
    BadScansOpt,
    CloudFormatOpt,
    CloudsOpt,
    PitchScaleOpt,
    ScannerNoiseOpt,
    calibrate_scan_file,
    load_measured,
    paper_json,
    paper_table,
    parse_scanner_noise,
    references_clouds,
    save_scan_run,
    scans_summary,
)
from services.cli.entry import app, main  # the root: every other command is imported lazily there
from services.io import (
    about_file,
    data_to_dataset,
    load_dataset,
    load_plan,
    load_result,
    load_truth,
    result_to_document,
    save_document,
)
from services.workflows import (
    HAND_EYE_ONLY,
    MAX_ANGLE_SIGMA,
    MAX_LENGTH_SIGMA,
    Evaluation,
    PaperRow,
    RobotCell,
    ScanSettings,
    SigmaLimits,
    SimulatedRun,
    SimulationSettings,
    calibrate,
    compare_methods,
    controller_mismatch,
    evaluate,
    hand_eye_only,
    paper_rows,
    rejection_lines,
    result_warnings,
    simulate,
)
from services.workflows.archived import repeatability_of
from services.workflows.calibrate import CONTROLLER_MISMATCH_MM, Robust
from services.workflows.registry import DEFAULT_METHOD, DEFAULT_ROBOT, methods_help

__all__ = ["app", "main"]


def _sibling(path: Path, kind: str) -> Path:
    """``run.json`` → ``run.<kind>.json`` beside it."""
    return path.with_name(f"{path.stem}.{kind}{path.suffix or '.json'}")


@dataclass(frozen=True)
class _Written:
    """The files a simulation wrote."""

    dataset: Path
    truth: Path
    holdout: Path | None


def _save_run(run: SimulatedRun, dataset: Path, truth: Path, holdout: Path | None) -> _Written:
    """Write the training dataset, the ground truth and (if any) the held-out dataset."""
    save_document(dataset, data_to_dataset(run.train))
    save_document(truth, run.truth_document())
    if run.holdout is not None and holdout is not None:
        save_document(holdout, data_to_dataset(run.holdout))
        return _Written(dataset, truth, holdout)
    return _Written(dataset, truth, None)


def _planned_run(
    plan: Path, centre_sigma: float, repeatability: float, seed: int, holdout: int
) -> tuple[SimulationSettings, RobotCell]:
    """Simulation settings that measure at the targets of the pose-plan file ``plan``, and the
    plan's robot in the plan's set-up (any robot: built-in or from a file)."""
    data, doc = load_plan(plan)
    with about_file(plan):
        settings = SimulationSettings(
            doc.robot.name,
            len(data.q),
            "planned",
            centre_sigma,
            repeatability,
            seed,
            holdout,
            planned=tuple(tuple(float(v) for v in q) for q in data.q),
        )
        return settings, RobotCell(data.nominal.robot, data.setup)


def simulate_command(
    output: Annotated[Path, typer.Option("-o", "--output", help="Dataset file to write.")],
    truth: Annotated[
        Path | None,
        typer.Option("--truth", help="Ground-truth file [default: <output>.truth.json]."),
    ] = None,
    robot: RobotOpt = DEFAULT_ROBOT,
    setup: SetupOpt = None,
    poses: Annotated[int, typer.Option("--poses", min=1, help="Training poses.")] = 80,
    pose_set: Annotated[PoseSet, typer.Option("--pose-set", help="How poses are drawn.")] = ("physical"),
    centre_sigma: SigmaOpt = 0.015,
    repeatability: RepOpt = 0.11,
    seed: SeedOpt = 0,
    holdout: Annotated[
        int,
        typer.Option("--holdout", min=0, help="Held-out poses, written to <output>.holdout.json."),
    ] = 0,
    plan: Annotated[
        Path | None,
        typer.Option(
            "--plan",
            help="Measure at the targets of this pose plan (grindcell plan); its robot, set-up "
            "and pose count replace --robot, --setup and --poses.",
        ),
    ] = None,
    clouds: CloudsOpt = False,
    cloud_format: CloudFormatOpt = "ply",
    pitch_scale: PitchScaleOpt = 2.0,
    bad_scans: BadScansOpt = 0,
) -> None:
    """Simulate a calibration run: a dataset, its ground truth, and optionally held-out poses.

    Any robot, built-in or a robot file, in its set-up (--setup, else the built-in cell, else a
    generic one); abb-irb6650s has the seed paper's Table II errors, other robots random DH
    errors from --seed. With --clouds the datasets reference one simulated scan per pose (written into
    <dataset stem>.clouds/) instead of sphere centres.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        cell = None
        if plan is None:
            settings = SimulationSettings(
                robot, poses, pose_set, centre_sigma, repeatability, seed, holdout, setup=setup
            )
        else:
            settings, cell = _planned_run(plan, centre_sigma, repeatability, seed, holdout)
        s = settings
        steps(f"simulating {s.poses} + {holdout} {s.pose_set} poses on {s.robot}, seed {seed}")
        run = simulate(settings, cell)
        truth_path, holdout_path = truth or _sibling(output, "truth"), _sibling(output, "holdout")
        if clouds:
            steps(f"scanning the poses (pitch × {pitch_scale}), writing {cloud_format} clouds")
            scan_settings = ScanSettings(pitch_scale, cloud_format, bad_scans)
            lines = save_scan_run(run, scan_settings, output, truth_path, holdout_path)
        else:
            steps("writing files")
            written = _save_run(run, output, truth_path, holdout_path)
            paths = (written.dataset, written.truth, written.holdout)
            lines = [f"wrote {path}" for path in paths if path is not None]
    typer.echo("\n".join(lines))


@dataclass(frozen=True)
class _Calibrated:
    """A calibration written: the result and its fit check."""

    result: CalibrationResult
    check: FitCheck


def _calibrate_file(
    dataset: Path,
    output: Path,
    method: CalibrationMethod,
    robust: Robust,
    fix: list[str],
    gate: GateOptions,
    outlier_rejection: bool = True,
    max_iterations: int = 50,
) -> _Calibrated:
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
    return _Calibrated(result, check)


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
    """
    limits = SigmaLimits(max_length_sigma, max_angle_sigma)
    gate = GateOptions(centre_sigma, repeatability, accept_warnings, limits)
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
            result, check, scans = run.result, run.check, scans_summary(run.run)
        else:
            if noise is not None:
                raise ValueError("--scanner-noise: weights sphere fits, so it applies to raw scans only")
            steps(f"calibrating {dataset} with {method}")
            done = _calibrate_file(
                dataset, output, method, robust, fix or [], gate, outlier_rejection, max_iterations
            )
            result, check, scans = done.result, done.check, ""
    typer.echo(calibration_summary(result))
    typer.echo(fit_check_line(check))
    if scans:
        typer.echo(scans)
    for line in warning_lines(result_warnings(result, limits), "the fit"):
        note(line)
    typer.echo(f"wrote {output}")


def _evaluate_files(
    result_path: Path, dataset: Path, truth: Path | None
) -> tuple[Evaluation, tuple[PaperRow, ...]]:
    """Figures of the result at the dataset's poses, against measured (or true) centres; and, if
    the dataset has clouds (its centres then fitted), the paper's Section IV-A figures."""
    result, doc = load_result(result_path)
    measured = load_measured(dataset, repeatability_of(doc))
    data, digest = measured.data, measured.digest
    if digest == doc.dataset_sha256:
        note(
            f"warning: {dataset} is the dataset {result_path} was fitted to: these are fit "
            "residuals, not held-out figures"
        )
    q = data.observations.q
    with about_file(dataset):
        paper: tuple[PaperRow, ...] = ()
        if measured.scans is not None and measured.fitted is not None:
            scans, fitted = measured.scans, measured.fitted
            hand_eye = hand_eye_only(result.prior, scans.q[fitted.used], fitted.centres_S)
            paper = paper_rows(result, scans, fitted, hand_eye)
            if hand_eye is None:
                note(f"note: {dataset}: too few scans to fit T_S_B and c_E alone; no '{HAND_EYE_ONLY}' row")
            for line in rejection_lines(measured.rejected):
                note(f"rejected scan {line}")
        if truth is None:
            return evaluate(result, q, data.observations.centres_S, "measured"), paper
        true, _ = load_truth(truth)
        with about_file(truth):
            return evaluate(result, q, true.predict_centres(q), "true"), paper


def _evaluation_table(evaluation: Evaluation) -> str:
    rows = [
        ["calibrated", *figure_cells(evaluation.calibrated)],
        ["prior (nominal DH)", *figure_cells(evaluation.prior)],
    ]
    return format_table([f"vs {evaluation.reference} centres", *FIGURE_HEADERS], rows)


def evaluate_command(
    result: Annotated[Path, typer.Argument(help="Calibration result file.")],
    dataset: Annotated[Path, typer.Argument(help="Dataset of poses not used in the fit.")],
    truth: Annotated[
        Path | None,
        typer.Option("--truth", help="Compare with the true centres of a simulation instead."),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Held-out figures (mean, RMS, p95, max, mm) of a result on a dataset's poses.

    For a dataset of raw scans the centres are fitted from the clouds (rejected scans left out)
    and the seed paper's Section IV-A figures are shown before and after, beside the paper's.
    """
    with exit_on_bad_input():
        Steps(1)(f"evaluating {result} on {dataset}")
        evaluation, paper = _evaluate_files(result, dataset, truth)
    if as_json:
        out: dict[str, object] = {
            "result": str(result),
            "dataset": str(dataset),
            "reference": evaluation.reference,
            "calibrated": figures_json(evaluation.calibrated),
            "prior": figures_json(evaluation.prior),
        }
        if paper:
            out["paper_iv_a"] = paper_json(paper)
        typer.echo(json.dumps(out, indent=2))
    else:
        typer.echo(_evaluation_table(evaluation))
        if paper:
            typer.echo("")
            typer.echo(paper_table(paper))


def compare_command(
    seed: SeedOpt = 0,
    robot: RobotOpt = DEFAULT_ROBOT,
    setup: SetupOpt = None,
    poses: Annotated[int, typer.Option("--poses", min=4, help="Training poses (equal-posture pairs).")] = 100,
    holdout: Annotated[int, typer.Option("--holdout", min=1, help="Held-out poses.")] = 50,
    centre_sigma: SigmaOpt = 0.015,
    repeatability: RepOpt = 0.11,
    as_json: JsonOpt = False,
) -> None:
    """The three methods side by side on one simulated cell, against held-out true centres."""
    with exit_on_bad_input():
        steps = Steps(4)
        steps(f"simulating {poses} paper-pairs poses + {holdout} held out on {robot}, seed {seed}")
        run = simulate(
            SimulationSettings(
                robot, poses, "paper-pairs", centre_sigma, repeatability, seed, holdout, setup=setup
            )
        )
        rows = compare_methods(run, steps)
    if as_json:
        out = [
            {
                "method": r.method,
                "identified": r.identified,
                "parameters": r.parameters,
                "fit_rms": r.fit_rms,
                "heldout": figures_json(r.heldout),
                "seconds": r.seconds,
            }
            for r in rows
        ]
        typer.echo(json.dumps(out, indent=2))
        return
    table = [
        [
            r.method,
            f"{r.identified}/{r.parameters}",
            mm(r.fit_rms),
            *figure_cells(r.heldout)[1:],
            f"{1e3 * r.seconds:.1f}",
        ]
        for r in rows
    ]
    headers = ["method", "params", "fit RMS mm", *FIGURE_HEADERS[1:], "ms"]
    typer.echo(f"held-out error against the true centres at {holdout} poses:")
    typer.echo(format_table(headers, table))


def demo_command(
    output_dir: Annotated[Path, typer.Option("--output-dir", help="Where the files are written.")] = Path(
        "out/demo"
    ),
    robot: RobotOpt = DEFAULT_ROBOT,
    setup: SetupOpt = None,
    poses: Annotated[int, typer.Option("--poses", min=1, help="Training poses.")] = 80,
    holdout: Annotated[int, typer.Option("--holdout", min=1, help="Held-out poses.")] = 40,
    seed: SeedOpt = 0,
) -> None:
    """Simulate → calibrate → evaluate, end to end (noisy, physical poses): by default on the seed
    paper's cell; any robot (built-in or a file) in its set-up."""
    with exit_on_bad_input():
        steps = Steps(4)
        steps(f"simulating {poses} + {holdout} physical poses on {robot}, seed {seed}")
        run = simulate(SimulationSettings(robot, poses, "physical", seed=seed, holdout=holdout, setup=setup))
        written = _save_run(
            run,
            output_dir / "dataset.json",
            output_dir / "truth.json",
            output_dir / "holdout.json",
        )
        held, result_path = output_dir / "holdout.json", output_dir / "result.json"
        steps(f"calibrating {written.dataset} with identified")
        result = _calibrate_file(written.dataset, result_path, "identified", "none", [], GateOptions()).result
        steps(f"evaluating on {held}")
        measured, _ = _evaluate_files(result_path, held, None)
        steps("evaluating against the true centres")
        true, _ = _evaluate_files(result_path, held, written.truth)
    typer.echo(calibration_summary(result))
    typer.echo("")
    typer.echo(f"held-out prediction error of the sphere centre in {{S}} at {holdout} poses:")
    typer.echo(_evaluation_table(measured))
    typer.echo("")
    typer.echo(_evaluation_table(true))
    typer.echo("")
    for label, path in (
        ("dataset", written.dataset),
        ("held-out", held),
        ("truth", written.truth),
        ("result", result_path),
    ):
        typer.echo(f"{label:<9} {path}")


if __name__ == "__main__":
    main()
