"""``grindcell blade``, ``scan-blade``, ``register``, ``check-views`` and ``path``: the blade half of the
cell from files.

Generate a blade and its grinding path (CAD frame {W}, mm), simulate a scan of it clamped on the
flange, register the scan to the CAD model on a calibration (``T_E_W``), and turn the path into
joint targets on the calibrated robot (seed eq. 1) with JSON, CSV and ABB RAPID outputs. Check
views (postures of the path backed off the belt) refine the clamping where the path runs: plan
them, scan the blade there, and plan the path with the clampings seen at them. The path
transformer on the bus does the same through :mod:`services.workflows.blade`.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import typer
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    FiniteFloat,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveInt,
    ValidationError,
)

from libcal.blade import GrindingPath, Mesh, raster_path
from libcal.frames import matrix_to_rotvec
from libcal.path import CheckViews, JointPath, default_belt_frame, nominal_blade_clamping
from libcal.registration import (
    RegistrationModel,
    RegistrationSettings,
    local_prior_sigma,
    prepare_model,
    register_scan,
)
from libcal.simulation import clamping_error
from schemas.geometry import Transform
from schemas.path_transform import RegistrationFigures
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import Steps, mm, note
from services.io import (
    DocumentError,
    about_file,
    describe_validation_error,
    load_result,
    read_json,
    result_content_sha256,
    write_json,
)
from services.io.blade_files import (
    PROGRAM_FORMATS,
    RegistrationRecord,
    program_files,
    read_blade_scan,
    read_mesh,
    read_path,
    read_registration,
    read_transform,
    write_blade_scan,
    write_joint_path,
    write_mesh,
    write_path,
    write_program,
    write_registration,
)
from services.workflows.blade import (
    BLADE_KINDS,
    INLIER_DISTANCE,
    BladeKind,
    CheckedClamping,
    blade_check_views,
    blade_program,
    check_clampings,
    kind_blade,
    plan_blade_path,
    registration_figures,
)
from services.workflows.blade_simulation import BladeScanSettings, simulate_blade_scan, simulate_check_scan

MeshFormat = Literal["stl", "ply", "obj"]
RapidMode = Literal["robtargets", "joints"]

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
                    spec, mesh, record.views.q, settings, T_true, T_T_S=record.T_T_S, belt=with_belt
                )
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


def _registration_model(mesh: Mesh, spacing: float) -> RegistrationModel:
    """The CAD mesh ({W}, mm) sampled every ``spacing`` mm for registration (seeded: reproducible)."""
    return prepare_model(mesh, np.random.default_rng(0), spacing=spacing)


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
        reg_model = _registration_model(mesh, model_spacing)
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


def _registration(registration: Path, calibration: Path, sha256: str) -> RegistrationFigures:
    """The figures of an accepted registration made on the calibration with digest ``sha256``."""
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
    return fig


class _CheckViewRow(BaseModel):
    """One check view in the file: the waypoint whose posture it takes, its strip, its joints (rad)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    waypoint: NonNegativeInt
    strip: int
    q_rad: list[FiniteFloat] = Field(min_length=1)


