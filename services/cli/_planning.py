"""``grindcell plan`` and ``grindcell check-poses``: poses planned for any robot and set-up, and
each parameter's σ predicted from a pose set before the robot moves."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from libcal import CellModel, FloatArray
from schemas.calibration import CalibrationDataset
from schemas.planning import Criterion
from schemas.planning import PosePlan as PlanDocument
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt, MaxAngleOpt, MaxLengthOpt, RobotOpt, SetupOpt
from services.cli._precision import sigma_json, sigma_table, warning_lines
from services.cli._report import Steps, mm, note
from services.io import (
    DocumentError,
    about_file,
    load_dataset,
    load_plan,
    load_setup,
    plan_to_document,
    read_json,
    save_document,
)
from services.workflows import (
    DEFAULT_PLAN_SIGMA,
    MAX_ANGLE_SIGMA,
    MAX_LENGTH_SIGMA,
    PlannedCell,
    PlanSettings,
    PoseCheck,
    SigmaLimits,
    check_poses,
    default_setup,
    plan_cell,
)
from services.workflows.registry import DEFAULT_ROBOT

SigmaOpt = Annotated[
    float,
    typer.Option("--sigma", min=0.0, help="Centre noise per axis for the prediction, mm."),
]


def plan_summary(planned: PlannedCell, limits: SigmaLimits) -> str:
    """What the plan promises: poses, identified parameters, predicted accuracy and σ, travel."""
    p = planned.plan
    names = ", ".join(b.name for b in planned.obstacles) or "none"
    return "\n".join(
        [
            f"planned      {len(p.q)} poses from {p.n_candidates} feasible candidates "
            f"(criterion {p.criterion}, value {p.criterion_value:.4g})",
            f"identified   {len(p.identified)} of {len(planned.nominal.parameter_names())} parameters",
            f"predicted    held-out centre RMS {mm(p.predicted_rms)} mm at σ = {mm(p.sigma)} mm per axis",
            f"travel       {p.travel:.2f} rad (sum of the largest joint move from pose to pose)",
            f"obstacles    {names}",
            "",
            f"predicted σ of each parameter before moving (at {mm(p.sigma)} mm per axis):",
            sigma_table(p.identified, p.predicted_std, limits),
        ]
    )


def plan_json(planned: PlannedCell, limits: SigmaLimits, output: Path) -> dict[str, Any]:
    """What :func:`plan_summary` says, as ``--json`` data (mm, rad), and the file written."""
    p = planned.plan
    return {
        "poses": len(p.q),
        "candidates": p.n_candidates,
        "criterion": p.criterion,
        "criterion_value": p.criterion_value,
        "identified": list(p.identified),
        "parameters": len(planned.nominal.parameter_names()),
        "predicted_rms": p.predicted_rms,
        "sigma": p.sigma,
        "travel_rad": p.travel,
        "obstacles": [b.name for b in planned.obstacles],
        "limits": {"length_mm": limits.length, "angle_rad": limits.angle},
        "predicted_std": sigma_json(p.identified, p.predicted_std),
        "over": [w.name for w in limits.warnings(p.identified, p.predicted_std)],
        "output": str(output),
    }


def plan_command(
    output: Annotated[Path, typer.Option("-o", "--output", help="Pose-plan file to write.")],
    robot: RobotOpt = DEFAULT_ROBOT,
    setup: SetupOpt = None,
    poses: Annotated[int, typer.Option("--poses", min=1, help="Poses to plan.")] = 40,
    criterion: Annotated[
        Criterion,
        typer.Option("--criterion", help="i: least mean prediction variance; d: D-optimal."),
    ] = "i",
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the candidate draw.")] = 0,
    candidates: Annotated[
        int, typer.Option("--candidates", min=1, help="Reachable, visible candidates to draw.")
    ] = 1500,
    sigma: SigmaOpt = DEFAULT_PLAN_SIGMA,
    max_length_sigma: MaxLengthOpt = MAX_LENGTH_SIGMA,
    max_angle_sigma: MaxAngleOpt = MAX_ANGLE_SIGMA,
    as_json: JsonOpt = False,
) -> None:
    """Plan calibration poses: observable, visible, collision-free, in a short tour.

    Any 6-axis robot, built-in or a robot file, in its set-up: abb-irb6650s the seed cell (prior
    T_S_B, c_E, obstacles: scanner housing, floor, belt grinder), ur10 its cell without
    obstacles, any other robot the generic set-up — or --setup FILE. Prints the accuracy and each
    parameter's σ predicted before moving, and warns of σ over --max-length-sigma /
    --max-angle-sigma. --json prints the same as data (mm, rad).
    """
    with exit_on_bad_input():
        steps = Steps(2)
        limits = SigmaLimits(max_length_sigma, max_angle_sigma)
        steps(f"planning {poses} poses on {robot} from {candidates} candidates, seed {seed}")
        planned = plan_cell(PlanSettings(robot, poses, criterion, seed, candidates, sigma, setup))
        steps(f"writing {output}")
        doc = plan_to_document(
            planned.nominal,
            planned.volume,
            planned.obstacles,
            planned.plan,
            seed=seed,
            link_radius=planned.link_radius,
        )
        save_document(output, doc)
    p = planned.plan
    for line in warning_lines(limits.warnings(p.identified, p.predicted_std), "the plan"):
        note(line)
    if as_json:
        typer.echo(json.dumps(plan_json(planned, limits, output), indent=2))
        return
    typer.echo(plan_summary(planned, limits))
    typer.echo(f"wrote {output}")


def _poses_of(path: Path, setup: Path | None) -> tuple[CellModel, FloatArray, str]:
    """The prior cell and the joint readings (N, n) rad of a dataset or a pose-plan file.

    The set-up: ``setup`` if given, else the file's own prior, else the robot's default.
    """
    data = read_json(path)
    kind = data.get("schema_id") if isinstance(data, dict) else None
    prior: CellModel | None
    if kind == PlanDocument.schema_id_value():
        plan, _ = load_plan(path)
        robot, q, prior = plan.nominal.robot, plan.q, plan.nominal
    elif kind == CalibrationDataset.schema_id_value():
        dataset, _ = load_dataset(path)
        robot, q, prior = dataset.robot, dataset.observations.q, dataset.prior
    else:
        raise DocumentError(
            path,
            f"schema_id: {kind!r}; expected a calibration dataset "
            f"({CalibrationDataset.schema_id_value()!r}) or a pose plan ({PlanDocument.schema_id_value()!r})",
        )
    if setup is not None:
        return load_setup(setup)[0].cell(robot), q, f"{setup}"
    if prior is not None:
        return prior, q, "the file's prior"
    return default_setup(robot).cell(robot), q, "the robot's default set-up"


def check_poses_command(
    file: Annotated[Path, typer.Argument(help="Calibration dataset or pose-plan file: its joint readings.")],
    setup: SetupOpt = None,
    sigma: SigmaOpt = DEFAULT_PLAN_SIGMA,
    max_length_sigma: MaxLengthOpt = MAX_LENGTH_SIGMA,
    max_angle_sigma: MaxAngleOpt = MAX_ANGLE_SIGMA,
    as_json: JsonOpt = False,
) -> None:
    """Predict each parameter's σ from a pose set before measuring; warn of those too loose.

    Only the joint readings and the sphere's place on the flange (c_E) matter — measured centres,
    if any, are not used, and the scanner's pose does not change σ. c_E comes from --setup, else
    the file's prior, else the robot's default set-up. Exit 1 when any σ is over the limits.
    """
    with exit_on_bad_input():
        limits = SigmaLimits(max_length_sigma, max_angle_sigma)
        Steps(1)(f"predicting σ from the poses of {file}")
        cell, q, source = _poses_of(file, setup)
        with about_file(file):
            result = check_poses(cell, q, sigma, limits)
    _render_check(file, result, source, as_json)
    if not result.ok:
        raise typer.Exit(EXIT_NEGATIVE)


def _render_check(file: Path, result: PoseCheck, source: str, as_json: bool) -> None:
    p = result.precision
    if as_json:
        out = {
            "file": str(file),
            "poses": p.n_poses,
            "sigma": p.sigma,
            "c_E_from": source,
            "limits": {"length_mm": result.limits.length, "angle_rad": result.limits.angle},
            "parameters": sigma_json(p.names, p.std),
            "fixed": [{"name": f.name, "reason": f.reason} for f in p.fixed],
            "over": [w.name for w in result.warnings],
            "ok": result.ok,
        }
        typer.echo(json.dumps(out, indent=2))
    else:
        typer.echo(
            f"{p.n_poses} poses identify {len(p.names)} parameters; σ predicted at {mm(p.sigma)} mm "
            f"per axis (c_E from {source}):"
        )
        typer.echo(sigma_table(p.names, p.std, result.limits))
        typer.echo(
            "ok: every σ within the limits"
            if result.ok
            else f"over: {', '.join(w.name for w in result.warnings)}"
        )
    for line in warning_lines(result.warnings, f"the poses of {file}"):
        note(line)
