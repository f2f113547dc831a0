"""The emulated controller: panel, RAPID execution, mastership, the event log, the RAPID
variables of ``GcServer`` and a task that executes the module's protocol on the simulated robot.

The task does what ``services/robot_adapter/rapid/GcServer.mod`` does: on a new ``gc_request``
of ``gc_kind`` 0 it checks ``gc_target`` against the joint bounds, moves (``SimulatedRobot.move``:
the same true kinematics, repeatability scatter and seed as the simulated adapter) and sets
``gc_done``, or writes the event log and sets ``gc_error``. Of ``gc_kind`` 1 it checks the current
joints ± ``gc_sweep_dq`` against the bounds and sweeps for ``gc_sweep_s`` in real time
(``SimulatedRobot.sweep``: a sine, where the module runs three timed ``MoveAbsJ``).
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, field
from datetime import UTC, datetime
from functools import partial

import numpy as np

from services.bus import Refused
from services.robot_adapter.abb.rws_units import radians_from_text
from services.robot_adapter.driver import SimulatedRobot

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_JOINTTARGET = re.compile(rf"^\[\[({_NUMBER}(?:,{_NUMBER}){{5}})\],\[({_NUMBER}(?:,{_NUMBER}){{5}})\]\]$")
#: The module's variables and their RAPID types.
VARIABLES = {
    "gc_target": "jointtarget",
    "gc_request": "num",
    "gc_done": "num",
    "gc_error": "num",
    "gc_kind": "num",
    "gc_sweep_dq": "jointtarget",
    "gc_sweep_s": "num",
}
#: The module's request kinds (``gc_kind``).
KIND_MOVE, KIND_SWEEP = 0, 1
_ZERO_JOINTS = "[[0,0,0,0,0,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]"


class RapidError(ValueError):
    """A write the controller refuses (HTTP 400/403 with this message)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Event:
    seq: int
    code: int
    title: str
    desc: str
    stamp: datetime = field(default_factory=lambda: datetime.now(UTC))


