"""``grindcell cell``: run a cell's processes locally, list the live ones, submit a calibration."""

from __future__ import annotations

import logging
from typing import Annotated

import typer

from schemas.jobs import ProgressEvent, StartCalibration
from schemas.topics import Topics
from services.bus import BusError, BusSettings, bus_session, configure_logging, live_services
from services.cell.client import JobFollower, submit
from services.cell.launcher import Launcher, endpoints

cell_app = typer.Typer(help="Run the cell's processes on the bus (peers on loopback).", no_args_is_help=True)

CellOpt = Annotated[str, typer.Option("--cell", help="Cell id (the key prefix cell/<id>/).")]
PortOpt = Annotated[int, typer.Option("--base-port", help="First of the services' loopback ports.")]


def _client(cell: str, base_port: int) -> BusSettings:
    return BusSettings(cell_id=cell, connect=tuple(endpoints(base_port)))


@cell_app.command("up")
def up(cell: CellOpt = "cell1", base_port: PortOpt = 7460) -> None:
    """Start robot adapter, scanner adapter and solver; restart crashed ones; stop on Ctrl-C/SIGTERM."""
    configure_logging("INFO")
    Launcher(cell, base_port).run()


@cell_app.command("status")
def status(cell: CellOpt = "cell1", base_port: PortOpt = 7460) -> None:
    """List the services whose liveliness tokens are alive (exit 1 if none)."""
    with bus_session(_client(cell, base_port)) as session:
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
) -> None:
    """Submit a planned calibration job, print its progress (stderr) and result (stdout, JSON)."""
    logging.basicConfig(level="WARNING")
    job = StartCalibration(job_id=job_id, plan=poses, seed=seed, pitch_scale=pitch_scale)
    with bus_session(_client(cell, base_port)) as session:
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
