"""``grindcell robot …``: robot files from a vendor's DH table or a URDF; check, show and list them.

Every command that reads a robot takes a built-in name (``grindcell robot list``) or a robot file.
Exit codes: 0 done; 1 ``validate`` found an implausible robot (the warnings say why); 2 a refused
input (nothing is written).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from libcal import RobotModel, available_robots, load_robot
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import format_table, note
from services.io import robot_to_spec, write_json
from services.io._errors import DocumentError
from services.io._files import create_text
from services.io._robot_table import TABLE_TEMPLATE, AngleUnit, LengthUnit, RobotTable, read_robot_table
from services.io._robots import resolve_robot
from services.io._urdf_robot import read_urdf_robot
from services.workflows.robots import (
    Convention,
    RobotCheck,
    check_robot,
    robot_from_table,
    spherical_wrist,
    view_robot,
)

robot_app = typer.Typer(
    help="Robot models: from a vendor's DH table or a URDF; validate, show, list.", no_args_is_help=True
)

#: Fixed seed of the sampled reach and of the generic cell's poses: the same robot, the same report.
CHECK_SEED = 19

RobotArg = Annotated[str, typer.Argument(help="Built-in robot name (grindcell robot list) or robot file.")]
LengthOpt = Annotated[LengthUnit, typer.Option("--length-unit", help="Unit of the lengths a, d.")]
AngleOpt = Annotated[
    AngleUnit, typer.Option("--angle-unit", help="Unit of the angles alpha, theta_offset, limits.")
]
OutOpt = Annotated[Path, typer.Option("-o", "--output", help="Robot file to write.")]


def _rows_text(rows: np.ndarray, length_unit: str, angle_unit: str, first: str) -> str:
    headers = [
        first,
        f"a [{length_unit}]",
        f"alpha [{angle_unit}]",
        f"d [{length_unit}]",
        f"theta_offset [{angle_unit}]",
        f"q_min [{angle_unit}]",
        f"q_max [{angle_unit}]",
        "direction",
    ]
    cells = [[str(i + 1), *(f"{v:.6g}" for v in r[:6]), f"{int(r[6]):+d}"] for i, r in enumerate(rows)]
    return format_table(headers, cells)


def _echo_table(table: RobotTable, path: Path, convention: str) -> None:
    """What was understood, in the user's own units, on stderr."""
    ls = {"mm": 1.0, "m": 1e-3}[table.length_unit]
    ang = {"deg": 180.0 / np.pi, "rad": 1.0}[table.angle_unit]
    rows = np.column_stack(
        [
            table.a * ls,
            table.alpha * ang,
            table.d * ls,
            table.theta_offset * ang,
            table.joint_limits * ang,
            table.direction,
        ]
    )
    note(
        f"read {table.n_joints} rows from {path}: {convention} DH, lengths in {table.length_unit}, "
        f"angles in {table.angle_unit}"
    )
    note(_rows_text(rows, table.length_unit, table.angle_unit, "row"))
    reversed_ = [str(i + 1) for i, s in enumerate(table.direction) if s < 0]
    note(f"joints counting against the model's z axis (direction -1): {', '.join(reversed_) or 'none'}")


def _write_robot(output: Path, robot: RobotModel) -> None:
    write_json(output, robot_to_spec(robot).model_dump(mode="json"))


