"""``grindcell blade``, ``scan-blade``, ``register``, ``check-views`` and ``path``: the blade half of the
cell from files.

Generate a blade and its grinding path (CAD frame {W}, mm), simulate a scan of it clamped on the
flange, register a scan to the CAD model (``T_E_W``: a ``.npz`` scan, or point-cloud files per
view with their joint readings in a sidecar, or clouds already in the flange frame, or a part on
a fixture), and turn the path into joint targets on the calibrated robot (seed eq. 1) with JSON,
CSV and robot-program outputs. Check views (postures of the path backed off the belt) refine the
clamping where the path runs: plan them, scan the blade there, and plan the path with the
clampings seen at them.

Each command is options → the blade workflow (:mod:`services.workflows.blade`, the one the path
transformer on the bus calls; cross-file checks in :mod:`services.workflows.blade_inputs`) →
rendering (:mod:`services.cli._blade_render`); files are read and written by
:mod:`services.io.blade_files`.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from libcal.blade import Mesh, raster_path
from libcal.path import NOMINAL_STANDOFF, nominal_blade_clamping
from libcal.registration import RegistrationModel, prepare_model
from libcal.simulation import clamping_error
from schemas.blade import BladeRegistrationDocument, ScanFrame
from services.cli._blade_options import (
    BeltOpt,
    CalibrationOpt,
    KindOpt,
    MeshFormat,
    ModelSpacingOpt,
    NChordOpt,
    NSpanOpt,
    RapidMode,
    RegistrationOpt,
)
from services.cli._blade_render import (
    check_lines,
    emit,
    path_data,
    path_lines,
    problem_lines,
    registration_lines,
)
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import Steps, note
from services.io import about_file, document_data, load_result, result_content_sha256, write_json
from services.io.blade_files import (
    PROGRAM_FORMATS,
    check_views_document,
    check_views_of,
    program_files,
    read_any_blade_scan,
    read_blade_scan,
    read_check_views,
    read_mesh,
    read_path,
    read_registration,
    read_transform,
    write_blade_scan,
    write_check_views,
    write_joint_path,
    write_mesh,
    write_path,
    write_program,
    write_registration,
)
from services.workflows.blade import (
    BLADE_KINDS,
    INLIER_DISTANCE,
    BladeScanData,
    CheckRequest,
    belt_frame,
    blade_check_views,
    kind_blade,
    plan_registered_path,
    register_blade,
    registration_figures,
    registration_settings,
    scan_readings,
)
from services.workflows.blade_inputs import accepted_registration, scan_at_views, views_for
from services.workflows.blade_simulation import BladeScanSettings, simulate_blade_scan, simulate_check_scan


def blade_command(
    out_dir: Annotated[Path, typer.Argument(help="Directory for blade.<fmt>, path.json and path.csv.")],
    kind: KindOpt = "nuclear",
    strips_per_side: Annotated[
        int, typer.Option("--strips-per-side", min=1, help="Raster strips on each blade side.")
    ] = 8,
    spacing: Annotated[float, typer.Option("--spacing", help="Waypoint spacing along a strip, mm.")] = 2.0,
    feed: Annotated[float, typer.Option("--feed", help="Contact feed speed, mm/s.")] = 20.0,
    mesh_format: Annotated[MeshFormat, typer.Option("--mesh-format", help="CAD mesh file format.")] = "stl",
    n_span: NSpanOpt = 120,
    n_chord: NChordOpt = 60,
    as_json: JsonOpt = False,
) -> None:
    """Generate a parametric turbine blade (mesh in {W}, mm) and its raster grinding path.

    The path runs spanwise strips over the pressure side, then the suction side; each waypoint is
    a contact frame (point, outward normal, strip axis) with a feed. The default mesh is the one
    the simulated cell's scanner and path transformer use.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        steps(f"generating the {kind} blade ({n_span} sections of {2 * n_chord} points) and its path")
        blade = kind_blade(kind, n_span=n_span, n_chord=n_chord)
        grinding = raster_path(blade.spec, strips_per_side=strips_per_side, spacing=spacing, feed=feed)
        files = [out_dir / f"blade.{mesh_format}", out_dir / "path.json", out_dir / "path.csv"]
        steps(f"writing {out_dir}")
        write_mesh(files[0], blade.mesh)
        for file in files[1:]:
            write_path(file, grinding)
    spec, mesh = blade.spec, blade.mesh
    strips = len(np.unique(grinding.strip))
    data = {
        "blade": spec.name,
        "faces": len(mesh.faces),
        "vertices": len(mesh.vertices),
        "span_mm": spec.span,
        "length_mm": spec.length,
        "waypoints": len(grinding),
        "strips": strips,
        "files": [str(f) for f in files],
    }
    lines = [
        f"blade        {spec.name}: {len(mesh.faces)} faces, span {spec.span:g} mm "
        f"({spec.length:g} mm overall)",
        f"path         {len(grinding)} waypoints on {strips} strips, {spacing:g} mm apart, "
        f"feed {feed:g} mm/s",
        *(f"wrote {f}" for f in files),
    ]
    emit(as_json, data, lines)


