"""``grindcell plan``: calibration poses for a built-in cell, planned before the robot moves."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from schemas.planning import Criterion
from services.cli._failures import exit_on_bad_input
from services.cli._options import RobotOpt
from services.cli._report import Steps, mm
from services.io import plan_to_document, save_document
from services.workflows import DEFAULT_PLAN_SIGMA, PlannedCell, PlanSettings, plan_cell


def plan_summary(planned: PlannedCell) -> str:
    """What the plan promises: poses, identified parameters, predicted accuracy, travel."""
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
        ]
    )


def plan_command(
    output: Annotated[Path, typer.Option("-o", "--output", help="Pose-plan file to write.")],
    robot: RobotOpt = "abb-irb6650s",
    poses: Annotated[int, typer.Option("--poses", min=1, help="Poses to plan.")] = 40,
    criterion: Annotated[
        Criterion,
        typer.Option("--criterion", help="i: least mean prediction variance; d: D-optimal."),
    ] = "i",
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the candidate draw.")] = 0,
    candidates: Annotated[
        int, typer.Option("--candidates", min=1, help="Reachable, visible candidates to draw.")
    ] = 1500,
    sigma: Annotated[
        float,
        typer.Option("--sigma", min=0.0, help="Centre noise per axis for the prediction, mm."),
    ] = DEFAULT_PLAN_SIGMA,
) -> None:
    """Plan calibration poses: observable, visible, collision-free, in a short tour.

    abb-irb6650s uses the seed cell's prior T_S_B, c_E and obstacles (scanner housing, floor, belt
    grinder); ur10 its cell without obstacles. Prints the accuracy predicted before moving.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        steps(f"planning {poses} poses on {robot} from {candidates} candidates, seed {seed}")
        planned = plan_cell(PlanSettings(robot, poses, criterion, seed, candidates, sigma))
        steps(f"writing {output}")
        doc = plan_to_document(planned.nominal, planned.volume, planned.obstacles, planned.plan, seed=seed)
        save_document(output, doc)
    typer.echo(plan_summary(planned))
    typer.echo(f"wrote {output}")