@robot_app.command("new")
def new_command(
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Robot file to write.")] = None,
    table: Annotated[Path | None, typer.Option("--table", help="The vendor's DH table as CSV.")] = None,
    template: Annotated[
        Path | None, typer.Option("--template", help="Write an annotated example table to fill in, and stop.")
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Robot name.")] = "",
    convention: Annotated[
        Convention, typer.Option("--convention", help="DH convention of the table.")
    ] = "modified",
    length_unit: LengthOpt = "mm",
    angle_unit: AngleOpt = "deg",
    source: Annotated[
        str, typer.Option("--source", help="Where the table comes from (data sheet, manual).")
    ] = "",
    repeatability: Annotated[
        float | None, typer.Option("--repeatability", min=0.0, help="ISO 9283 repeatability, mm.")
    ] = None,
) -> None:
    """A robot file from a vendor's DH table (standard DH is converted exactly to modified DH).

    Prints what it understood (rows, units, limits, directions) to stderr. Refuses a bad table
    naming row and column, and writes nothing then.
    """
    with exit_on_bad_input():
        if template is not None:
            try:
                create_text(template, TABLE_TEMPLATE)
            except FileExistsError as exc:
                raise DocumentError(template, "exists; not overwritten (choose another name)") from exc
            typer.echo(f"wrote {template}")
            return
        missing = [
            flag
            for flag, v in (("--table", table), ("-o", output), ("--name", name), ("--source", source))
            if not v
        ]
        if missing:
            raise ValueError(
                f"robot new: missing {', '.join(missing)} (or give --template FILE for an example)"
            )
        assert table is not None and output is not None
        parsed = read_robot_table(table, length_unit, angle_unit)
        _echo_table(parsed, table, convention)
        try:
            robot = robot_from_table(
                parsed,
                name=name,
                convention=convention,
                source=source,
                repeatability_mm=repeatability,
                rng=np.random.default_rng(CHECK_SEED),
            )
        except ValueError as exc:
            raise DocumentError(table, str(exc)) from exc
        point = "wrist centre" if spherical_wrist(robot) else "flange"
        note(f"reach (sampled, {point} from joint 1's axis): {robot.metadata['reach_mm']:g} mm")
        _write_robot(output, robot)
    typer.echo(f"wrote {output}")


def _check_json(check: RobotCheck) -> dict[str, Any]:
    return {
        "name": check.name,
        "n_joints": check.n_joints,
        "reach_mm": check.reach_mm,
        "reach_point": check.reach_point,
        "stated_reach_mm": check.stated_reach_mm,
        "spherical_wrist": check.spherical_wrist,
        "closed_form_ik": check.closed_form_ik,
        "parallel_axes": [list(p) for p in check.parallel_axes],
        "directions": list(check.directions),
        "identified": list(check.identified),
        "fixed": [{"name": n, "reason": r} for n, r in check.fixed],
        "rank": check.rank,
        "warnings": list(check.warnings),
        "plausible": check.plausible,
    }


def _check_text(check: RobotCheck) -> str:
    yes = {True: "yes", False: "no"}
    stated = f" (stated {check.stated_reach_mm:g} mm)" if check.stated_reach_mm is not None else ""
    pairs = ", ".join(f"{i}-{j}" for i, j in check.parallel_axes) or "none"
    lines = [
        f"robot {check.name}: {check.n_joints} joints",
        f"reach (sampled)   {check.reach_mm:.1f} mm to the {check.reach_point}{stated}",
        f"spherical wrist   {yes[check.spherical_wrist]} (closed-form IK: {yes[check.closed_form_ik]})",
        f"parallel axes     {pairs}",
        f"directions        {' '.join(f'{s:+d}' for s in check.directions)}",
        f"identifiable      {len(check.identified)} of {len(check.identified) + len(check.fixed)} parameters "
        f"with sphere centres (rank {check.rank}): {', '.join(check.identified)}",
        "fixed:",
        *(f"  {n}: {r}" for n, r in check.fixed),
    ]
    lines += [f"WARNING: {w}" for w in check.warnings]
    return "\n".join(lines)


@robot_app.command("validate")
def validate_command(robot: RobotArg, as_json: JsonOpt = False) -> None:
    """Reach, spherical wrist, parallel axes, joint directions and the parameters a sphere-centre
    calibration of this robot identifies (generic cell: poses over the joint ranges). Exit code 1
    if a figure is implausible (e.g. lengths in metres declared as mm)."""
    with exit_on_bad_input():
        model = resolve_robot(robot)
        check = check_robot(model, np.random.default_rng(CHECK_SEED))
    typer.echo(json.dumps(_check_json(check), indent=2) if as_json else _check_text(check))
    if not check.plausible:
        raise typer.Exit(EXIT_NEGATIVE)


@robot_app.command("show")
def show_command(
    robot: RobotArg, length_unit: LengthOpt = "mm", angle_unit: AngleOpt = "deg", as_json: JsonOpt = False
) -> None:
    """The modified-DH table in your units and the flange pose at the zero reading — compare it with
    the pose the controller shows with every axis at 0 to check directions and zero offsets."""
    with exit_on_bad_input():
        model = resolve_robot(robot)
    view = view_robot(model, length_unit, angle_unit)
    T = np.where(np.abs(view.T_B_E_zero) < 1e-9, 0.0, view.T_B_E_zero)  # no -0 or 1e-14 noise
    if as_json:
        data = {
            "name": view.name,
            "convention": "modified-dh",
            "length_unit": length_unit,
            "angle_unit": angle_unit,
            "rows": [
                dict(
                    zip(
                        ("a", "alpha", "d", "theta_offset", "q_min", "q_max", "direction"),
                        r.tolist(),
                        strict=True,
                    )
                )
                for r in view.rows
            ],
            "T_B_E_zero": T.tolist(),
            "positive_turn_axes_zero": view.turn_axes.tolist(),
            "axis_points_zero": view.axis_points.tolist(),
            "zero_within_limits": bool(model.within_limits(np.zeros((1, model.n_joints)))[0]),
            "metadata": dict(model.metadata),
        }
        typer.echo(json.dumps(data, indent=2))
        return
    typer.echo(f"robot {view.name} (modified DH: row i holds a_(i-1), alpha_(i-1), d_i, theta_offset_i)")
    typer.echo(_rows_text(view.rows, length_unit, angle_unit, "row"))
    typer.echo(f"flange at the zero reading, in the base frame ({length_unit}):")
    typer.echo(f"  position  {' '.join(f'{v:.6g}' for v in T[:3, 3])}")
    for k, axis in enumerate("xyz"):
        typer.echo(f"  {axis} axis    {' '.join(f'{v:+.6f}' for v in T[:3, k])}")
    typer.echo("a positive reading turns right-handed about (base frame, at the zero reading):")
    for i, (u, p) in enumerate(zip(view.turn_axes, view.axis_points, strict=True)):
        u, p = np.where(np.abs(u) < 1e-9, 0.0, u), np.where(np.abs(p) < 1e-9, 0.0, p)
        axis = " ".join(f"{v:+.4f}" for v in u)
        typer.echo(f"  joint {i + 1}  {axis}  through {' '.join(f'{v:.6g}' for v in p)}")
    if not model.within_limits(np.zeros((1, model.n_joints)))[0]:
        typer.echo("  (the zero reading lies outside the joint limits)")


@robot_app.command("import")
def import_command(
    urdf: Annotated[Path, typer.Option("--urdf", help="URDF of a serial revolute chain.")],
    output: OutOpt,
    base: Annotated[str | None, typer.Option("--base", help="Base link [default: the root].")] = None,
    tip: Annotated[str | None, typer.Option("--tip", help="Flange link [default: the chain's end].")] = None,
    name: Annotated[str | None, typer.Option("--name", help="Robot name [default: the URDF's].")] = None,
    source: Annotated[
        str | None, typer.Option("--source", help="Data source [default: the URDF file].")
    ] = None,
) -> None:
    """A robot file from a URDF: the joint axis lines at the zero reading become modified DH
    (common normals). Refuses, naming the joint, what modified DH cannot write (a prismatic joint,
    a branch, a fixed flange offset off the last axis)."""
    with exit_on_bad_input():
        got = read_urdf_robot(urdf, base, tip)
        joints = ", ".join(got.joints)
        note(f"read {urdf}: {len(got.joints)} joints {joints}; base {got.base!r}, flange {got.flange!r}")
        for line in got.notes:
            note(line)
        meta = {"source": source or f"URDF {urdf.name}"}
        robot = replace(got.robot, name=name or got.robot.name, metadata=meta)
        _write_robot(output, robot)
    typer.echo(f"wrote {output}")


@robot_app.command("list")
def list_command(as_json: JsonOpt = False) -> None:
    """The built-in robots, each with its data source, reach and repeatability."""
    entries: list[dict[str, Any]] = []
    for nm in available_robots():
        meta = load_robot(nm).metadata
        entries.append(
            {
                "name": nm,
                "reach_mm": meta.get("reach_mm"),
                "repeatability_mm": meta.get("repeatability_mm"),
                "source": meta.get("source"),
            }
        )
    if as_json:
        typer.echo(json.dumps(entries, indent=2))
        return
    width = max(len(str(e["name"])) for e in entries)
    typer.echo(f"{'robot':<{width}}  reach [mm]  repeatability [mm]  source")
    for e in entries:
        typer.echo(
            f"{e['name']:<{width}}  {e['reach_mm']!s:>10}  {e['repeatability_mm']!s:>18}  {e['source']}"
        )
