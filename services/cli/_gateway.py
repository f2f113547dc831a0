"""``grindcell report`` (HTML report), ``grindcell gateway`` (the REST API), ``grindcell cell-demo``.

``cell-demo`` exits 1 with one line if a process of the cell does not come up (named, with its log
under ``<output>/logs/``) or a job stops making progress; never a traceback.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Annotated

import typer

from services.cli._failures import EXIT_NEGATIVE, exit_on_bad_input
from services.cli._options import ResultArg
from services.cli._report import note
from services.cli._scans import load_measured
from services.io import load_result, write_text
from services.report import print_pdf, render_report
from services.workflows.archived import ArchivedScans, repeatability_of
from services.workflows.report_figures import MeasuredPoses, report_figures


def _measured(path: Path, repeatability: float) -> MeasuredPoses | ArchivedScans:
    """A dataset file as its raw scans, fitted and judged, or as the centres it gives."""
    measured = load_measured(path, repeatability)
    if measured.scans is not None and measured.fitted is not None:
        return ArchivedScans(measured.scans, measured.fitted)
    data, obs = measured.data, measured.data.observations
    return MeasuredPoses(obs.q, obs.centres_S, data.metadata, data.sphere_diameter)


def report_command(
    result: ResultArg,
    output: Annotated[Path, typer.Option("-o", "--output", help="The HTML file to write.")],
    dataset: Annotated[
        Path | None,
        typer.Option(
            "--dataset",
            help="The dataset it was fitted to (raw scans: adds the paper's metrics and Fig. 3(b); "
            "centres or scans: before/after on the same poses).",
        ),
    ] = None,
    holdout: Annotated[
        Path | None,
        typer.Option("--holdout", help="A held-out dataset (centres or scans): before/after on it."),
    ] = None,
    pdf: Annotated[
        Path | None, typer.Option("--pdf", help="Also print the report to this PDF (headless Chromium, A4).")
    ] = None,
    operator: Annotated[str | None, typer.Option("--operator", help="Who ran the calibration.")] = None,
    scanner: Annotated[str | None, typer.Option("--scanner", help="Scanner model and serial.")] = None,
    sphere_serial: Annotated[
        str | None, typer.Option("--sphere-serial", help="Calibration sphere serial.")
    ] = None,
    sphere_diameter: Annotated[
        float | None, typer.Option("--sphere-diameter", help="The sphere's certified diameter, mm.")
    ] = None,
    temperature: Annotated[float | None, typer.Option("--temperature", help="Cell temperature, °C.")] = None,
) -> None:
    """Write the calibration report of RESULT: one self-contained HTML page that prints on A4, and
    with --pdf the PDF of it.

    The page holds inline SVG plots. Traceability fields not given as options are taken
    from the dataset's metadata (operator, scanner, scanner_serial, sphere_serial,
    sphere_certified_diameter_mm, temperature_c). Exit code 2: a bad file, or no Chromium for --pdf."""
    with exit_on_bad_input():
        _, doc = load_result(result)
        fitting = None if dataset is None else _measured(dataset, repeatability_of(doc))
        held = None if holdout is None else _measured(holdout, repeatability_of(doc))
        figures = report_figures(
            doc,
            fitting if isinstance(fitting, ArchivedScans) else None,
            fitting if isinstance(fitting, MeasuredPoses) else None,
            MeasuredPoses.of_scans(held) if isinstance(held, ArchivedScans) else held,
        )
        info = {
            "operator": operator,
            "scanner": scanner,
            "sphere_serial": sphere_serial,
            "sphere_certified_diameter_mm": sphere_diameter,
            "temperature_c": temperature,
        }
        page = render_report(
            doc, figures, title=f"Calibration report: {result.name}",
            info={k: v for k, v in info.items() if v is not None},
        )  # fmt: skip
        if pdf is not None:
            with tempfile.TemporaryDirectory(prefix="grindcell-report-") as tmp:
                staged = Path(tmp) / "report.html"
                staged.write_text(page, encoding="utf-8")
                try:
                    print_pdf(staged, pdf)
                except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:
                    raise ValueError(str(exc)) from exc
        write_text(output, page)
    note(f"wrote {output}" + ("" if pdf is None else f", {pdf}"))


def gateway_command(
    check_config: Annotated[
        bool, typer.Option("--check-config", help="Print the effective settings (no secrets) and exit.")
    ] = False,
) -> None:
    """Serve the MES gateway (settings from GRINDCELL_* environment variables, e.g.
    GRINDCELL_GATEWAY_PORT, GRINDCELL_GATEWAY_DATA_DIR, GRINDCELL_GATEWAY_DATABASE_URL).

    This process becomes ``python -m services.gateway`` (SIGTERM stops the server); with
    --check-config it exits 0, or 2 naming each bad variable."""
    argv = [sys.executable, "-m", "services.gateway", *(["--check-config"] if check_config else [])]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, argv)


def cell_demo_command(
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder of the report and RAPID.")] = Path(
        "out/cell-demo"
    ),
    poses: Annotated[int, typer.Option("--poses", min=20, max=200, help="Planned calibration poses.")] = 24,
    robot: Annotated[
        str,
        typer.Option(
            "--robot",
            help="simulated, or emulated-rws1 / emulated-rws2: the simulated robot behind an emulated "
            "ABB controller over Robot Web Services 1.0 / 2.0.",
        ),
    ] = "simulated",
) -> None:
    """The whole simulated cell as an MES drives it: start every process and the gateway, run a
    calibration job and a blade registration through REST, print the figures, stop everything."""
    from services.cell.demo import run_demo
    from services.cell.readiness import StartupError
    from services.cell.rws_emulator import EmulatorError

    try:
        run_demo(output, typer.echo, poses, robot)
    except (StartupError, TimeoutError, ValueError, EmulatorError) as exc:
        typer.echo(f"grindcell: cell-demo: {exc}", err=True)
        raise typer.Exit(EXIT_NEGATIVE) from exc
