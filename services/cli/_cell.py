"""``grindcell cell``: run a cell's processes locally, list the live ones, submit a calibration,
request a blade registration and path transform."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Annotated, Literal

import typer

from schemas.calibration import CalibrationResultDocument
from schemas.jobs import ProgressEvent, StartCalibration
from schemas.path_transform import (
    ActiveCalibration,
    CarriedCalibration,
    PathTransformReply,
    PathTransformRequest,
    RasterPath,
    ScanNow,
)
from schemas.topics import Topics
from services.bus import BusError, BusSettings, bus_session, configure_logging, live_services
from services.cell.client import JobFollower, submit, transform
from services.cell.credentials import CellCredentials, default_folder
from services.cell.launcher import Launcher, client_settings
from services.cell.scanner_url import scanner_env
from services.io import DocumentError, load_document

cell_app = typer.Typer(
    help="Run the cell's processes on loopback behind an authenticating router with access control.",
    no_args_is_help=True,
)

CellOpt = Annotated[str, typer.Option("--cell", help="Cell id (the key prefix cell/<id>/).")]
PortOpt = Annotated[
    int, typer.Option("--base-port", help="The router's loopback port (dev peer mode: the first service's).")
]
SecretsOpt = Annotated[
    Path | None,
    typer.Option(
        "--secrets",
        help="Folder of the cell's generated bus passwords [default: $XDG_STATE_HOME/grindcell/<cell>/bus].",
    ),
]
DevOpt = Annotated[
    bool,
    typer.Option(
        "--dev-peer-mode",
        help="DEVELOPMENT ONLY: unauthenticated Zenoh peers, no router, no access control. Gives up "
        "every bus check: any process on this host can move the robot, answer for a service and "
        "publish job events (the gateway still refuses events not signed for a job it dispatched).",
    ),
]


def _client(cell: str, base_port: int, secrets: Path | None, dev: bool) -> BusSettings:
    """The operator's session: authenticated against the cell's router, or a dev peer."""
    creds = None if dev else CellCredentials(secrets or default_folder(cell))
    if creds is not None and not creds.users_file.is_file():
        typer.echo(
            f"error: no bus credentials in {creds.folder}: is the cell up (grindcell cell up)?", err=True
        )
        raise typer.Exit(2)
    return client_settings(cell, base_port, "operator", creds)


RobotOpt = Annotated[
    str,
    typer.Option(
        "--robot",
        help="simulated, or an ABB controller abb-rws1://HOST:PORT (RobotWare 6, HTTP) or "
        "abb-rws2://HOST:PORT (RobotWare 7, HTTPS; GRINDCELL_ROBOT_RWS_CA); user and password from "
        "GRINDCELL_ROBOT_RWS_USER / _PASSWORD (docs/abb.md).",
    ),
]
ScannerOpt = Annotated[
    str | None,
    typer.Option(
        "--scanner",
        help="The scanner adapter: simulated://, replay:///FOLDER, export-folder:///FOLDER?timeout_s=2, "
        "profiles://HOST:PORT?latency_ms=…&sweep_s=… (see services/cell/scanner_url.py).",
    ),
]


def _robot_env(robot: str) -> dict[str, str]:
    """The robot adapter's ``GRINDCELL_ROBOT_URL``; ValueError for a URL that names no controller."""
    if robot != "simulated":
        from services.robot_adapter.abb.rws_connect import parse_robot_url

        parse_robot_url(robot)
    return {"GRINDCELL_ROBOT_URL": robot}


def _egm_env(env: dict[str, str]) -> dict[str, str]:
    """With the simulated robot and the profiles scanner, the robot adapter streams its motion as
    EGM to the scanner's receiver (a controller streams its own: docs/abb.md)."""
    if env.get("GRINDCELL_ROBOT_URL") != "simulated" or env.get("GRINDCELL_SCANNER_MODE") != "profiles":
        return {}
    host = env["GRINDCELL_SCANNER_EGM_HOST"]
    host = "127.0.0.1" if host == "0.0.0.0" else host  # the receiver binds all; send to loopback
    return {"GRINDCELL_ROBOT_EGM_TARGET": f"{host}:{env['GRINDCELL_SCANNER_EGM_PORT']}"}


