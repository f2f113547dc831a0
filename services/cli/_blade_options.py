"""Typer options shared by the blade commands (``services.cli._blade``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer

from services.workflows.blade import BladeKind

MeshFormat = Literal["stl", "ply", "obj"]
RapidMode = Literal["robtargets", "joints"]

KindOpt = Annotated[
    BladeKind, typer.Option("--kind", help="Built-in blade: nuclear (900 mm) or aviation (320 mm).")
]
NSpanOpt = Annotated[int, typer.Option("--n-span", min=2, help="Mesh: airfoil sections along the span.")]
NChordOpt = Annotated[int, typer.Option("--n-chord", min=3, help="Mesh: points per side of a section.")]
CalibrationOpt = Annotated[
    Path, typer.Option("--calibration", help="Calibration result file (grindcell calibrate).")
]
RegistrationOpt = Annotated[
    Path, typer.Option("--registration", help="Registration file (grindcell register).")
]
BeltOpt = Annotated[
    Path | None,
    typer.Option(
        "--belt",
        help="Belt frame T_T_S: a JSON file (4×4 mm, bare or under T_T_S) [default: the simulated cell's].",
    ),
]
ModelSpacingOpt = Annotated[float, typer.Option("--model-spacing", help="CAD surface sampling, mm.")]
