"""``grindcell check-views`` and ``path``: check views of a grinding path, and its joint targets and
robot programs on the calibrated robot (seed eq. 1), refined at the check views if scanned there.

Options → :func:`services.workflows.blade.plan_registered_path` (the path transformer's
:func:`~services.workflows.blade.transform_path` runs the same after registering), with the
cross-file checks of :mod:`services.workflows.blade_inputs` → :mod:`services.cli._blade_render`.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from services.cli._blade_options import (
    BeltOpt,
    CalibrationOpt,
    ModelSpacingOpt,
    RapidMode,
    RegistrationOpt,
)
from services.cli._blade_render import (
    check_lines,
    emit,
    path_data,
    path_lines,
    problem_lines,
)
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import Steps, note
from services.io import about_file, document_data, load_result, result_content_sha256
from services.io.blade_files import (
    PROGRAM_FORMATS,
    check_views_document,
    check_views_of,
    program_files,
    read_blade_scan,
    read_check_views,
    read_mesh,
    read_path,
    read_registration,
    read_transform,
    write_check_views,
    write_joint_path,
    write_program,
)
from services.workflows.blade import (
    BladeScanData,
    CheckRequest,
    belt_frame,
    blade_check_views,
    plan_registered_path,
    registration_model,
    registration_settings,
)
from services.workflows.blade_inputs import accepted_registration, scan_at_views, views_for


def _belt_frame(belt: Path | None) -> np.ndarray:
    """``T_T_S`` (4, 4) mm of ``--belt``, or the simulated cell's."""
    return belt_frame(None if belt is None else read_transform(belt, "T_T_S"))


def check_views_command(
    path_file: Annotated[
        Path, typer.Argument(help="Grinding path file in {W} (CSV or JSON, grindcell blade).")
    ],
    registration: RegistrationOpt,
    calibration: CalibrationOpt,
    belt: BeltOpt = None,
    per_strip: Annotated[int, typer.Option("--per-strip", min=1, help="Check views per strip.")] = 3,
    retract: Annotated[
        float, typer.Option("--retract", min=0.0, help="The blade backed off the belt by this, mm.")
    ] = 50.0,
    output: Annotated[Path, typer.Option("-o", "--out", help="Check-views file to write.")] = Path(
        "check-views.json"
    ),
    as_json: JsonOpt = False,
) -> None:
    """Check views of a grinding path: postures of its waypoints, backed off the belt, to scan the blade at.

    The clamping registered from the main scan holds exactly only at the scan poses; a scan at
    the check views (scan-blade --at) refines it where the path runs (path --check-scan). The
    views sit at the centres of --per-strip equal parts of each strip, solved on the calibrated
    robot, the blade --retract mm off the belt along its normal. Exit code 0: planned; 1: a strip
    has no waypoint reachable backed off (named on stderr); 2: bad input.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        lib, doc = load_result(calibration)
        sha256 = result_content_sha256(doc)
        merged = accepted_registration(read_registration(registration), registration, calibration, sha256)
        T_E_W = np.asarray(merged.T_E_W, dtype=np.float64)
        grinding = read_path(path_file)
        T_T_S = _belt_frame(belt)
        steps(f"planning {per_strip} check views per strip of {path_file}, {retract:g} mm off the belt")
        try:
            views = blade_check_views(
                lib.model, lib.prior, grinding, T_E_W, T_T_S, per_strip=per_strip, retract=retract
            )
        except ValueError as exc:  # the options and files are checked: what is left is reach
            note(f"check views refused: {' '.join(str(exc).split())}")
            raise typer.Exit(EXIT_NEGATIVE) from exc
        strip = np.asarray(grinding.strip[views.waypoint], dtype=np.int64)
        document = check_views_document(
            views, strip, per_strip=per_strip, path=str(path_file), waypoints=len(grinding),
            registration=str(registration), calibration=str(calibration), calibration_sha256=sha256,
            T_E_W=T_E_W, T_T_S=T_T_S,
        )  # fmt: skip
        steps(f"writing {output}")
        write_check_views(output, document)
    strips = np.unique(strip)
    lines = [
        f"check views  {len(views)} on {len(strips)} strips ({per_strip} per strip asked), "
        f"{retract:g} mm off the belt",
        *(
            f"strip {int(s):<6} at waypoints {', '.join(str(int(i)) for i in views.waypoint[strip == s])}"
            for s in strips
        ),
        f"wrote {output}",
    ]
    emit(as_json, {**document_data(document), "strips": len(strips), "file": str(output)}, lines)


def _path_options(
    check_scan: Path | None,
    check_views: Path | None,
    model: Path | None,
    prior_sigma: float | None,
    clearance: float,
    air_speed: float,
    program: list[str] | None,
    rapid: bool,
) -> tuple[bool, list[str]]:
    """Check ``path``'s options: whether check views are asked for, and the program formats."""
    given = {"--check-scan": check_scan, "--check-views": check_views, "--model": model}
    missing = [k for k, v in given.items() if v is None]
    if 0 < len(missing) < len(given):
        raise ValueError(f"--check-scan, --check-views and --model go together; missing {', '.join(missing)}")
    if prior_sigma is not None and not prior_sigma > 0:
        raise ValueError(f"--prior-sigma: must be positive (mm), got {prior_sigma:g}")
    for key, value in (("--clearance", clearance), ("--air-speed", air_speed)):
        if not value > 0:
            raise ValueError(f"{key}: must be positive, got {value:g}")
    formats = list(dict.fromkeys([*(program or []), *(["rapid"] if rapid else [])]))
    unknown = [f for f in formats if f not in PROGRAM_FORMATS]
    if unknown:
        raise ValueError(f"--program: unknown format {unknown[0]!r}; use {', '.join(PROGRAM_FORMATS)}")
    return not missing, formats