class _CheckViewsDocument(BaseModel):
    """The check-views file ``grindcell check-views`` writes (see :class:`CheckViewsRecord`)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    units: dict[str, str] = Field(default_factory=dict)
    path: str
    waypoints: PositiveInt
    registration: str
    calibration: str
    calibration_sha256: str
    T_E_W: Transform
    T_T_S: Transform
    per_strip: PositiveInt
    retract_mm: NonNegativeFloat
    views: list[_CheckViewRow] = Field(min_length=1)


@dataclass(frozen=True, eq=False)
class CheckViewsRecord:
    """Check views of a path and what they were planned for: the file ``grindcell check-views`` writes.

    Attributes
    ----------
    views : the K views: joint targets ``q`` (K, n) rad on the calibrated robot, the waypoint
        (K,) whose posture each takes, the retract (mm off the belt along its normal).
    strip : (K,) the strip of each view's waypoint.
    per_strip : views asked for per strip (a strip with few reachable waypoints may have fewer).
    path, waypoints : the path file, as given, and its number of waypoints.
    registration, calibration : the files of the clamping and the robot model, as given.
    calibration_sha256 : content digest of the calibration the targets were solved on.
    T_E_W : (4, 4) mm, the registered clamping the views were planned for.
    T_T_S : (4, 4) mm, the belt frame the views are backed off from.
    """

    views: CheckViews
    strip: np.ndarray
    per_strip: int
    path: str
    waypoints: int
    registration: str
    calibration: str
    calibration_sha256: str
    T_E_W: np.ndarray
    T_T_S: np.ndarray

    def to_json(self) -> dict[str, Any]:
        """The JSON object of the file (keys as the attributes; ``views`` one object per view)."""
        return {
            "units": {"length": "mm", "angle": "rad"},
            "path": self.path,
            "waypoints": self.waypoints,
            "registration": self.registration,
            "calibration": self.calibration,
            "calibration_sha256": self.calibration_sha256,
            "T_E_W": self.T_E_W.tolist(),
            "T_T_S": self.T_T_S.tolist(),
            "per_strip": self.per_strip,
            "retract_mm": self.views.retract,
            "views": [
                {"waypoint": int(i), "strip": int(s), "q_rad": q.tolist()}
                for i, s, q in zip(self.views.waypoint, self.strip, self.views.q, strict=True)
            ],
        }


def read_check_views(path: Path) -> CheckViewsRecord:
    """Load a check-views file; raises :class:`DocumentError` naming the file and the field.

    Besides the types: every view has as many joints as the first, and the waypoints are in path
    order (increasing) and within the path's ``waypoints``.
    """
    try:
        doc = _CheckViewsDocument.model_validate(read_json(path))
    except ValidationError as exc:
        raise DocumentError(path, describe_validation_error(exc)) from exc
    n = len(doc.views[0].q_rad)
    for k, row in enumerate(doc.views):
        if len(row.q_rad) != n:
            raise DocumentError(path, f"views[{k}].q_rad: {len(row.q_rad)} joints, views[0] has {n}")
        if row.waypoint >= doc.waypoints:
            raise DocumentError(
                path, f"views[{k}].waypoint: {row.waypoint}, beyond the path's {doc.waypoints} waypoints"
            )
        if k and row.waypoint <= doc.views[k - 1].waypoint:
            raise DocumentError(path, f"views[{k}].waypoint: {row.waypoint}, not after views[{k - 1}]'s")
    views = CheckViews(
        q=np.array([row.q_rad for row in doc.views], dtype=np.float64),
        waypoint=np.array([row.waypoint for row in doc.views], dtype=np.int64),
        retract=doc.retract_mm,
    )
    return CheckViewsRecord(
        views,
        np.array([row.strip for row in doc.views], dtype=np.int64),
        doc.per_strip,
        doc.path,
        doc.waypoints,
        doc.registration,
        doc.calibration,
        doc.calibration_sha256,
        np.asarray(doc.T_E_W, dtype=np.float64),
        np.asarray(doc.T_T_S, dtype=np.float64),
    )


def _belt_frame(belt: Path | None) -> np.ndarray:
    """``T_T_S`` (4, 4) mm of ``--belt``, or the simulated cell's."""
    return default_belt_frame() if belt is None else read_transform(belt, "T_T_S")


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
        merged = _registration(registration, calibration, sha256)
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
        record = CheckViewsRecord(
            views, strip, per_strip, str(path_file), len(grinding), str(registration), str(calibration),
            sha256, T_E_W, T_T_S,
        )  # fmt: skip
        steps(f"writing {output}")
        write_json(output, record.to_json())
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
    _emit(as_json, {**record.to_json(), "strips": len(strips), "file": str(output)}, lines)


def problem_lines(grinding: GrindingPath, plan: JointPath) -> list[str]:
    """The first :data:`SHOWN_PROBLEMS` problems of ``plan``, one a line, and how many more."""
    lines = [
        f"waypoint {p.index} (strip {int(grinding.strip[p.index])}): {p.kind}: {p.detail}"
        for p in plan.problems[:SHOWN_PROBLEMS]
    ]
    if len(plan.problems) > SHOWN_PROBLEMS:
        lines.append(f"… and {len(plan.problems) - SHOWN_PROBLEMS} more problems")
    return lines


