"""``grindcell register``: a blade scan registered to its CAD model — the clamping ``T_E_W`` and how
far to trust it.

The scan is a ``.npz`` (``points_S``, ``pose_index``, ``q``), or ordinary point-cloud files, one
per view (PLY, PCD, XYZ/CSV/TXT, E57, read by :func:`services.io.read_cloud` as sphere scans are),
with the joint readings per view in a sidecar (``--joints``), or clouds already in the flange
frame (``--frame flange``), or of a part on a fixture (``--frame fixture``: no robot, the pose in
{S}). The reading and registration are :mod:`services.workflows.blade_scan_files`, as in the
gateway's ``POST /v1/blade-scan-registrations``; the registration
:func:`services.workflows.blade.register_blade`, as on the bus.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from libcal.path import NOMINAL_STANDOFF
from schemas.blade import ScanFrame
from services.cli._blade_options import ModelSpacingOpt
from services.cli._blade_render import emit, registration_lines
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import Steps, note
from services.io import document_data, load_result, result_content_sha256
from services.io.blade_files import read_mesh, read_transform, write_registration
from services.workflows.blade import INLIER_DISTANCE, registration_model, registration_settings
from services.workflows.blade_scan_files import (
    MODEL_SPACING,
    nominal_prior,
    read_scan_files,
    registration_document,
)


def _prior(prior: str, standoff: float, rotvec_deg: str | None) -> np.ndarray | None:
    """``--prior``: none, nominal (:func:`libcal.path.nominal_blade_clamping` at ``--prior-standoff`` mm
    turned by ``--prior-rotvec-deg``), or a JSON file with ``T_E_W``."""
    if prior == "none":
        return None
    if prior == "nominal":
        return nominal_prior(standoff, rotvec_deg)
    return read_transform(Path(prior), "T_E_W")


def register_command(
    scans: Annotated[
        list[Path],
        typer.Argument(
            help="Blade scan: a .npz (points_S, pose_index, q), or one point-cloud file per view "
            "(PLY, PCD, XYZ/CSV/TXT, E57; mm).",
        ),
    ],
    model: Annotated[Path, typer.Option("--model", help="CAD mesh of the blade (STL, PLY, OBJ; mm, {W}).")],
    calibration: Annotated[
        Path | None,
        typer.Option(
            "--calibration",
            help="Calibration result file (grindcell calibrate); needed for a robot-held scan in {S}.",
        ),
    ] = None,
    joints: Annotated[
        Path | None,
        typer.Option(
            "--joints",
            help="Joint readings per view of the cloud files (CSV: one row per view; JSON: q_rad rows), rad.",
        ),
    ] = None,
    frame: Annotated[
        ScanFrame,
        typer.Option(
            "--frame",
            help="scanner-robot: clouds in {S} at the robot's readings; flange: clouds already in {E}; "
            "fixture: a part on a fixture, clouds in {S} (T_E_W is then {W} in {S}).",
        ),
    ] = "scanner-robot",
    prior: Annotated[
        str,
        typer.Option(
            "--prior",
            help="Starting clamping T_E_W: none (searched), nominal (--prior-standoff, --prior-rotvec-deg), "
            "or a JSON file (4×4 mm, bare or under T_E_W).",
        ),
    ] = "none",
    prior_standoff: Annotated[
        float,
        typer.Option(
            "--prior-standoff", help="--prior nominal: the root's bottom face this far out along z_E, mm."
        ),
    ] = NOMINAL_STANDOFF,
    prior_rotvec_deg: Annotated[
        str | None,
        typer.Option(
            "--prior-rotvec-deg",
            help="--prior nominal: {W} turned in {E} by this rotation vector rx,ry,rz, degrees "
            "[default: aligned].",
        ),
    ] = None,
    output: Annotated[Path, typer.Option("-o", "--out", help="Registration file to write.")] = Path(
        "registration.json"
    ),
    model_spacing: ModelSpacingOpt = MODEL_SPACING,
    inlier_distance: Annotated[
        float,
        typer.Option("--inlier-distance", help="Inlier band around the CAD, mm."),
    ] = INLIER_DISTANCE,
    threads: Annotated[int, typer.Option("--threads", min=1, help="Threads of the fine fit.")] = 1,
    as_json: JsonOpt = False,
) -> None:
    """Register a blade scan to its CAD model on a calibration: the clamping T_E_W and how far to trust it.

    Each pose's cloud is mapped {S} → {E} with the calibrated cell at its joint readings, the
    merged scan matched to the CAD model (--frame flange: the clouds are in {E} already; fixture:
    the part is registered in {S}, no robot). Writes the registration file (T_E_W, fitness,
    inlier RMSE, overlap, covariance, verdict, timings) also when refused. Exit code 0: accepted;
    1: refused (too little fit or overlap, ambiguous; the reason on stderr); 2: unusable input.
    """
    with exit_on_bad_input():
        steps = Steps(3)
        loaded = None if calibration is None else load_result(calibration)
        cell = None if loaded is None else loaded[0].model
        scan = read_scan_files(scans, joints, frame, cell, robot=f"the robot of {calibration}")
        mesh, T_prior = read_mesh(model), _prior(prior, prior_standoff, prior_rotvec_deg)
        settings = registration_settings(inlier_distance, threads)
        steps(f"sampling {model} every {model_spacing:g} mm")
        reg_model = registration_model(mesh, model_spacing)
        steps(f"registering {len(scan.points_S)} points at {len(scan.q)} views of {scan.archive}")
        document = registration_document(
            reg_model,
            cell,
            scan,
            model_name=str(model),
            calibration=None if loaded is None else (str(calibration), result_content_sha256(loaded[1])),
            T_E_W_prior=T_prior,
            settings=settings,
            about=joints or scans[0],
        )
        figures = document.registration
        steps(f"writing {output}")
        write_registration(output, document)
    emit(as_json, document_data(document), [*registration_lines(figures), f"wrote {output}"])
    if not figures.accepted:
        note(f"registration refused: {figures.message}")
        raise typer.Exit(EXIT_NEGATIVE)
