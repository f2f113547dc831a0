"""``grindcell export`` and ``grindcell correct``: the calibrated model for the robot and tools."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import ResultArg
from services.cli._report import Steps, mm, note
from services.io import about_file, load_result, read_targets, write_corrected, write_text
from services.workflows import ExportFormat, correct, export_text


def export_command(
    result: ResultArg,
    fmt: Annotated[
        ExportFormat,
        typer.Option(
            "--format",
            help="dh: CSV of the modified-DH table (nominal, calibrated, delta); urdf: the cell "
            "(scanner → base → links → sphere centre, metres); json: the calibrated robot in the "
            "robot-file layout (mm, rad).",
        ),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="File to write.")],
) -> None:
    """Export the calibrated model of a result."""
    with exit_on_bad_input():
        lib, doc = load_result(result)
        with about_file(result):
            text = export_text(lib, doc, fmt)
        write_text(output, text)
    typer.echo(f"wrote {output}")


def correct_command(
    result: ResultArg,
    targets: Annotated[
        Path,
        typer.Argument(
            help="CSV of desired flange poses in {B}: columns x, y, z (mm), qx, qy, qz, qw; "
            "optional id and seed joints q1..qn (rad)."
        ),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Corrected targets CSV to write.")],
) -> None:
    """Corrected targets: joints that reach desired flange poses on the calibrated robot.

    Also the Cartesian command for a controller that keeps its nominal model. Unreachable rows
    are listed and left empty in the output, never clipped. Exit code 0: every row reachable;
    1: some unreachable; 2: unusable input.
    """
    with exit_on_bad_input():
        lib, _ = load_result(result)
        poses = read_targets(targets, lib.model.robot.n_joints)
        Steps(1)(f"correcting {len(poses.ids)} targets of {targets} with {result}")
        with about_file(targets):
            corrected = correct(lib, poses)
        write_corrected(output, poses.ids, corrected)
    ok = corrected.reachable
    typer.echo(f"reachable    {int(ok.sum())} of {len(ok)} targets")
    if ok.any():
        worst = float(np.max(corrected.position_error[ok]))
        typer.echo(f"residual     {mm(worst)} mm at most on the calibrated model")
    typer.echo(f"wrote {output}")
    if not ok.all():
        lines = [f"{poses.ids[i]} (line {poses.lines[i]})" for i in np.flatnonzero(~ok)]
        note(f"unreachable: {', '.join(lines)}")
        raise typer.Exit(EXIT_NEGATIVE)
