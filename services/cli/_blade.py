"""``grindcell blade``, ``scan-blade``, ``register`` and ``path``: the blade half of the cell from files.

Generate a blade and its grinding path (CAD frame {W}, mm), simulate a scan of it clamped on the
flange, register the scan to the CAD model on a calibration (``T_E_W``), and turn the path into
joint targets on the calibrated robot (seed eq. 1) with JSON, CSV and ABB RAPID outputs. The
path transformer on the bus does the same through :mod:`services.workflows.blade`.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import typer

from libcal.blade import GrindingPath, raster_path
from libcal.frames import matrix_to_rotvec
from libcal.path import JointPath
from libcal.registration import RegistrationSettings, prepare_model, register_scan
from libcal.simulation import clamping_error, nominal_blade_clamping
from schemas.path_transform import RegistrationFigures
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import Steps, mm, note
from services.io import DocumentError, about_file, load_result, result_content_sha256, write_json
from services.io.blade_files import (
    RegistrationRecord,
    read_blade_scan,
    read_mesh,
    read_path,
    read_registration,
    read_transform,
    write_blade_scan,
    write_joint_path,
    write_mesh,
    write_path,
    write_registration,
)
from services.workflows.blade import (
    BLADE_KINDS,
    INLIER_DISTANCE,
    BladeKind,
    BladeScanSettings,
    kind_blade,
    plan_blade_path,
    registration_figures,
    simulate_blade_scan,
)

MeshFormat = Literal["stl", "ply", "obj"]
RapidMode = Literal["joints", "robtargets"]

#: Problems listed on stderr before the rest is counted.
SHOWN_PROBLEMS = 10

KindOpt = Annotated[
    BladeKind, typer.Option("--kind", help="Built-in blade: nuclear (900 mm) or aviation (320 mm).")
]
NSpanOpt = Annotated[int, typer.Option("--n-span", min=2, help="Mesh: airfoil sections along the span.")]
NChordOpt = Annotated[int, typer.Option("--n-chord", min=3, help="Mesh: points per side of a section.")]
CalibrationOpt = Annotated[
    Path, typer.Option("--calibration", help="Calibration result file (grindcell calibrate).")
]


def _emit(as_json: bool, data: dict[str, Any], lines: list[str]) -> None:
    """``data`` as JSON, or ``lines`` as text, on stdout."""
    typer.echo(json.dumps(data, indent=2) if as_json else "\n".join(lines))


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
    _emit(as_json, data, lines)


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
    n_span: NSpanOpt = 120,
    n_chord: NChordOpt = 60,
    as_json: JsonOpt = False,
) -> None:
    """Simulate a scan of the blade clamped on the flange with a random error, at views of both sides.

    The cell is the simulated one of ``grindcell simulate`` (the seed's IRB6650S with its Table II
    errors). Writes the scan (.npz: points_S (M, 3) float32 mm in {S}, pose_index (M,), q (K, 6)
    rad) and, beside it, <stem>.clamping.json with the true T_E_W — for checks only: it is in the
    true cell's flange frame, which a calibration from sphere centres fixes only up to its gauge.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        spec = BLADE_KINDS[kind]
        mesh = kind_blade(kind, n_span=n_span, n_chord=n_chord).mesh if model is None else read_mesh(model)
        settings = BladeScanSettings(
            views_per_side, seed, max_offset, max_angle, rays_x, rays_y, sigma_z, fixture, repeatability
        )
        steps(f"scanning the {spec.name} blade at {2 * views_per_side} poses, seed {seed}")
        simulated = simulate_blade_scan(spec, mesh, settings)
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
                "note": "simulation truth in the true cell's {E}; compare with a registration on that cell",
            },
        )
    data = {
        "scan": str(output),
        "clamping": str(truth),
        "points": len(scan.points_S),
        "poses": len(scan.q),
        "clamping_offset_mm": offset,
        "clamping_angle_deg": float(np.rad2deg(angle)),
    }
    lines = [
        f"scan         {len(scan.points_S)} points at {len(scan.q)} poses (σ_z {sigma_z:g} mm"
        f"{', fixture clutter' if fixture else ''})",
        f"clamping     true T_E_W off nominal by {offset:.3f} mm, {np.rad2deg(angle):.3f}°",
        f"wrote {output}",
        f"wrote {truth}",
    ]
    _emit(as_json, data, lines)


def _prior(prior: str) -> np.ndarray | None:
    """``--prior``: none, nominal (:func:`nominal_blade_clamping`) or a JSON file with ``T_E_W``."""
    if prior == "none":
        return None
    if prior == "nominal":
        return np.asarray(nominal_blade_clamping())
    return read_transform(Path(prior), "T_E_W")


