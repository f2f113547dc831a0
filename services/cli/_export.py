"""``grindcell export``, ``grindcell ros-overlay`` and ``grindcell correct``: the calibrated model for
the robot and tools."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from libcal.export import CONFIGURATION_OUTCOMES
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt, ResultArg
from services.cli._report import Steps, mm, note
from services.io import about_file, load_result, read_targets, write_corrected, write_text
from services.io._urdf_robot import read_urdf_chain
from services.workflows import ExportFormat, correct, corrected_confdata, export_text, ros_overlay


def export_command(
    result: ResultArg,
    fmt: Annotated[
        ExportFormat,
        typer.Option(
            "--format",
            help="dh: CSV of the modified-DH table (nominal, calibrated, delta); urdf: the cell "
            "with ROS-Industrial names (base_link, joint_1..6, link_1..6, flange, tool0, scanner, "
            "sphere_centre; metres); json: the calibrated robot in the robot-file layout (mm, rad).",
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


def ros_overlay_command(
    result: ResultArg,
    urdf: Annotated[
        Path, typer.Option("--urdf", help="The support package's URDF (xacro expanded) of the prior robot.")
    ],
    output: Annotated[
        Path,
        typer.Option("-o", "--output", help="Overlay YAML to write; the xacro macro beside it (.xacro)."),
    ] = Path("calibration_overlay.yaml"),
    base: Annotated[
        str | None, typer.Option("--base", help="The chain's base link [default: the root].")
    ] = None,
    tip: Annotated[
        str | None, typer.Option("--tip", help="The chain's last link [default: the leaf].")
    ] = None,
) -> None:
    """A calibration overlay for a ROS support package: each joint's calibrated origin (YAML) and a
    xacro macro writing the package's joints from it (docs/ros.md). Exit code 2 when the package's
    joints are not the calibration's prior robot (the joint named)."""
    with exit_on_bad_input():
        lib, doc = load_result(result)
        chain = read_urdf_chain(urdf, base, tip)
        with about_file(urdf):
            yaml_text, xacro_text = ros_overlay(lib, doc, chain)
        macro = output.with_suffix(".xacro")
        write_text(output, yaml_text)
        write_text(macro, xacro_text)
    typer.echo(f"wrote {output}, {macro}")


def correct_command(
    result: ResultArg,
    targets: Annotated[
        Path,
        typer.Argument(
            help="CSV of desired flange poses in {B}: columns x, y, z (mm), qx, qy, qz, qw; "
            "optional id, the taught joints q1..qn (rad), ABB confdata cf1, cf4, cf6, cfx and/or a "
            "branch id 0-7 (the configuration to keep)."
        ),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Corrected targets CSV to write.")],
    allow_configuration_change: Annotated[
        bool,
        typer.Option(
            "--allow-configuration-change",
            help="Solve a target that cannot keep its taught configuration (branch or turn) in "
            "another one instead of refusing it; the change is listed.",
        ),
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Corrected targets: joints that reach desired flange poses on the calibrated robot.

    Also the Cartesian command (with its ABB confdata) for a controller that keeps its nominal
    model. The taught arm configuration is kept: a target that would need another branch or
    another turn of a joint is refused by name (unless --allow-configuration-change). Unreachable
    and refused rows are listed and left empty in the output, never clipped. Exit code 0: every
    row reachable as taught; 1: some unreachable or refused; 2: unusable input. --json prints the
    counts, the largest residual (mm) and each row's outcome as data.
    """
    with exit_on_bad_input():
        lib, _ = load_result(result)
        poses = read_targets(targets, lib.model.robot.n_joints)
        Steps(1)(f"correcting {len(poses.ids)} targets of {targets} with {result}")
        with about_file(targets):
            corrected = correct(lib, poses, allow_configuration_change=allow_configuration_change)
        write_corrected(output, poses.ids, corrected, corrected_confdata(lib, corrected))
    ok = corrected.reachable
    outcome = np.array(corrected.configuration)
    counted = {o: int(np.sum(outcome == o)) for o in CONFIGURATION_OUTCOMES}  # (libcal.export)
    worst = float(np.max(corrected.position_error[ok])) if ok.any() else None
    if as_json:
        rows = [
            {
                "id": poses.ids[i],
                "line": poses.lines[i],
                "reachable": bool(ok[i]),
                "configuration": str(outcome[i]),
                "change": corrected.change[i] or None,
            }
            for i in range(len(ok))
        ]
        data = {
            "targets": len(ok),
            "reachable": int(ok.sum()),
            "configuration": counted,
            "max_position_error_mm": worst,
            "rows": rows,
            "output": str(output),
        }
        typer.echo(json.dumps(data, indent=2))
    else:
        typer.echo(f"reachable    {int(ok.sum())} of {len(ok)} targets")
        shown = ", ".join(f"{counted[o]} {o}" for o in ("kept", "changed", "refused", "free"))
        typer.echo(f"configuration {shown}")
        if worst is not None:
            typer.echo(f"residual     {mm(worst)} mm at most on the calibrated model")
        typer.echo(f"wrote {output}")

    def named(kind: str) -> list[str]:
        rows = np.flatnonzero(outcome == kind)
        what = [f": {corrected.change[i]}" if corrected.change[i] else "" for i in rows]
        return [f"{poses.ids[i]} (line {poses.lines[i]}){w}" for i, w in zip(rows, what, strict=True)]

    if changed := named("changed"):
        note(f"configuration changed (allowed): {'; '.join(changed)}")
    if refused := named("refused"):
        note(f"refused, another configuration needed: {'; '.join(refused)}")
        note("  (--allow-configuration-change solves them in another configuration)")
    if unreachable := named("unreachable"):
        note(f"unreachable: {', '.join(unreachable)}")
    if not ok.all():
        raise typer.Exit(EXIT_NEGATIVE)
