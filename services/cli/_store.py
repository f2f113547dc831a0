"""``grindcell store …``: the calibration lifecycle — add, list, activate, show active, compare.

The store lives in a data directory (``--store DIR``, else ``$GRINDCELL_DATA_DIR``, else
``./grindcell-data``). Stored calibrations are immutable and numbered per cell; one is active.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from schemas.calibration import CalibrationResultDocument
from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import CellOpt, JsonOpt, ResultArg, StoreOpt
from services.cli._report import FIGURE_HEADERS, figure_cells, format_table, mm, note
from services.io import (
    comparison_report,
    document_data,
    load_document,
    result_from_document,
)
from services.store import CalibrationStore, HistoryEntry, StoredCalibration, data_dir
from services.workflows import compare_results

store_app = typer.Typer(
    name="store",
    help="The calibration lifecycle store: immutable versions per cell, one active.",
    no_args_is_help=True,
)

VersionArg = Annotated[int, typer.Argument(min=1, help="Calibration version within the cell.")]


def _store(path: Path | None) -> CalibrationStore:
    return CalibrationStore(data_dir(path))


def _stored_json(s: StoredCalibration) -> dict[str, Any]:
    """A stored calibration as ``--json`` data: cell, version, digest, file."""
    return {"cell_id": s.cell_id, "version": s.version, "sha256": s.sha256, "file": str(s.path)}


@store_app.command("add")
def add_command(
    result: ResultArg, cell: CellOpt = None, store: StoreOpt = None, as_json: JsonOpt = False
) -> None:
    """Store a result as the cell's next version (validated first; an identical one is kept once)."""
    with exit_on_bad_input():
        doc = load_document(result, CalibrationResultDocument)
        added = _store(store).add(doc, cell)
    s = added.stored
    if not added.created:
        note(f"{result} is already stored as cell {s.cell_id} version {s.version}; nothing written")
    if as_json:
        typer.echo(json.dumps({"result": str(result), **_stored_json(s), "created": added.created}, indent=2))
    elif added.created:
        typer.echo(f"stored {result} as cell {s.cell_id} version {s.version} ({s.sha256[:12]})")
        typer.echo(f"wrote {s.path}")
    else:
        typer.echo(f"cell {s.cell_id} version {s.version} ({s.sha256[:12]}) {s.path}")


def _verdict(entry: HistoryEntry) -> str:
    if entry.stored is None:
        return "DAMAGED"
    accepted = entry.stored.accepted
    return "-" if accepted is None else ("go" if accepted else "no-go")


def _history_row(entry: HistoryEntry, active: int | None) -> list[str]:
    mark = "*" if entry.version == active else ""
    if entry.stored is None:
        return [f"{entry.version}{mark}", "", "", "", "", _verdict(entry), entry.path.name]
    doc = entry.stored.document
    held = doc.holdout
    figure = held.holdout if held is not None and held.holdout is not None else None
    figure = figure or (held.kfold if held is not None else None)
    return [
        f"{entry.version}{mark}",
        doc.created.strftime("%Y-%m-%d %H:%M"),
        doc.method,
        mm(doc.residual_rms),
        "-" if figure is None else mm(figure.rms),
        _verdict(entry),
        entry.stored.sha256[:12],
    ]


@store_app.command("list")
def list_command(cell: CellOpt = None, store: StoreOpt = None, as_json: JsonOpt = False) -> None:
    """The cell's calibrations by version (* marks the active one), and its activations."""
    with exit_on_bad_input():
        st = _store(store)
        cell_id = st.resolve_cell(cell)
        history = st.history(cell_id)
        activations = st.activations(cell_id)
        current = st.active(cell_id)
    active = None if current is None else current.version
    if as_json:
        out = {
            "cell_id": cell_id,
            "active": active,
            "calibrations": [
                {
                    "version": e.version,
                    "file": str(e.path),
                    "sha256": None if e.stored is None else e.stored.sha256,
                    "accepted": None if e.stored is None else e.stored.accepted,
                    "problem": e.problem,
                }
                for e in history
            ],
            "activations": [document_data(a) for a in activations],
        }
        typer.echo(json.dumps(out, indent=2))
        return
    headers = ["version", "created (UTC)", "method", "fit RMS mm", "held-out RMS mm", "verdict", "sha"]
    typer.echo(f"cell {cell_id}")
    typer.echo(format_table(headers, [_history_row(e, active) for e in history]))
    for e in history:
        if e.problem is not None:
            note(f"warning: version {e.version}: {e.path}: {e.problem}")
    for a in activations:
        forced = " (forced)" if a.forced else ""
        typer.echo(f"activated    version {a.version}{forced} at {a.activated.isoformat()}")


