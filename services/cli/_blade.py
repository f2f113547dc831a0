"""``grindcell blade`` and ``scan-blade``: a parametric blade and its grinding path, and a simulated
scan of it clamped on the flange (the blade half of the cell from files; ``register`` is in
:mod:`services.cli._blade_register`, ``check-views`` and ``path`` in :mod:`services.cli._blade_path`).

Each command is options (:mod:`services.cli._blade_options`) → a workflow
(:mod:`services.workflows.blade`, the one the path transformer on the bus calls;
:mod:`services.workflows.blade_simulation` for simulated scans) → rendering
(:mod:`services.cli._blade_render`); files are read and written by :mod:`services.io.blade_files`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from libcal.blade import raster_path
from libcal.simulation import clamping_error
from schemas.truth import BladeClampingTruth
from services.cli._blade_options import (
    KindOpt,
    MeshFormat,
    NChordOpt,
    NSpanOpt,
)
from services.cli._blade_render import (
    emit,
)
from services.cli._failures import exit_on_bad_input
from services.cli._options import JsonOpt
from services.cli._report import Steps
from services.io import about_file
from services.io.blade_files import (
    check_views_of,
    clamping_truth_path,
    read_check_views,
    read_clamping_truth,
    read_mesh,
    write_blade_scan,
    write_clamping_truth,
    write_mesh,
    write_path,
)
from services.workflows.blade import (
    BLADE_KINDS,
    kind_blade,
)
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
            help="True clamping to scan: the <stem>.clamping.json (grindcell.blade-clamping-truth/1) "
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
        T_true = None if clamping is None else np.asarray(read_clamping_truth(clamping).T_E_W_true)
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
        scan, truth = simulated.scan, clamping_truth_path(output)
        steps(f"writing {output}")
        write_blade_scan(output, scan.points_S, scan.pose_index, scan.q)
        offset, angle = clamping_error(simulated.T_E_W_nominal, simulated.T_E_W)
        write_clamping_truth(
            truth,
            BladeClampingTruth(
                blade=spec.name,
                seed=seed,
                T_E_W_true=simulated.T_E_W.tolist(),
                T_E_W_nominal=simulated.T_E_W_nominal.tolist(),
                check_views=None if at is None else str(at),
            ),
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