class Controller:
    """State of the emulated controller; every method is thread-safe."""

    def __init__(self, robot: SimulatedRobot) -> None:
        self.robot = robot
        self.opmode = "AUTO"
        self.ctrlstate = "motoron"
        self.execution = "running"
        #: None, a session token (a client of ours), or "local" (the FlexPendant).
        self.master: str | None = None
        self.variables: dict[str, str] = {
            "gc_target": _ZERO_JOINTS,
            "gc_request": "0",
            "gc_done": "0",
            "gc_error": "0",
            "gc_kind": "0",
            "gc_sweep_dq": _ZERO_JOINTS,
            "gc_sweep_s": "1",
        }
        self.events: list[Event] = []
        self.moves = 0
        self.sweeps = 0
        #: Drop every connection once this many moves are done (None: never).
        self.drop_after_moves: int | None = None
        self.dropping = False
        self.auth_failing = False
        self._cond = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._task, name="T_ROB1", daemon=True)

    def start(self) -> None:
        """Start the RAPID task (``main`` of ``GcServer``)."""
        self._thread.start()

    def stop(self) -> None:
        """Stop the task."""
        with self._cond:
            self._stop = True
            self._cond.notify_all()

    # -- switches
    def command(self, word: str) -> str:
        """Apply one switch (``manual``, ``auto``, ``motors-off``, ``motors-on``, ``rapid-stopped``,
        ``rapid-running``, ``mastership-held``, ``mastership-free``, ``drop``, ``reconnect``,
        ``auth-fail``, ``auth-ok``, ``drop-after-moves N``); ValueError for anything else."""
        parts = word.split()
        with self._cond:
            match parts:
                case ["manual"]:
                    self.opmode = "MANR"
                case ["auto"]:
                    self.opmode = "AUTO"
                case ["motors-off"]:
                    self.ctrlstate = "motoroff"
                case ["motors-on"]:
                    self.ctrlstate = "motoron"
                case ["rapid-stopped"]:
                    self.execution = "stopped"
                case ["rapid-running"]:
                    self.execution = "running"
                case ["mastership-held"]:
                    self.master = "local"
                case ["mastership-free"]:
                    self.master = None
                case ["drop"]:
                    self.dropping = True
                case ["reconnect"]:
                    self.dropping, self.drop_after_moves = False, None
                case ["auth-fail"]:
                    self.auth_failing = True
                case ["auth-ok"]:
                    self.auth_failing = False
                case ["drop-after-moves", n] if n.isdigit():
                    self.drop_after_moves = self.moves + int(n)
                case _:
                    raise ValueError(f"unknown switch {word!r}")
            self._cond.notify_all()
        return " ".join(parts)

    # -- mastership and variables
    def mastership(self, session: str) -> tuple[str, bool]:
        """(``nomaster`` | ``remote`` | ``local``, held by ``session``)."""
        with self._cond:
            if self.master is None:
                return "nomaster", False
            return ("local" if self.master == "local" else "remote"), self.master == session

    def request_mastership(self, session: str) -> None:
        with self._cond:
            if self.master not in (None, session):
                raise RapidError(409, "mastership is held by another client")
            self.master = session

    def release_mastership(self, session: str) -> None:
        with self._cond:
            if self.master == session:
                self.master = None

    def read_variable(self, name: str) -> str:
        with self._cond:
            if name not in self.variables:
                raise RapidError(400, f"symbol {name} not found")
            return self.variables[name]

    def write_variable(self, session: str, name: str, value: str) -> None:
        if name not in VARIABLES:
            raise RapidError(400, f"symbol {name} not found")
        if VARIABLES[name] == "num":
            try:
                float(value)
            except ValueError:
                raise RapidError(400, f"{name}: {value!r} is not a num") from None
        elif _JOINTTARGET.match(value.replace(" ", "")) is None:
            raise RapidError(400, f"{name}: {value!r} is not a jointtarget")
        with self._cond:
            if self.master != session:
                raise RapidError(403, "the client does not hold the mastership")
            self.variables[name] = value.replace(" ", "")
            self._cond.notify_all()

    def event_log(self) -> list[Event]:
        """The event log, newest first."""
        with self._cond:
            return sorted(self.events, key=lambda e: -e.seq)

    def _log(self, code: int, title: str, desc: str) -> None:
        seq = (self.events[-1].seq if self.events else 0) + 1
        self.events.append(Event(seq, code, title, desc))

    # -- the RAPID task
    def _runnable(self) -> bool:
        return self.execution == "running" and self.ctrlstate == "motoron" and self.opmode == "AUTO"

    def _request(self) -> int:
        return int(float(self.variables["gc_request"]))

    def _wake(self, seen: int) -> bool:
        return self._stop or (self._runnable() and self._request() != seen)

    def _task(self) -> None:
        with self._cond:
            seen = int(float(self.variables["gc_request"]))
            self.variables["gc_done"] = self.variables["gc_request"]
        while True:
            with self._cond:
                self._cond.wait_for(partial(self._wake, seen))
                if self._stop:
                    return
                seen = int(float(self.variables["gc_request"]))
                kind = round(float(self.variables["gc_kind"]))
                target, dq, seconds = (self.variables[k] for k in ("gc_target", "gc_sweep_dq", "gc_sweep_s"))
            if kind == KIND_SWEEP:
                self._sweep(seen, dq, float(seconds))
            else:
                self._move(seen, target)

    def _outside(self, request: int, deg: np.ndarray, title: str) -> bool:
        """Whether ``deg`` (6,) leaves the joint bounds; if so, the event log says so and
        ``gc_error`` is set (call holding the lock)."""
        limits = np.rad2deg(self.robot.joint_limits)
        outside = np.flatnonzero((deg < limits[:, 0]) | (deg > limits[:, 1]))
        if len(outside):
            i = int(outside[0])
            self._log(
                80002,
                title,
                f"request {request}: axis {i + 1} at {deg[i]:.4f} deg; "
                f"bounds {limits[i, 0]:.4f} .. {limits[i, 1]:.4f} deg",
            )
            self.variables["gc_error"] = str(request)
        return bool(len(outside))

    def _move(self, request: int, target: str) -> None:
        axes = _robax(target)
        deg = np.array([float(v) for v in axes])
        with self._cond:
            if self._outside(request, deg, "grindcell target outside joint bounds"):
                return
        self.robot.move(np.array([radians_from_text(v) for v in axes]), None)
        with self._cond:
            self.variables["gc_done"] = str(request)
            self.moves += 1
            if self.drop_after_moves is not None and self.moves >= self.drop_after_moves:
                self.dropping = True

    def _sweep(self, request: int, dq_text: str, seconds: float) -> None:
        dq = np.array([radians_from_text(v) for v in _robax(dq_text)])
        q_ref = self.robot.read().q
        with self._cond:
            if not seconds > 0:
                why = f"request {request}: {seconds:.4f} s"
                self._log(80003, "grindcell sweep duration not positive", why)
                self.variables["gc_error"] = str(request)
                return
            for end in (q_ref + dq, q_ref - dq):
                if self._outside(request, np.rad2deg(end), "grindcell sweep outside joint bounds"):
                    return
        try:
            self.robot.sweep(dq, seconds)
        except Refused as exc:
            with self._cond:
                self._log(80004, "grindcell sweep failed", f"request {request}: {exc}")
                self.variables["gc_error"] = str(request)
            return
        with self._cond:
            self.variables["gc_done"] = str(request)
            self.sweeps += 1


def _robax(jointtarget: str) -> list[str]:
    """The robot axes' texts (degrees) of a jointtarget literal (writes are checked)."""
    match = _JOINTTARGET.match(jointtarget)
    assert match is not None
    return match.group(1).split(",")