@store_app.command("activate")
def activate_command(
    version: VersionArg,
    cell: CellOpt = None,
    force: Annotated[
        bool, typer.Option("--force", help="Activate without an accepted verdict (recorded).")
    ] = False,
    store: StoreOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Make a stored version the cell's active calibration (it needs an accepted verdict).

    --json prints the activation (grindcell.activation/1) and whether it changed anything.
    """
    with exit_on_bad_input():
        st = _store(store)
        cell_id = st.resolve_cell(cell)
        done = st.activate(cell_id, version, force=force)
    a = done.activation
    if not done.changed:
        note(f"cell {cell_id} version {version} is already active; nothing written")
    elif a.forced:
        note(f"warning: version {version} activated by --force without an accepted verdict (recorded)")
    if as_json:
        typer.echo(json.dumps({"activation": document_data(a), "changed": done.changed}, indent=2))
        return
    typer.echo(f"active       cell {cell_id} version {a.version} (previously {a.previous_version or 'none'})")


@store_app.command("active")
def active_command(
    cell: CellOpt = None,
    store: StoreOpt = None,
    path_only: Annotated[bool, typer.Option("--path", help="Print only the file's path.")] = False,
    as_json: JsonOpt = False,
) -> None:
    """The cell's active calibration. Exit code 1 if none is active.

    --json prints it (cell, version, digest, file) with its activation (grindcell.activation/1).
    """
    with exit_on_bad_input():
        st = _store(store)
        cell_id = st.resolve_cell(cell)
        stored = st.active_calibration(cell_id)
        activation = st.active(cell_id)
    if stored is None or activation is None:
        note(f"cell {cell_id} has no active calibration (grindcell store activate VERSION)")
        raise typer.Exit(EXIT_NEGATIVE)
    if path_only:
        typer.echo(str(stored.path))
        return
    if as_json:
        typer.echo(json.dumps({**_stored_json(stored), "activation": document_data(activation)}, indent=2))
        return
    forced = ", forced" if activation.forced else ""
    typer.echo(f"cell {cell_id} version {stored.version} ({stored.sha256[:12]}{forced})")
    typer.echo(f"activated    {activation.activated.isoformat()}")
    typer.echo(f"file         {stored.path}")


def _z(z: float | None) -> str:
    return "-" if z is None else f"{z:+.2f}"


@store_app.command("compare")
def compare_command(
    v1: VersionArg,
    v2: VersionArg,
    cell: CellOpt = None,
    poses: Annotated[int, typer.Option("--poses", min=1, help="Workspace poses.")] = 200,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the workspace poses.")] = 0,
    store: StoreOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Version V2 against V1: parameter deltas with their σ, prediction differences.

    The workspace: physical poses of V1's prior, the sphere inside the default measurement volume.
    """
    with exit_on_bad_input():
        st = _store(store)
        cell_id = st.resolve_cell(cell)
        a, b = st.load(cell_id, v1), st.load(cell_id, v2)
        ra, rb = result_from_document(a.document)[0], result_from_document(b.document)[0]
        cmp, workspace = compare_results(ra, rb, poses=poses, seed=seed)
        report = comparison_report(cmp, a.ref, b.ref, workspace)
    if as_json:
        typer.echo(json.dumps(document_data(report), indent=2))
        return
    shown = [p for p in report.parameters if p.sigma is not None or p.delta != 0.0]
    shown.sort(key=lambda p: math.inf if p.z is None else -abs(p.z))  # largest |z| first
    rows = [[p.name, f"{p.delta:+.3e}", "-" if p.sigma is None else f"{p.sigma:.2e}", _z(p.z)] for p in shown]
    typer.echo(f"cell {cell_id}: version {v2} against version {v1}")
    typer.echo(format_table(["parameter", "delta", "σ", "z"], rows))
    beyond = [p.name for p in report.parameters if p.z is not None and abs(p.z) > 3]
    typer.echo(f"beyond 3σ    {', '.join(beyond) or 'none'}")
    typer.echo("")
    typer.echo(f"predicted centre differences over {workspace}:")
    typer.echo(format_table(["", *FIGURE_HEADERS], [["V2 − V1", *figure_cells(cmp.predictions)]]))
