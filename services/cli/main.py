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

from schemas.truth import PoseSet
from services.cli._calibrate import calibrate_command, calibrate_file
from services.cli._failures import exit_on_bad_input
from services.cli._fit_gate import GateOptions
from services.cli._options import (
    JsonOpt,
    RepOpt,
    RobotOpt,
    SeedOpt,
    SetupOpt,
    SigmaOpt,
)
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
    BadScansOpt,
    CloudFormatOpt,
    CloudsOpt,
    PitchScaleOpt,
    load_measured,
    paper_json,
    paper_table,
    save_scan_run,
)
from services.cli.entry import app, main  # the root: every other command is imported lazily there
from services.io import (
    about_file,
    data_to_dataset,
    load_plan,
    load_result,
    load_truth,
    save_document,
)
from services.workflows import (
    HAND_EYE_ONLY,
    Evaluation,
    PaperRow,
    RobotCell,
    ScanSettings,
    SimulatedRun,
    SimulationSettings,
    compare_methods,
    evaluate,
    hand_eye_only,
    paper_rows,
    rejection_lines,
    simulate,
)
from services.workflows.archived import repeatability_of
from services.workflows.registry import DEFAULT_ROBOT

__all__ = ["app", "calibrate_command", "main"]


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
        result = calibrate_file(written.dataset, result_path, "identified", "none", [], GateOptions()).result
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
