"""Options several ``grindcell`` commands share."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from services.store import DATA_DIR_ENV, DEFAULT_DATA_DIR
from services.workflows.registry import ROBOT_HELP

RobotOpt = Annotated[str, typer.Option("--robot", help=ROBOT_HELP)]
SetupOpt = Annotated[
    Path | None,
    typer.Option(
        "--setup",
        help="Cell-set-up file (grindcell setup new): scanner pose, sphere on the flange, "
        "measurement volume, obstacles [default: the robot's built-in cell, or a generic one].",
    ),
]
MaxLengthOpt = Annotated[
    float,
    typer.Option("--max-length-sigma", min=0.0, help="Warn when a length parameter's σ exceeds this, mm."),
]
MaxAngleOpt = Annotated[
    float,
    typer.Option("--max-angle-sigma", min=0.0, help="Warn when an angle parameter's σ exceeds this, rad."),
]
SeedOpt = Annotated[int, typer.Option("--seed", min=0, help="Seed of the simulation.")]
SigmaOpt = Annotated[float, typer.Option("--centre-sigma", min=0.0, help="Scanner noise per axis, mm.")]
RepOpt = Annotated[
    float, typer.Option("--repeatability", min=0.0, help="Robot repeatability (ISO 9283), mm.")
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Machine-readable output on stdout.")]
ResultArg = Annotated[Path, typer.Argument(help="Calibration result file.")]
StoreOpt = Annotated[
    Path | None,
    typer.Option(
        "--store",
        envvar=DATA_DIR_ENV,
        show_envvar=True,
        help=f"Data directory of the lifecycle store [default: ./{DEFAULT_DATA_DIR}].",
    ),
]
CellOpt = Annotated[
    str | None,
    typer.Option("--cell", help="Cell id [default: the store's only cell]."),
]
