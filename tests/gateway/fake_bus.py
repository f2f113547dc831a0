"""An in-process stand-in for the bus: the solver's real job function on a simulated robot and scanner."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from libcal.simulation import paper_cell
from schemas.bus import BusMessage, ErrorReply
from schemas.jobs import JobAck, JobStatus, ProgressEvent, ResultEvent, StartCalibration
from schemas.motion import RobotState
from schemas.path_transform import (
    CheckViewFigures,
    PathOutputs,
    PathTransformReply,
    PathTransformRequest,
    RegistrationFigures,
    ScanSummary,
)
from schemas.scan import ScanTarget
from services.bus import RemoteError, ServiceUnavailable, encode
from services.bus.signing import Signed, sign
from services.calibration_solver.archive import record_result, recorded_result
from services.calibration_solver.handlers import JobControl, run_job
from services.gateway.cellbus import BusEvent, JobEvent, Presence
from services.logs import current_context
from services.robot_adapter.driver import SimulatedRobot
from services.robot_adapter.handlers import read_state, robot_state
from services.scanner_adapter.handlers import sphere_scan

#: The built-in blade whose registration the fake refuses.
REFUSED_BLADE = "aviation-320"
SERVICES = ["calibration_solver", "path_transformer", "robot_adapter", "scanner_adapter"]


class LocalCell:
    """The solver's CellPort on a simulated robot and scanner in this process."""

    def __init__(self, seed: int = 1) -> None:
        self.true, nominal = paper_cell()
        self.robot = SimulatedRobot(self.true, nominal, np.random.default_rng(seed), time_scale=0.0)
        self.rng = np.random.default_rng(seed + 1)

    def move(self, q: np.ndarray) -> RobotState:
        self.robot.move(q, None)
        return read_state(self.robot)

    def state(self) -> RobotState:
        return robot_state(self.robot.read())

    def scan(self, pitch_scale: float | None, target: ScanTarget = "sphere") -> np.ndarray:
        if target != "sphere":
            raise ValueError(f"target: this cell scans the sphere only, not {target!r}")
        return sphere_scan(self.state(), self.true, self.rng, pitch_scale or 4.0)