@cell_app.command("up")
def up(
    cell: CellOpt = "cell1",
    base_port: PortOpt = 7460,
    robot: RobotOpt = "simulated",
    scanner: ScannerOpt = None,
    secrets: SecretsOpt = None,
    dev_peer_mode: DevOpt = False,
) -> None:
    """Start the router, adapters, solver and path transformer; restart crashed ones; stop on
    Ctrl-C/SIGTERM. The bus passwords are generated into --secrets (kept if there)."""
    try:
        env = _robot_env(robot)
    except ValueError as exc:
        typer.echo(f"error: --robot: {exc}", err=True)
        raise typer.Exit(2) from None
    try:
        env |= {} if scanner is None else scanner_env(scanner)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    env |= _egm_env(env)
    configure_logging("INFO")
    if dev_peer_mode:
        logging.getLogger(__name__).warning("development peer mode: no authentication, no access control")
    Launcher(cell, base_port, extra_env=env, secure=not dev_peer_mode, credentials=secrets).run()


@cell_app.command("status")
def status(
    cell: CellOpt = "cell1",
    base_port: PortOpt = 7460,
    secrets: SecretsOpt = None,
    dev_peer_mode: DevOpt = False,
) -> None:
    """List the services whose liveliness tokens are alive (exit 1 if none)."""
    with bus_session(_client(cell, base_port, secrets, dev_peer_mode)) as session:
        names = live_services(session, Topics(cell), timeout_s=1.5)
    for name in names:
        typer.echo(name)
    if not names:
        typer.echo(f"no live services in cell {cell}", err=True)
        raise typer.Exit(1)


def _show(event: ProgressEvent) -> None:
    where = f" pose {event.pose_index + 1}/{event.n_poses}" if event.pose_index is not None else ""
    centre = f" centre_S={tuple(round(c, 3) for c in event.centre_S)}" if event.centre_S else ""
    typer.echo(f"{event.state}{where}{centre} {event.message}".rstrip(), err=True)


@cell_app.command("calibrate")
def calibrate(
    job_id: Annotated[str, typer.Option("--job", help="Job id.")] = "job1",
    poses: Annotated[int, typer.Option("--poses", help="Plan this many poses.")] = 20,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    pitch_scale: Annotated[float, typer.Option("--pitch-scale", help="Simulated scans: coarser > 1.")] = 2.0,
    timeout_s: Annotated[float, typer.Option("--timeout", help="Longest silence of the job, s.")] = 120.0,
    cell: CellOpt = "cell1",
    base_port: PortOpt = 7460,
    secrets: SecretsOpt = None,
    dev_peer_mode: DevOpt = False,
) -> None:
    """Submit a planned calibration job, print its progress (stderr) and result (stdout, JSON)."""
    logging.basicConfig(level="WARNING")
    job = StartCalibration(job_id=job_id, plan=poses, seed=seed, pitch_scale=pitch_scale)
    with bus_session(_client(cell, base_port, secrets, dev_peer_mode)) as session:
        follower = JobFollower(session, Topics(cell))
        try:
            submit(session, Topics(cell), job)
            result = follower.wait(job_id, timeout_s, _show)
        except BusError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        finally:
            follower.close()
    typer.echo(result.model_dump_json(indent=2))
    if result.state != "succeeded":
        typer.echo(f"job {job_id} {result.state}: {result.error}", err=True)
        raise typer.Exit(1)


def _figures(reply: PathTransformReply) -> list[str]:
    r = reply.registration
    rmse = "n/a" if r.inlier_rmse is None else f"{1e3 * r.inlier_rmse:.1f} µm"
    lines = [
        f"calibration: {reply.calibration}",
        f"scan: {reply.scan.n_points} points at {reply.scan.n_poses} poses ({reply.scan.source})"
        + (f", archived {reply.scan.archive}" if reply.scan.archive else ""),
        f"registration: fitness {r.fitness:.3f}, inlier RMSE {rmse}, overlap {r.overlap:.3f}, "
        f"condition {r.condition_number if r.condition_number is None else f'{r.condition_number:.3g}'}",
        "T_E_W: " + "; ".join(" ".join(f"{v:.4f}" for v in row) for row in r.T_E_W),
    ]
    c = reply.check_views
    if c is not None:
        moved = ""
        if c.shift_median is not None:
            top = 1e3 * (c.shift_max or 0.0)
            moved = f", clamping refined by {1e3 * c.shift_median:.0f} µm median, {top:.0f} µm at most"
        lines.append(f"check views: {c.n_accepted} of {c.n_views} accepted ({c.per_strip} per strip){moved}")
        lines += [f"  {m}" for m in c.messages]
    if reply.state == "transformed":
        lines.append(
            f"path: {reply.n_waypoints} waypoints, branch {reply.branch}, "
            f"{'feasible' if reply.feasible else f'{len(reply.problems)} problems'}"
        )
        lines += [f"  waypoint {p.index}: {p.kind}: {p.detail}" for p in reply.problems[:20]]
    return lines


