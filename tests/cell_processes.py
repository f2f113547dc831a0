"""A real cell and gateway on loopback for the integration and attack tests: a fresh port block and
data folders per test, the default secure bus (router, access control, a password per identity) or
the development peer mode, a client session beside them. Readiness is waited on (liveliness
tokens, ``/readyz``), never slept for."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zenoh

from libcal import MeasurementVolume
from libcal.planning import physical_poses
from libcal.simulation import paper_cell
from schemas.topics import Topics
from services.bus import bus_session, live_services
from services.cell.gateway_process import GatewayProcess
from services.cell.launcher import DEFAULT_SERVICES, Launcher
from services.cell.mes_client import MesClient
from services.cell.ports import free_base_port
from services.cell.readiness import startup_budget_s, wait_ready

#: The cell id of the integration cell.
CELL = "it"
#: Coarse blades (sections along the span, points per side) and CAD sampling (mm) keep a
#: registration under a second.
BLADE_MESH = (60, 40)
MODEL_SPACING = 1.5
ADMIN = "gck_integration-admin-0123456789"


def joint_targets(n: int, seed: int) -> tuple[tuple[float, ...], ...]:
    """``n`` joint targets (rad) that show the sphere to the scanner in the seed paper's cell."""
    _, nominal = paper_cell()
    q = physical_poses(nominal, MeasurementVolume(), n, np.random.default_rng(seed))
    return tuple(tuple(float(x) for x in row) for row in q)


@dataclass
class Cell:
    launcher: Launcher
    session: zenoh.Session
    topics: Topics
    archive: Path
    store: Path
    base_port: int

    def wait_alive(self, services: tuple[str, ...] = DEFAULT_SERVICES) -> None:
        """Until ``services`` hold liveliness tokens, under a deadline that grows with the load;
        a process that exits or never comes up is named (with its log)."""
        children = [c for c in self.launcher.children() if c.name in services]
        budget = startup_budget_s(len(children))
        wait_ready(children, lambda: live_services(self.session, self.topics, 0.5), budget, "alive")

    @property
    def secure(self) -> bool:
        """Is this the secure cell (router, access control), not the development peer mode?"""
        return self.launcher.credentials is not None

    @contextmanager
    def open_as(self, identity: str | None) -> Iterator[zenoh.Session]:
        """A session of this process as ``identity`` (None: anonymous, as any local process)."""
        if identity is None:
            settings = self.launcher.client_settings("operator", lease_ms=1000).model_copy(
                update={"username": None, "password": None}
            )
        else:
            settings = self.launcher.client_settings(identity, lease_ms=1000)
        with bus_session(settings) as session:
            yield session


@contextmanager
def running_cell(tmp_path: Path, secure: bool = True, *, wait_alive: bool = True) -> Iterator[Cell]:
    """Start the cell's processes (and, secure, its router); yield once every service is alive
    (``wait_alive``; else at once, the router listening, for the caller to start more beside)."""
    base = free_base_port()
    env = {
        "GRINDCELL_LEASE_MS": "1000",
        "GRINDCELL_ROBOT_TIME_SCALE": "0.05",
        "GRINDCELL_SCANNER_PITCH_SCALE": "4",
        "GRINDCELL_SOLVER_ARCHIVE_DIR": str(tmp_path / "runs"),
        "GRINDCELL_SOLVER_SCAN_TIMEOUT_S": "5",
        "GRINDCELL_BLADE_N_SPAN": str(BLADE_MESH[0]),
        "GRINDCELL_BLADE_N_CHORD": str(BLADE_MESH[1]),
        "GRINDCELL_SCANNER_BLADE_RAYS": "[200, 120]",
        "GRINDCELL_TRANSFORMER_MODEL_SPACING": str(MODEL_SPACING),
        "GRINDCELL_TRANSFORMER_ARCHIVE_DIR": str(tmp_path / "transforms"),
        "GRINDCELL_DATA_DIR": str(tmp_path / "store"),
        "GRINDCELL_LOG_LEVEL": "INFO",
    }
    launcher = Launcher(
        CELL,
        base,
        extra_env=env,
        max_restarts=0,
        log_dir=tmp_path / "logs",
        secure=secure,
        credentials=tmp_path / "bus",
    )
    try:
        launcher.start()
        with bus_session(launcher.client_settings("operator", lease_ms=1000)) as session:
            c = Cell(launcher, session, Topics(CELL), tmp_path / "runs", tmp_path / "store", base)
            if wait_alive:
                c.wait_alive()
            yield c
    finally:
        launcher.stop()


@contextmanager
def running_gateway(
    cell: Cell, folder: Path, extra_env: dict[str, str] | None = None
) -> Iterator[tuple[GatewayProcess, MesClient]]:
    """The gateway process joined to ``cell`` as the ``gateway`` identity, answering ``/healthz``."""
    gw = GatewayProcess(
        cell.topics.cell_id,
        free_base_port(1),
        folder,
        [],
        ADMIN,
        {
            **cell.launcher.client_env("gateway"),
            "GRINDCELL_LEASE_MS": "1000",
            "GRINDCELL_GATEWAY_KFOLD": "4",
            "GRINDCELL_SOLVER_ARCHIVE_DIR": str(cell.archive),
            **(extra_env or {}),
        },
        log=folder.parent / f"{folder.name}.log",
    )
    gw.start()
    client = MesClient(gw.url, ADMIN)
    try:
        yield gw, client
    finally:
        client.close()
        gw.stop()


@dataclass
class ServedCell:
    """A running cell with its gateway, shared by the tests of a module (see :func:`served_cells`)."""

    cell: Cell
    gateway: GatewayProcess
    mes: MesClient


@contextmanager
def served_cells(folder: Path, modes: tuple[str, ...] = ("secure", "dev")) -> Iterator[dict[str, ServedCell]]:
    """A cell (:func:`running_cell`) and its gateway (:func:`running_gateway`) per mode ("secure",
    or "dev": the development peer mode), each ready (``/readyz``), by mode: for module-scoped
    fixtures, so that tests which each need only a job or two share one start. Every process of
    every mode starts at once (a gateway beside its services), then each is waited on: a start
    is mostly waiting for imports, which overlap."""
    with ExitStack() as stack:
        cells = {
            mode: stack.enter_context(running_cell(folder / mode, mode == "secure", wait_alive=False))
            for mode in modes
        }
        gateways = {
            mode: stack.enter_context(running_gateway(c, folder / mode / "gw")) for mode, c in cells.items()
        }
        for mode, c in cells.items():
            c.wait_alive()
            wait_ready_http(gateways[mode][1])
        yield {mode: ServedCell(c, *gateways[mode]) for mode, c in cells.items()}


def wait_ready_http(client: MesClient) -> None:
    """Until ``/readyz`` answers 200, under a deadline that grows with the machine's load."""
    deadline = time.monotonic() + startup_budget_s(1)
    while client.http.get("/readyz").status_code != 200:
        assert time.monotonic() < deadline, client.http.get("/readyz").text
        time.sleep(0.1)


def stored_nothing(job_folder: Path) -> bool:
    """True if the solver stored nothing of a failed job in ``job_folder`` but its kept result
    (``result.json``/``result.mac``, the durability record the gateway re-reads): no dataset, no scans."""
    kept = {"result.json", "result.mac"}
    return not job_folder.exists() or {p.name for p in job_folder.iterdir()} <= kept