def _clamping_path(scan: Path) -> Path:
    """``scan.npz`` → ``scan.clamping.json`` beside it."""
    return scan.with_name(f"{scan.stem}.clamping.json")


def scan_blade_command(
    output: Annotated[Path, typer.Argument(help="Blade scan file to write (.npz).")],
    kind: KindOpt = "nuclear",
    model: Annotated[
        Path | None,
        typer.Option(
            "--model", help="Mesh file of the blade to scan [default: the built-in blade of --kind]."
        ),
    ] = None,
    views_per_side: Annotated[int, typer.Option("--views-per-side", min=1, help="Scan views per side.")] = 2,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the clamping error and the noise.")] = 0,
    max_offset: Annotated[
        float, typer.Option("--max-offset", min=0.0, help="Clamping error: up to this per axis, mm.")
    ] = 3.0,
    max_angle: Annotated[
        float, typer.Option("--max-angle", min=0.0, help="Clamping error: up to this rotation, degrees.")
    ] = 3.0,
    rays_x: Annotated[int, typer.Option("--rays-x", min=1, help="Scanner rays across the view.")] = 400,
    rays_y: Annotated[int, typer.Option("--rays-y", min=1, help="Scanner rays down the view.")] = 240,
    sigma_z: Annotated[
        float, typer.Option("--sigma-z", min=0.0, help="Scanner noise along the ray, mm.")
    ] = 0.02,
    fixture: Annotated[
        bool, typer.Option("--fixture/--no-fixture", help="Scan the clamping fixture too (clutter).")
    ] = True,
    repeatability: Annotated[
        float, typer.Option("--repeatability", min=0.0, help="Robot repeatability at the scan poses, mm.")
    ] = 0.0,
    at: Annotated[
        Path | None,
        typer.Option(
            "--at",
            help="Check-views file (grindcell check-views): scan at its joint targets, next to the "
            "belt, instead of at the main views.",
        ),
    ] = None,
    clamping: Annotated[
        Path | None,
        typer.Option(
            "--clamping",
            help="True clamping to scan: JSON with T_E_W_true (4×4 mm), e.g. the <stem>.clamping.json "
            "of the main scan [default: drawn from --seed].",
        ),
    ] = None,
    belt: Annotated[
        bool | None,
        typer.Option(
            "--belt/--no-belt",
            help="The belt in the scene (clutter, occlusion) [default: with --at only].",
            show_default=False,
        ),
    ] = None,
    n_span: NSpanOpt = 120,
    n_chord: NChordOpt = 60,
    as_json: JsonOpt = False,
) -> None:
    """Simulate a scan of the blade clamped on the flange with a random error, at views of both sides.

    The cell is the simulated one of ``grindcell simulate`` (the seed's IRB6650S with its Table II
    errors). Writes the scan (.npz: points_S (M, 3) float32 mm in {S}, pose_index (M,), q (K, 6)
    rad) and, beside it, <stem>.clamping.json with the true T_E_W — for checks only: it is in the
    true cell's flange frame, which a calibration from sphere centres fixes only up to its gauge.
    With --at the poses are the check views of that file, the belt of its T_T_S in the scene;
    pass the main scan's <stem>.clamping.json as --clamping to scan the same clamping.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        spec = BLADE_KINDS[kind]
        mesh = kind_blade(kind, n_span=n_span, n_chord=n_chord).mesh if model is None else read_mesh(model)
        settings = BladeScanSettings(
            views_per_side, seed, max_offset, max_angle, rays_x, rays_y, sigma_z, fixture, repeatability
        )
        T_true = None if clamping is None else read_transform(clamping, "T_E_W_true")
        with_belt = at is not None if belt is None else belt
        if at is None:
            steps(f"scanning the {spec.name} blade at {2 * views_per_side} poses, seed {seed}")
            simulated = simulate_blade_scan(spec, mesh, settings, T_true, belt=with_belt)
        else:
            record = read_check_views(at)
            steps(
                f"scanning the {spec.name} blade at the {len(record.views)} check views of {at}, seed {seed}"
            )
            with about_file(at):
                simulated = simulate_check_scan(
                    spec, mesh, check_views_of(record).q, settings, T_true,
                    T_T_S=np.asarray(record.T_T_S), belt=with_belt,
                )  # fmt: skip
        scan, truth = simulated.scan, _clamping_path(output)
        steps(f"writing {output}")
        write_blade_scan(output, scan.points_S, scan.pose_index, scan.q)
        offset, angle = clamping_error(simulated.T_E_W_nominal, simulated.T_E_W)
        write_json(
            truth,
            {
                "blade": spec.name,
                "seed": seed,
                "T_E_W_true": simulated.T_E_W.tolist(),
                "T_E_W_nominal": simulated.T_E_W_nominal.tolist(),
                "check_views": None if at is None else str(at),
                "note": "simulation truth in the true cell's {E}; compare with a registration on that cell",
            },
        )
    belt_points = int(np.count_nonzero(scan.source == 3))
    data = {
        "scan": str(output),
        "clamping": str(truth),
        "points": len(scan.points_S),
        "poses": len(scan.q),
        "check_views": None if at is None else str(at),
        "belt": with_belt,
        "belt_points": belt_points,
        "clamping_offset_mm": offset,
        "clamping_angle_deg": float(np.rad2deg(angle)),
    }
    clutter = "".join(
        [", fixture clutter" if fixture else "", f", {belt_points} belt points" if with_belt else ""]
    )
    lines = [
        f"scan         {len(scan.points_S)} points at {len(scan.q)} "
        f"{'poses' if at is None else 'check views'} (σ_z {sigma_z:g} mm{clutter})",
        f"clamping     true T_E_W off nominal by {offset:.3f} mm, {np.rad2deg(angle):.3f}°",
        f"wrote {output}",
        f"wrote {truth}",
    ]
    emit(as_json, data, lines)


def _prior(prior: str, standoff: float, rotvec_deg: str | None) -> np.ndarray | None:
    """``--prior``: none, nominal (:func:`libcal.path.nominal_blade_clamping` at ``--prior-standoff`` mm
    turned by ``--prior-rotvec-deg``), or a JSON file with ``T_E_W``."""
    if prior == "none":
        return None
    if prior == "nominal":
        rotvec = None
        if rotvec_deg is not None:
            try:
                rotvec = np.deg2rad([float(v) for v in rotvec_deg.split(",")])
            except ValueError as exc:
                raise ValueError(
                    f"--prior-rotvec-deg: expected three numbers rx,ry,rz (degrees), got {rotvec_deg!r}"
                ) from exc
            if rotvec.shape != (3,):
                raise ValueError(f"--prior-rotvec-deg: expected three numbers rx,ry,rz, got {rotvec_deg!r}")
        return np.asarray(nominal_blade_clamping(standoff, rotvec))
    return read_transform(Path(prior), "T_E_W")


def _registration_model(mesh: Mesh, spacing: float) -> RegistrationModel:
    """The CAD mesh ({W}, mm) sampled every ``spacing`` mm for registration (seeded: reproducible, and
    the path transformer's :class:`~services.path_transformer.handlers.ModelCache` samples alike)."""
    return prepare_model(mesh, np.random.default_rng(0), spacing=spacing)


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
    model_spacing: ModelSpacingOpt = 0.7,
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
        if frame == "scanner-robot" and calibration is None:
            raise ValueError("--calibration: a scan in {S} taken by the robot is mapped into {E} with one")
        if frame != "scanner-robot" and joints is not None:
            raise ValueError(f"--joints: a {frame} scan needs no joint readings")
        loaded = None if calibration is None else load_result(calibration)
        data = read_any_blade_scan(scans, joints)
        if frame == "scanner-robot" and data.q.shape[1] == 0:
            raise ValueError("--joints: cloud files in {S} need the joint readings of each view")
        names = ", ".join(str(s) for s in scans)
        scan = BladeScanData(data.points_S, data.pose_index, data.q, "file", names, frame)
        cell = None if loaded is None else loaded[0].model
        if frame == "scanner-robot":
            with about_file(joints or scans[0]):
                scan_readings(scan, cell, f"the robot of {calibration}")
        mesh, T_prior = read_mesh(model), _prior(prior, prior_standoff, prior_rotvec_deg)
        settings = registration_settings(inlier_distance, threads)
        steps(f"sampling {model} every {model_spacing:g} mm")
        reg_model = _registration_model(mesh, model_spacing)
        steps(f"registering {len(data.points_S)} points at {len(data.q)} views of {names}")
        with about_file(joints or scans[0]):
            res = register_blade(
                reg_model,
                None if loaded is None else loaded[0].model,
                scan,
                T_E_W_prior=T_prior,
                settings=settings,
            )
        figures = registration_figures(res)
        steps(f"writing {output}")
        document = BladeRegistrationDocument(
            scan=names,
            model=str(model),
            scan_frame=frame,
            calibration=None if calibration is None else str(calibration),
            calibration_sha256=None if loaded is None else result_content_sha256(loaded[1]),
            T_E_W_prior=None if T_prior is None else T_prior.tolist(),
            registration=figures,
        )
        write_registration(output, document)
    emit(as_json, document_data(document), [*registration_lines(figures), f"wrote {output}"])
    if not figures.accepted:
        note(f"registration refused: {figures.message}")
        raise typer.Exit(EXIT_NEGATIVE)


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
            reg_model = _registration_model(mesh, model_spacing)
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