def registration_lines(fig: RegistrationFigures) -> list[str]:
    """What a registration found, for people: the verdict, ``T_E_W``, its σ, points and times."""
    T = np.asarray(fig.T_E_W)
    rotvec = matrix_to_rotvec(T[:3, :3])
    angle = float(np.linalg.norm(rotvec))
    axis = rotvec / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
    lines = [
        f"registration {'accepted' if fig.accepted else 'REFUSED'}: {fig.message}",
        f"T_E_W        origin ({', '.join(f'{v:.4f}' for v in T[:3, 3])}) mm, rotation "
        f"{np.rad2deg(angle):.4f}° about ({', '.join(f'{v:.3f}' for v in axis)})",
    ]
    if fig.covariance is not None:
        sd = np.sqrt(np.clip(np.diag(np.asarray(fig.covariance)), 0.0, None))
        cond = "n/a" if fig.condition_number is None else f"{fig.condition_number:.3g}"
        lines.append(
            f"σ            translation ({', '.join(f'{1e3 * v:.2f}' for v in sd[:3])}) µm, rotation "
            f"({', '.join(f'{1e6 * v:.2f}' for v in sd[3:])}) µrad (condition number {cond})"
        )
    if fig.view_offsets:
        offsets = ", ".join("—" if v is None else f"{1e3 * v:+.1f}" for v in fig.view_offsets)
        lines.append(f"views        offsets along the normals ({offsets}) µm")
    stages = ", ".join(f"{k} {v:.2f}" for k, v in fig.timings.items() if k != "total")
    lines += [
        f"points       {fig.n_points} in the fine fit, {fig.iterations} iterations",
        f"time         {fig.timings.get('total', 0.0):.2f} s ({stages})",
    ]
    return lines


def register_command(
    scan: Annotated[Path, typer.Argument(help="Blade scan file (.npz: points_S, pose_index, q).")],
    model: Annotated[Path, typer.Option("--model", help="CAD mesh of the blade (STL, PLY, OBJ; mm, {W}).")],
    calibration: CalibrationOpt,
    prior: Annotated[
        str,
        typer.Option(
            "--prior",
            help="Starting clamping T_E_W: none (searched), nominal, or a JSON file "
            "(4×4 mm, bare or under T_E_W).",
        ),
    ] = "none",
    output: Annotated[Path, typer.Option("-o", "--out", help="Registration file to write.")] = Path(
        "registration.json"
    ),
    model_spacing: Annotated[float, typer.Option("--model-spacing", help="CAD surface sampling, mm.")] = 0.7,
    inlier_distance: Annotated[
        float,
        typer.Option("--inlier-distance", help="Inlier band around the CAD, mm."),
    ] = INLIER_DISTANCE,
    threads: Annotated[int, typer.Option("--threads", min=1, help="Threads of the fine fit.")] = 1,
    as_json: JsonOpt = False,
) -> None:
    """Register a blade scan to its CAD model on a calibration: the clamping T_E_W and how far to trust it.

    Each pose's cloud is mapped {S} → {E} with the calibrated cell at its joint readings, the
    merged scan matched to the CAD model. Writes the registration file (T_E_W, fitness, inlier
    RMSE, overlap, covariance, verdict, timings) also when refused. Exit code 0: accepted; 1:
    refused (too little fit or overlap, ambiguous; the reason on stderr); 2: unusable input.
    """
    with exit_on_bad_input():
        steps = Steps(3)
        lib, doc = load_result(calibration)
        data = read_blade_scan(scan)
        n = lib.model.robot.n_joints
        if data.q.shape[1] != n:
            raise DocumentError(
                scan, f"q: {data.q.shape[1]} readings per pose; the robot of {calibration} has {n} joints"
            )
        mesh, T_prior = read_mesh(model), _prior(prior)
        settings = RegistrationSettings(inlier_distance=inlier_distance, num_threads=threads)
        steps(f"sampling {model} every {model_spacing:g} mm")
        reg_model = prepare_model(mesh, np.random.default_rng(0), spacing=model_spacing)
        steps(f"registering {len(data.points_S)} points at {len(data.q)} poses of {scan} on {calibration}")
        with about_file(scan):
            res = register_scan(
                reg_model,
                lib.model,
                data.points_S,
                data.pose_index,
                data.q,
                T_E_W_prior=T_prior,
                settings=settings,
            )
        figures = registration_figures(res)
        steps(f"writing {output}")
        record = RegistrationRecord(
            figures, str(scan), str(model), str(calibration), result_content_sha256(doc), T_prior
        )
        write_registration(output, record)
    _emit(as_json, record.to_json(), [*registration_lines(figures), f"wrote {output}"])
    if not figures.accepted:
        note(f"registration refused: {figures.message}")
        raise typer.Exit(EXIT_NEGATIVE)