class FakeBus:
    """:class:`~services.gateway.cellbus.CellBus` with the solver's ``run_job`` in a thread."""

    def __init__(
        self,
        archive: Path,
        *,
        alive: list[str] | None = None,
        hold: threading.Event | None = None,
        survive_close: bool = False,
        drop_results: bool = False,
    ) -> None:
        self.archive = archive
        #: Result events are kept in the archive but never delivered (lost on the way).
        self.drop_results = drop_results
        #: A job goes on after the gateway closed the bus (the solver outlives a gateway restart).
        self.survive_close = survive_close
        self.alive = list(SERVICES if alive is None else alive)
        self.hold = hold
        self.submitted: list[StartCalibration] = []
        self.transforms: list[tuple[PathTransformRequest, dict[str, np.ndarray]]] = []
        #: The log context (job and correlation ids, as the bus would forward them) of each
        #: submit, cancel and transform, in order.
        self.dispatched: list[tuple[str, dict[str, str]]] = []
        self._on_event: Callable[[BusEvent], None] | None = None
        self._control: JobControl | None = None
        self._thread: threading.Thread | None = None
        self._nominal = paper_cell()[1]
        #: Whether this process's link to the bus is up (False: the gateway is cut off).
        self.link = True
        #: The job the fake solver runs now.
        self._running: str | None = None

    def submit(self, start: StartCalibration) -> JobAck:
        self.dispatched.append(("submit", current_context()))
        if "calibration_solver" not in self.alive:
            raise ServiceUnavailable("calibration/job", 0.1)
        if self._thread is not None and self._thread.is_alive():
            raise RemoteError("calibration/job", ErrorReply(code="refused", message="busy"))
        if recorded_result(self.archive / start.job_id) is not None:
            raise RemoteError("calibration/job", ErrorReply(code="refused", message="finished here"))
        self.submitted.append(start)
        self._running = start.job_id
        self._control = JobControl()
        self._thread = threading.Thread(target=self._run, args=(start, self._control), daemon=True)
        self._thread.start()
        return JobAck(job_id=start.job_id, state="accepted")

    def _run(self, start: StartCalibration, control: JobControl) -> None:
        if self.hold is not None:
            self.hold.wait(30.0)
        run_job(start, LocalCell(), self._nominal, self.archive, self._signer(start), control)

    def _signer(self, start: StartCalibration) -> Callable[[BusMessage], None]:
        """Publish as the solver does: signed with the start's token, the result kept first."""

        def publish(message: BusMessage) -> None:
            assert isinstance(message, ProgressEvent | ResultEvent)
            payload = encode(message)
            signed = Signed(payload, None if start.token is None else sign(start.token, payload))
            if isinstance(message, ResultEvent):
                record_result(self.archive / start.job_id, signed)
                self._running = None
                if self.drop_results:
                    return
            self.deliver(JobEvent(message, signed))

        return publish

    def deliver(self, event: BusEvent) -> None:
        """Hand ``event`` to the gateway as the bus would (nothing while the link is down)."""
        if self._on_event is not None and self.link:
            self._on_event(event)

    def wait_job_end(self, timeout_s: float = 60.0) -> None:
        """Until the fake solver has been handed a job and its job thread has ended."""
        deadline = time.monotonic() + timeout_s
        while (thread := self._thread) is None or thread.ident is None:  # not handed or not started yet
            assert time.monotonic() < deadline, "no job was handed to the fake solver"
            time.sleep(0.01)
        thread.join(max(deadline - time.monotonic(), 0.0))
        assert not thread.is_alive()

    def job_status(self, job_id: str) -> JobStatus:
        if "calibration_solver" not in self.alive or not self.link:
            raise ServiceUnavailable("calibration/job", 0.1)
        if self._running == job_id and self._thread is not None and self._thread.is_alive():
            return JobStatus(job_id=job_id, state="running")
        kept = recorded_result(self.archive / job_id)
        if kept is None:
            return JobStatus(job_id=job_id, state="unknown")
        return JobStatus(
            job_id=job_id, state="finished", result_payload=kept.payload.decode(), result_mac=kept.mac
        )

    def connected(self) -> bool:
        return self.link

    def cancel(self, job_id: str) -> JobAck:
        self.dispatched.append(("cancel", current_context()))
        if self._control is None or self._thread is None or not self._thread.is_alive():
            raise RemoteError(
                "calibration/job", ErrorReply(code="refused", message=f"job {job_id!r} is not running")
            )
        self._control.stop("cancelled by request", "cancelled")
        if self.hold is not None:
            self.hold.set()
        return JobAck(job_id=job_id, state="cancelled", message="cancelling")

    def transform(
        self, message: PathTransformRequest, arrays: Mapping[str, np.ndarray]
    ) -> PathTransformReply:
        """A canned reply: refused for :data:`REFUSED_BLADE` (a built-in one: the gateway takes no
        others), else transformed with small outputs (and
        check-view figures, all accepted, when the scan asks for check views)."""
        self.transforms.append((message, dict(arrays)))
        self.dispatched.append(("transform", current_context()))
        refused = message.blade == REFUSED_BLADE
        figures = RegistrationFigures(
            T_E_W=np.eye(4).tolist(),  # type: ignore[arg-type]
            accepted=not refused,
            message="fake",
            fitness=0.1 if refused else 0.99,
            inlier_rmse=0.02,
            overlap=0.8,
            condition_number=10.0,
            covariance=None,
            candidate_scores=(0.99,),
            n_points=1000,
            iterations=3,
            timings={"fine": 0.1},
        )
        outputs = (
            None
            if refused
            else PathOutputs(
                rapid="MODULE GrindPath\nENDMODULE\n",
                krl_src="DEF GrindPath()\nEND\n",
                krl_dat="DEFDAT GrindPath\nENDDAT\n",
                csv="i,q1\n0,0.1\n",
                json_data={"n": 1},
            )
        )
        scan = message.scan
        checks = None
        if not refused and scan.kind == "scanner" and scan.check_views_per_strip:
            n = 4 * scan.check_views_per_strip
            checks = CheckViewFigures(
                n_views=n, n_accepted=n, per_strip=scan.check_views_per_strip, retract=scan.check_retract,
                prior_sigma=scan.check_prior_sigma or 0.02, waypoints=tuple(range(n)), accepted=(True,) * n,
                shift=(0.03,) * n, shift_median=0.03, shift_max=0.03, n_points=500 * n,
            )  # fmt: skip
        return PathTransformReply(
            check_views=checks,
            request_id=message.request_id,
            state="refused" if refused else "transformed",
            refusal="fitness 0.1 below 0.5" if refused else None,
            calibration="inline",
            scan=(
                ScanSummary(source="inline", n_poses=len(message.scan.q), n_points=len(arrays["points_S"]))
                if message.scan.kind == "inline"
                else ScanSummary(source="scanner", n_poses=4, n_points=1000)
            ),
            registration=figures,
            n_waypoints=0 if refused else 1,
            feasible=None if refused else True,
            outputs=outputs,
        )

    def live_services(self) -> list[str]:
        return sorted(self.alive)

    def robot_state(self) -> RobotState:
        if "robot_adapter" not in self.alive:
            raise ServiceUnavailable("robot/state", 0.1)
        return RobotState(q=(0.0,) * 6, T_B_E=np.eye(4).tolist(), stamp=datetime.now(UTC))  # type: ignore[arg-type]

    def listen(self, on_event: Callable[[BusEvent], None]) -> None:
        self._on_event = on_event
        for s in self.alive:
            on_event(Presence(s, True))

    def leave(self, service: str) -> None:
        """Simulate a service leaving the bus."""
        self.alive.remove(service)
        if self._on_event is not None:
            self._on_event(Presence(service, False))

    def cut(self) -> None:
        """This process loses its link: every service seems to leave, events are lost.

        The link goes first, as with Zenoh: the tokens' loss is reported once the link is down, so
        a gateway that asks the solver about it then cannot reach it (asked before, it was told
        "running" and lost the result event that came during the cut).
        """
        self.link = False
        for s in list(self.alive):
            if self._on_event is not None:
                self._on_event(Presence(s, False))

    def rejoin(self) -> None:
        """The link is back: the services' tokens are seen again."""
        self.link = True
        for s in self.alive:
            self.deliver(Presence(s, True))

    def close(self) -> None:
        self._on_event = None  # like a gateway gone: later events reach nobody
        if self.survive_close:
            return
        if self._control is not None:
            self._control.stop("bus closed", "cancelled")
        if self.hold is not None:
            self.hold.set()
        if self._thread is not None:
            self._thread.join(10.0)