def path_command(
    path_file: Annotated[
        Path, typer.Argument(help="Grinding path file in {W} (CSV or JSON, grindcell blade).")
    ],
    registration: RegistrationOpt,
    calibration: CalibrationOpt,
    belt: BeltOpt = None,
    out_dir: Annotated[Path, typer.Option("--out-dir", help="Directory for the outputs.")] = Path("."),
    program: Annotated[
        list[str] | None,
        typer.Option(
            "--program",
            help="Robot program for a feasible path (repeatable): rapid (GrindPath.mod), krl "
            "(GrindPath.src + GrindPath.dat), csv (GrindPath.csv, joint and Cartesian targets).",
        ),
    ] = None,
    rapid: Annotated[bool, typer.Option("--rapid", help="Same as --program rapid.")] = False,
    rapid_mode: Annotated[
        RapidMode,
        typer.Option(
            "--rapid-mode",
            help="robtargets: MoveL of the belt tool in the blade work object (nominal-model poses of "
            "the calibrated joints, with confdata); joints: jointtargets + MoveAbsJ.",
        ),
    ] = "robtargets",
    clearance: Annotated[
        float,
        typer.Option(
            "--clearance", help="Approach, retract and moves between strips this far above the belt, mm."
        ),
    ] = 30.0,
    air_speed: Annotated[
        float, typer.Option("--air-speed", help="Speed of the moves off the belt, mm/s.")
    ] = 200.0,
    check_scan: Annotated[
        Path | None,
        typer.Option(
            "--check-scan",
            help="Scan at the check views (.npz, scan-blade --at): each waypoint then uses the "
            "clamping seen at the views of its strip. Needs --check-views and --model.",
        ),
    ] = None,
    check_views: Annotated[
        Path | None,
        typer.Option("--check-views", help="Check-views file (grindcell check-views) of --check-scan."),
    ] = None,
    model: Annotated[
        Path | None,
        typer.Option("--model", help="CAD mesh of the blade (STL, PLY, OBJ; mm, {W}), for --check-scan."),
    ] = None,
    model_spacing: ModelSpacingOpt = 0.7,
    prior_sigma: Annotated[
        float | None,
        typer.Option(
            "--prior-sigma",
            help="How far a check view may move the registered clamping, mm (one σ, > 0) "
            "[default: the registration's view spread, clipped to 0.005–0.3 mm].",
        ),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Joint targets of a grinding path on the calibrated robot (seed eq. 1: T_T_W = T_T_B · T_B_E · T_E_W).

    One arm configuration for the whole path; joint limits, reachability, jumps and joint speeds
    are checked at every waypoint and nothing is clipped. Writes joints.json and joints.csv (each
    waypoint with its ok flag) and, for a feasible path, the robot programs of --program: the belt
    as the stationary tool and the blade as the work object the robot holds, an approach and a
    retract --clearance mm above the belt and the strips joined above it, the calibration's id
    and SHA-256 in the header. With
    --check-scan each check view's cloud refines the registered clamping (MAP, the registration as
    the prior, --prior-sigma) and each waypoint uses the clamping interpolated between the views of
    its strip. Exit code 0: feasible; 1: some waypoints cannot be executed (the first are listed on
    stderr), or no check view was accepted; 2: bad input.
    """
    with exit_on_bad_input():
        checking, formats = _path_options(
            check_scan, check_views, model, prior_sigma, clearance, air_speed, program, rapid
        )
        steps = Steps(4 if checking else 2)
        lib, doc = load_result(calibration)
        sha256 = result_content_sha256(doc)
        merged = accepted_registration(read_registration(registration), registration, calibration, sha256)
        T_E_W = np.asarray(merged.T_E_W, dtype=np.float64)
        grinding = read_path(path_file)
        T_T_S = None if belt is None else read_transform(belt, "T_T_S")
        check, reg_model = None, None
        if check_scan is not None and check_views is not None and model is not None:
            record = views_for(
                read_check_views(check_views), check_views, calibration=calibration, sha256=sha256,
                n_joints=lib.model.robot.n_joints, registration=registration, T_E_W=T_E_W,
                path_file=path_file, grinding=grinding, belt=belt, T_T_S=_belt_frame(belt),
            )  # fmt: skip
            data_scan, mesh = read_blade_scan(check_scan), read_mesh(model)
            scan_at_views(data_scan, check_scan, record, check_views)
            steps(f"sampling {model} every {model_spacing:g} mm")
            reg_model = registration_model(mesh, model_spacing)
            steps(f"refining the clamping at the {len(record.views)} check views of {check_scan}")
            taken = BladeScanData(
                data_scan.points_S, data_scan.pose_index, data_scan.q, "file", str(check_scan)
            )
            check = CheckRequest(
                take=lambda _q: taken, views=check_views_of(record), per_strip=record.per_strip,
                prior_sigma=prior_sigma, required=True,
            )  # fmt: skip
        stored = doc.cell_id is not None and doc.version is not None
        header = (
            ("calibration", f"{doc.cell_id}/v{doc.version}" if stored else str(calibration)),
            ("calibration sha256", sha256),
            ("registration", str(registration)),
            ("path", str(path_file)),
        )
        steps(f"planning {len(grinding)} waypoints of {path_file} on {calibration}")
        with about_file(check_scan) if check_scan is not None else contextlib.nullcontext():
            outcome = plan_registered_path(
                lib.model, lib.prior, reg_model, grinding, T_E_W, view_spread=merged.view_spread,
                T_T_S=T_T_S, check=check, settings=registration_settings(), program=bool(formats),
                header=header, clearance=clearance, air_speed=air_speed,
            )  # fmt: skip
        if outcome.refusal_kind == "no-check-view-accepted" and outcome.check is not None:
            for line in check_lines(outcome.check):
                note(line)
            note("no check view accepted: plan without --check-scan, or scan at the check views again")
            raise typer.Exit(EXIT_NEGATIVE)
        plan = outcome.plan
        assert plan is not None  # refused only for the check views
        if outcome.program_error is not None:
            note(f"no robot program written: {outcome.program_error}")
            raise typer.Exit(EXIT_NEGATIVE)
        files = [out_dir / "joints.json", out_dir / "joints.csv"]
        steps(f"writing {out_dir}")
        for file in files:
            write_joint_path(file, grinding, plan)
        if outcome.program is not None:
            for fmt in formats:
                files += write_program(out_dir, outcome.program, fmt, rapid_mode=rapid_mode)
    names = [str(f) for f in files]
    data: dict[str, Any] = path_data(grinding, plan, names)
    if outcome.check is not None:
        data["check_views"] = {
            **outcome.check.model_dump(mode="json"),
            "file": str(check_views),
            "scan": str(check_scan),
        }
    emit(as_json, data, path_lines(grinding, plan, outcome.check, names))
    if not plan.feasible:
        for line in problem_lines(grinding, plan):
            note(line)
        if formats:
            written = ", ".join(str(f) for fmt in formats for f in program_files(out_dir, fmt))
            note(f"no robot program written ({written}): the path is not feasible")
        raise typer.Exit(EXIT_NEGATIVE)