def _views_for(
    views_file: Path,
    *,
    calibration: Path,
    sha256: str,
    n_joints: int,
    registration: Path,
    T_E_W: np.ndarray,
    path_file: Path,
    grinding: GrindingPath,
    belt: Path | None,
    T_T_S: np.ndarray,
) -> CheckViewsRecord:
    """The check views of ``views_file`` if they were planned for this path, clamping, calibration and belt.

    ``T_E_W`` (4, 4) mm is the registration's clamping, ``T_T_S`` (4, 4) mm the belt frame in use.
    Raises :class:`DocumentError` on ``views_file`` naming the field that does not match.
    """
    record = read_check_views(views_file)
    if record.calibration_sha256 != sha256:
        raise DocumentError(
            views_file,
            f"calibration_sha256: the views were solved on {record.calibration} "
            f"(sha256:{record.calibration_sha256[:12]}), not {calibration} (sha256:{sha256[:12]}); "
            "plan them again with this one",
        )
    if record.views.q.shape[1] != n_joints:
        raise DocumentError(
            views_file,
            f"views[0].q_rad: {record.views.q.shape[1]} joints; the robot of {calibration} has {n_joints}",
        )
    if not np.allclose(record.T_E_W, T_E_W, rtol=0.0, atol=1e-9):
        raise DocumentError(
            views_file,
            f"T_E_W: the views were planned for the clamping of {record.registration}, not the one of "
            f"{registration}; plan them again for this registration",
        )
    if record.waypoints != len(grinding):
        raise DocumentError(
            views_file,
            f"waypoints: {record.waypoints} (planned for {record.path}); {path_file} has {len(grinding)}",
        )
    strips = grinding.strip[record.views.waypoint]
    if np.any(strips != record.strip):
        k = int(np.flatnonzero(strips != record.strip)[0])
        raise DocumentError(
            views_file,
            f"views[{k}].strip: {int(record.strip[k])}, but waypoint {int(record.views.waypoint[k])} of "
            f"{path_file} is on strip {int(strips[k])}",
        )
    if not np.allclose(record.T_T_S, T_T_S, rtol=0.0, atol=1e-9):
        raise DocumentError(
            views_file,
            f"T_T_S: the views were backed off another belt than {belt or 'the simulated cell’s'}",
        )
    return record


def check_figures(checked: CheckedClamping) -> dict[str, Any]:
    """What the check views did, for the path's output: views, accepted, shifts (µm), rejections."""
    local = checked.local
    accepted = np.asarray(local.accepted, dtype=bool)
    shift_um = 1e3 * np.asarray(local.shift)
    return {
        "views": len(local),
        "accepted": int(accepted.sum()),
        "prior_sigma_mm": local.prior_sigma,
        "waypoints": [int(i) for i in checked.views.waypoint],
        "shift_um": [float(v) if a else None for v, a in zip(shift_um, accepted, strict=True)],
        "median_shift_um": float(np.median(shift_um[accepted])) if accepted.any() else None,
        "max_shift_um": float(shift_um[accepted].max()) if accepted.any() else None,
        "rejected": [m for m, a in zip(local.messages, accepted, strict=True) if not a],
    }