def _clamping(registration: Path, calibration: Path, sha256: str) -> np.ndarray:
    """``T_E_W`` (4, 4) of an accepted registration made on the calibration with digest ``sha256``."""
    record = read_registration(registration)
    fig = record.figures
    if not fig.accepted:
        raise DocumentError(
            registration, f"registration.accepted: false (refused: {fig.message}); no clamping to plan with"
        )
    if record.calibration_sha256 != sha256:
        raise DocumentError(
            registration,
            f"calibration_sha256: the scan was mapped with {record.calibration} "
            f"(sha256:{record.calibration_sha256[:12]}), not {calibration} (sha256:{sha256[:12]}); "
            "T_E_W holds on that calibration only — register again with this one",
        )
    return np.asarray(fig.T_E_W, dtype=np.float64)


def problem_lines(grinding: GrindingPath, plan: JointPath) -> list[str]:
    """The first :data:`SHOWN_PROBLEMS` problems of ``plan``, one a line, and how many more."""
    lines = [
        f"waypoint {p.index} (strip {int(grinding.strip[p.index])}): {p.kind}: {p.detail}"
        for p in plan.problems[:SHOWN_PROBLEMS]
    ]
    if len(plan.problems) > SHOWN_PROBLEMS:
        lines.append(f"… and {len(plan.problems) - SHOWN_PROBLEMS} more problems")
    return lines


def path_command(
    path_file: Annotated[
        Path, typer.Argument(help="Grinding path file in {W} (CSV or JSON, grindcell blade).")
    ],
    registration: Annotated[
        Path, typer.Option("--registration", help="Registration file (grindcell register).")
    ],
    calibration: CalibrationOpt,
    belt: Annotated[
        Path | None,
        typer.Option(
            "--belt",
            help="Belt frame T_T_S: a JSON file (4×4 mm, bare or under T_T_S) "
            "[default: the simulated cell's].",
        ),
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out-dir", help="Directory for the outputs.")] = Path("."),
    rapid: Annotated[
        bool, typer.Option("--rapid", help="Also write an ABB RAPID module GrindPath.mod.")
    ] = False,
    rapid_mode: Annotated[
        RapidMode,
        typer.Option(
            "--rapid-mode", help="joints: jointtargets + MoveAbsJ; robtargets: MoveL on the nominal model."
        ),
    ] = "joints",
    as_json: JsonOpt = False,
) -> None:
    """Joint targets of a grinding path on the calibrated robot (seed eq. 1: T_T_W = T_T_B · T_B_E · T_E_W).

    One arm configuration for the whole path; joint limits, reachability, jumps and joint speeds
    are checked at every waypoint and nothing is clipped. Writes joints.json and joints.csv (each
    waypoint with its ok flag) and, with --rapid and a feasible path, GrindPath.mod. Exit code 0:
    feasible; 1: some waypoints cannot be executed (the first are listed on stderr); 2: bad input.
    """
    with exit_on_bad_input():
        steps = Steps(2)
        lib, doc = load_result(calibration)
        T_E_W = _clamping(registration, calibration, result_content_sha256(doc))
        grinding = read_path(path_file)
        T_T_S = None if belt is None else read_transform(belt, "T_T_S")
        steps(f"planning {len(grinding)} waypoints of {path_file} on {calibration}")
        plan = plan_blade_path(lib.model, lib.prior, grinding, T_E_W, T_T_S)
        files = [out_dir / "joints.json", out_dir / "joints.csv"]
        if rapid and plan.feasible:
            files.append(out_dir / "GrindPath.mod")
        steps(f"writing {out_dir}")
        for file in files:
            write_joint_path(file, grinding, plan, mode=rapid_mode, nominal=lib.prior.robot)
    kinds = Counter(p.kind for p in plan.problems)
    verdict = "feasible" if plan.feasible else ", ".join(f"{n} {k}" for k, n in kinds.items())
    ok = np.asarray(plan.ok, dtype=bool)
    residual = float(plan.position_error[ok].max()) if ok.any() else None
    data = {
        "waypoints": len(grinding),
        "strips": len(np.unique(grinding.strip)),
        "branch": plan.branch,
        "feasible": plan.feasible,
        "executable": int(ok.sum()),
        "max_position_error_mm": residual,
        "problems": [{"index": p.index, "kind": p.kind, "detail": p.detail} for p in plan.problems],
        "files": [str(f) for f in files],
    }
    lines = [
        f"path         {len(grinding)} waypoints, arm branch {plan.branch}: {verdict}",
        f"executable   {int(ok.sum())} of {len(grinding)} waypoints"
        + ("" if residual is None else f", IK residual {mm(residual)} mm at most on the calibrated model"),
        *(f"wrote {f}" for f in files),
    ]
    _emit(as_json, data, lines)
    if not plan.feasible:
        for line in problem_lines(grinding, plan):
            note(line)
        if rapid:
            note("no RAPID module written: the path is not feasible")
        raise typer.Exit(EXIT_NEGATIVE)
