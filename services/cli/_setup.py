"""``grindcell setup new``: a cell set-up (scanner pose, sphere, volume, obstacles) for any robot."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from libcal import FloatArray, MeasurementVolume
from libcal.frames import invert, make_transform
from libcal.planning import Box, CellSetup
from services.cli._failures import exit_on_bad_input
from services.cli._options import RobotOpt
from services.cli._report import Steps
from services.io import save_document, setup_to_document
from services.workflows import RobotCell, SetupChanges, check_setup, make_setup, resolve_cell
from services.workflows.registry import DEFAULT_ROBOT

setup_app = typer.Typer(
    help="Cell set-ups: where the scanner and the sphere are, what the scanner sees, what is in the way.",
    no_args_is_help=True,
)

Triple = Annotated[str | None, typer.Option(metavar="X,Y,Z")]


def parse_triple(text: str, option: str) -> FloatArray:
    """``"x,y,z"`` → (3,) floats, or ValueError naming ``option``."""
    parts = text.split(",")
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.isfinite(values).all():
        raise ValueError(f"{option}: expected three numbers X,Y,Z (mm), got {text!r}")
    return values


def parse_box(text: str) -> Box:
    """``"name:x,y,z:hx,hy,hz"`` → an axis-aligned box centred at x,y,z mm in {B}, half sizes mm."""
    parts = text.split(":")
    if len(parts) != 3 or not parts[0]:
        raise ValueError(f"--obstacle: expected NAME:X,Y,Z:HX,HY,HZ (mm, base frame), got {text!r}")
    centre, half = (
        parse_triple(parts[1], "--obstacle centre"),
        parse_triple(parts[2], "--obstacle half sizes"),
    )
    return Box(parts[0], make_transform(np.eye(3), centre), half)


def _volume(
    base: MeasurementVolume,
    near: float | None,
    far: float | None,
    fov: tuple[float | None, float | None],
    aspect: float | None,
) -> MeasurementVolume | None:
    given = (near, far, *fov, aspect)
    if all(v is None for v in given):
        return None
    pick = [
        b if v is None else v
        for v, b in zip(given, (base.near, base.far, base.fov_near, base.fov_far, base.aspect), strict=True)
    ]
    return MeasurementVolume(*pick)


def setup_lines(cell: RobotCell) -> list[str]:
    """What a set-up says, in the integrator's terms (mm in the base frame)."""
    s: CellSetup = cell.setup
    T_B_S = invert(s.T_S_B)
    v = s.volume
    boxes = ", ".join(b.name for b in s.obstacles) or "none"
    at = ", ".join(f"{x:.1f}" for x in T_B_S[:3, 3])
    axis = ", ".join(f"{x:.3f}" for x in T_B_S[:3, 2])
    c_E = ", ".join(f"{x:.1f}" for x in s.c_E)
    return [
        f"robot        {cell.robot.name}",
        f"scanner      at ({at}) mm in the base frame, looking along ({axis})",
        f"volume       {v.near:g}–{v.far:g} mm deep, {v.fov_near:g}–{v.fov_far:g} mm wide, "
        f"aspect {v.aspect:g}",
        f"sphere       c_E = ({c_E}) mm on the flange",
        f"obstacles    {boxes}",
        f"from         {s.description}",
    ]


def setup_new_command(
    output: Annotated[Path, typer.Option("-o", "--output", help="Cell-set-up file to write.")],
    robot: RobotOpt = DEFAULT_ROBOT,
    scanner_at: Annotated[
        str | None,
        typer.Option(
            "--scanner-at", metavar="X,Y,Z", help="Scanner window position in the robot base frame, mm."
        ),
    ] = None,
    look_at: Annotated[
        str | None,
        typer.Option(
            "--look-at",
            metavar="X,Y,Z",
            help="A point the scanner looks straight at (its viewing axis), base frame, mm "
            "[default: the generic set-up's point in front of the robot].",
        ),
    ] = None,
    sphere: Annotated[
        str | None,
        typer.Option(
            "--sphere", metavar="X,Y,Z", help="Sphere centre on the flange (c_E), mm [default: 150 mm out]."
        ),
    ] = None,
    near: Annotated[float | None, typer.Option("--near", help="Nearest measuring depth, mm.")] = None,
    far: Annotated[float | None, typer.Option("--far", help="Farthest measuring depth, mm.")] = None,
    fov_near: Annotated[
        float | None, typer.Option("--fov-near", help="Field-of-view width at --near, mm.")
    ] = None,
    fov_far: Annotated[
        float | None, typer.Option("--fov-far", help="Field-of-view width at --far, mm.")
    ] = None,
    aspect: Annotated[float | None, typer.Option("--aspect", help="Field-of-view height / width.")] = None,
    obstacle: Annotated[
        list[str] | None,
        typer.Option(
            "--obstacle",
            metavar="NAME:X,Y,Z:HX,HY,HZ",
            help="An axis-aligned box in the base frame: centre and half sizes, mm (repeatable).",
        ),
    ] = None,
) -> None:
    """Write a cell set-up: the robot's default (built-in cell or generic) with what you measured.

    Give the scanner as where it stands and a point it looks at (roughly measured is enough:
    calibration estimates T_S_B and c_E; planning needs them to within a few centimetres and
    degrees). The image's "down" is taken as close to the base's -z as the viewing axis allows.
    Moving the scanner drops the default's obstacles unless --obstacle gives boxes. The set-up is
    checked before it is written: the robot must be able to show the sphere to the scanner.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        cell = resolve_cell(robot)
        changes = SetupChanges(
            scanner_at=None if scanner_at is None else parse_triple(scanner_at, "--scanner-at"),
            look_at=None if look_at is None else parse_triple(look_at, "--look-at"),
            c_E=None if sphere is None else parse_triple(sphere, "--sphere"),
            volume=_volume(cell.setup.volume, near, far, (fov_near, fov_far), aspect),
            obstacles=None if obstacle is None else tuple(parse_box(t) for t in obstacle),
        )
        made = RobotCell(cell.robot, make_setup(cell.robot, changes))
        steps(f"checking that {cell.robot.name} can show the sphere to the scanner")
        check_setup(made, np.random.default_rng(0))
        steps(f"writing {output}")
        save_document(output, setup_to_document(made.setup, robot_name=cell.robot.name))
    typer.echo("\n".join(setup_lines(made)))
    typer.echo(f"wrote {output}")


setup_app.command("new")(setup_new_command)
