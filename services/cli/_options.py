"""Options several ``grindcell`` commands share."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from services.store import DATA_DIR_ENV, DEFAULT_DATA_DIR
from services.workflows.simulate import RobotName

RobotOpt = Annotated[RobotName, typer.Option("--robot", help="Built-in robot of the cell.")]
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