def check_lines(fig: dict[str, Any]) -> list[str]:
    """:func:`check_figures` for people: one line, and one per rejected view."""
    moved = (
        ""
        if fig["median_shift_um"] is None
        else f": clamping moved {fig['median_shift_um']:.1f} µm median, {fig['max_shift_um']:.1f} µm at most"
    )
    return [
        f"check views  {fig['accepted']} of {fig['views']} accepted (prior σ {fig['prior_sigma_mm']:g} mm)"
        + moved,
        *(f"rejected     {m}" for m in fig["rejected"]),
    ]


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
        given = {"--check-scan": check_scan, "--check-views": check_views, "--model": model}
        missing = [k for k, v in given.items() if v is None]
        if 0 < len(missing) < len(given):
            raise ValueError(
                f"--check-scan, --check-views and --model go together; missing {', '.join(missing)}"
            )
        if prior_sigma is not None and not prior_sigma > 0:
            raise ValueError(f"--prior-sigma: must be positive (mm), got {prior_sigma:g}")
        for key, value in (("--clearance", clearance), ("--air-speed", air_speed)):
            if not value > 0:
                raise ValueError(f"{key}: must be positive, got {value:g}")
        formats = list(dict.fromkeys([*(program or []), *(["rapid"] if rapid else [])]))
        unknown = [f for f in formats if f not in PROGRAM_FORMATS]
        if unknown:
            raise ValueError(f"--program: unknown format {unknown[0]!r}; use {', '.join(PROGRAM_FORMATS)}")
        steps = Steps(2 if missing else 4)
        lib, doc = load_result(calibration)
        sha256 = result_content_sha256(doc)
        merged = _registration(registration, calibration, sha256)
        T_E_W = np.asarray(merged.T_E_W, dtype=np.float64)
        grinding = read_path(path_file)
        T_T_S = None if belt is None else read_transform(belt, "T_T_S")
        checked, figures = None, None
        if check_scan is not None and check_views is not None and model is not None:
            record = _views_for(
                check_views, calibration=calibration, sha256=sha256, n_joints=lib.model.robot.n_joints,
                registration=registration, T_E_W=T_E_W, path_file=path_file, grinding=grinding,
                belt=belt, T_T_S=_belt_frame(belt),
            )  # fmt: skip
            data_scan, mesh = read_blade_scan(check_scan), read_mesh(model)
            if len(data_scan.q) != len(record.views):
                raise DocumentError(
                    check_scan,
                    f"q: {len(data_scan.q)} poses; {check_views} has {len(record.views)} check views",
                )
            steps(f"sampling {model} every {model_spacing:g} mm")
            reg_model = _registration_model(mesh, model_spacing)
            steps(f"refining the clamping at the {len(record.views)} check views of {check_scan}")
            with about_file(check_scan):
                checked = check_clampings(
                    reg_model, lib.model, record.views, data_scan.points_S, data_scan.pose_index,
                    data_scan.q, T_E_W,
                    prior_sigma=local_prior_sigma(merged.view_spread) if prior_sigma is None else prior_sigma,
                    settings=RegistrationSettings(inlier_distance=INLIER_DISTANCE),
                )  # fmt: skip
            figures = check_figures(checked)
            if not figures["accepted"]:
                for line in check_lines(figures):
                    note(line)
                note("no check view accepted: plan without --check-scan, or scan at the check views again")
                raise typer.Exit(EXIT_NEGATIVE)
        steps(f"planning {len(grinding)} waypoints of {path_file} on {calibration}")
        plan = plan_blade_path(lib.model, lib.prior, grinding, T_E_W, T_T_S, checked)
        files = [out_dir / "joints.json", out_dir / "joints.csv"]
        robot_program = None
        if formats and plan.feasible:
            stored = doc.cell_id is not None and doc.version is not None
            header = (
                ("calibration", f"{doc.cell_id}/v{doc.version}" if stored else str(calibration)),
                ("calibration sha256", sha256),
                ("registration", str(registration)),
                ("path", str(path_file)),
            )
            try:
                robot_program = blade_program(
                    lib.model, lib.prior, grinding, plan, T_E_W, T_T_S,
                    clearance=clearance, air_speed=air_speed, header=header,
                )  # fmt: skip
            except ValueError as exc:  # the path is feasible: what is left is the clearance's reach
                note(f"no robot program written: {exc}")
                raise typer.Exit(EXIT_NEGATIVE) from exc
        steps(f"writing {out_dir}")
        for file in files:
            write_joint_path(file, grinding, plan)
        if robot_program is not None:
            for fmt in formats:
                files += write_program(out_dir, robot_program, fmt, rapid_mode=rapid_mode)
    kinds = Counter(p.kind for p in plan.problems)
    verdict = "feasible" if plan.feasible else ", ".join(f"{n} {k}" for k, n in kinds.items())
    ok = np.asarray(plan.ok, dtype=bool)
    residual = float(plan.position_error[ok].max()) if ok.any() else None
    data: dict[str, Any] = {
        "waypoints": len(grinding),
        "strips": len(np.unique(grinding.strip)),
        "branch": plan.branch,
        "feasible": plan.feasible,
        "executable": int(ok.sum()),
        "max_position_error_mm": residual,
        "problems": [{"index": p.index, "kind": p.kind, "detail": p.detail} for p in plan.problems],
        "files": [str(f) for f in files],
    }
    if figures is not None:
        data["check_views"] = {**figures, "file": str(check_views), "scan": str(check_scan)}
    lines = [
        f"path         {len(grinding)} waypoints, arm branch {plan.branch}: {verdict}",
        f"executable   {int(ok.sum())} of {len(grinding)} waypoints"
        + ("" if residual is None else f", IK residual {mm(residual)} mm at most on the calibrated model"),
        *([] if figures is None else check_lines(figures)),
        *(f"wrote {f}" for f in files),
    ]
    _emit(as_json, data, lines)
    if not plan.feasible:
        for line in problem_lines(grinding, plan):
            note(line)
        if formats:
            names = ", ".join(str(f) for fmt in formats for f in program_files(out_dir, fmt))
            note(f"no robot program written ({names}): the path is not feasible")
        raise typer.Exit(EXIT_NEGATIVE)