@cell_app.command("transform")
def transform_cmd(
    blade: Annotated[
        str, typer.Option("--blade", help="Built-in blade model to register against.")
    ] = "nuclear-900",
    calibration: Annotated[
        Path | None,
        typer.Option("--calibration", help="A calibration result file; default: the cell's active one."),
    ] = None,
    views: Annotated[int, typer.Option("--views", help="Scan views per blade side.")] = 2,
    check_views: Annotated[
        int,
        typer.Option(
            "--check-views",
            min=0,
            help="Check views per strip next to the belt (0: the merged registration).",
        ),
    ] = 0,
    check_retract: Annotated[
        float, typer.Option("--check-retract", min=0.0, help="Check views: backed off the belt by this, mm.")
    ] = 50.0,
    strips: Annotated[int, typer.Option("--strips", help="Raster strips per blade side.")] = 8,
    spacing: Annotated[float, typer.Option("--spacing", help="Waypoint spacing, mm.")] = 2.0,
    feed: Annotated[float, typer.Option("--feed", help="Contact feed, mm/s.")] = 20.0,
    mode: Annotated[
        str, typer.Option("--mode", help="RAPID: 'joints' (MoveAbsJ) or 'robtargets' (MoveL).")
    ] = "joints",
    rapid: Annotated[Path, typer.Option("--rapid", help="Where to write the RAPID module.")] = Path(
        "GrindPath.mod"
    ),
    csv_out: Annotated[Path | None, typer.Option("--csv", help="Also write the waypoints as CSV.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Also write the waypoints as JSON.")] = None,
    request_id: Annotated[str, typer.Option("--request", help="Request id.")] = "transform1",
    timeout_s: Annotated[float, typer.Option("--timeout", help="Longest wait for the reply, s.")] = 300.0,
    cell: CellOpt = "cell1",
    base_port: PortOpt = 7460,
    secrets: SecretsOpt = None,
    dev_peer_mode: DevOpt = False,
) -> None:
    """Scan the blade the robot holds, register it, transform the raster path; print the figures and
    write the RAPID module (exit 1 if the registration was refused, 2 on a bus or input error)."""
    logging.basicConfig(level="WARNING")
    try:
        source = (
            ActiveCalibration()
            if calibration is None
            else CarriedCalibration(document=load_document(calibration, CalibrationResultDocument))
        )
        message = PathTransformRequest(
            request_id=request_id,
            blade=blade,
            scan=ScanNow(
                views_per_side=views, check_views_per_strip=check_views, check_retract=check_retract
            ),
            path=RasterPath(strips_per_side=strips, spacing=spacing, feed=feed),
            calibration=source,
            rapid_mode=_rapid_mode(mode),
        )
    except (DocumentError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    with bus_session(_client(cell, base_port, secrets, dev_peer_mode)) as session:
        try:
            reply = transform(session, Topics(cell), message, timeout_s).message
        except BusError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
    for line in _figures(reply):
        typer.echo(line)
    if reply.state == "refused" or reply.outputs is None:
        typer.echo(f"registration refused: {reply.refusal}", err=True)
        raise typer.Exit(1)
    if reply.outputs.rapid is None:
        typer.echo("no RAPID module: the path is not feasible", err=True)
        raise typer.Exit(1)
    rapid.write_text(reply.outputs.rapid, encoding="utf-8")
    typer.echo(f"wrote {rapid}")
    if csv_out is not None:
        csv_out.write_text(reply.outputs.csv, encoding="utf-8")
        typer.echo(f"wrote {csv_out}")
    if json_out is not None:
        json_out.write_text(json.dumps(reply.outputs.json_data, indent=1) + "\n", encoding="utf-8")
        typer.echo(f"wrote {json_out}")


def _rapid_mode(mode: str) -> Literal["joints", "robtargets"]:
    if mode not in ("joints", "robtargets"):
        raise ValueError(f"--mode: expected 'joints' or 'robtargets', got {mode!r}")
    return "joints" if mode == "joints" else "robtargets"
