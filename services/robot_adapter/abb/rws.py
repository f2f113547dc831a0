r"""An ABB controller over Robot Web Services as a :class:`RobotDriver`: readings from the motion
system, moves through the RAPID server module ``GcServer`` (``services/robot_adapter/rapid``).

The move protocol, one request at a time (the module's header says the same from its side):

1. the adapter checks the controller: operating mode ``AUTO``, ``motoron``, RAPID ``running``, no
   other client holding the mastership — else :class:`ControllerError` naming what is wrong;
2. it takes the mastership, writes ``gc_target`` (a jointtarget, degrees) and then
   ``gc_request := gc_request + 1``, and releases the mastership;
3. the module sees the new request, checks the target against the joint bounds, runs
   ``MoveAbsJ gc_target, gc_speed, fine, tool0`` and sets ``gc_done := gc_request``; a failure sets
   ``gc_error := gc_request`` and writes the reason to the event log (``ErrWrite``);
4. the adapter polls ``gc_done`` / ``gc_error`` (and the execution state) until its deadline, and
   on a failure reports the newest event-log message.

A sweep about the current pose (:meth:`RwsRobot.sweep`, profiles-mode calibration) is the same
request with ``gc_kind = 1`` (a move writes ``gc_kind = 0``), the amplitude in ``gc_sweep_dq`` (a
jointtarget, degrees) and the duration in ``gc_sweep_s``: the module runs ``MoveAbsJ … \T`` to
``q_ref + dq`` (¼ of the time), ``q_ref − dq`` (½), ``q_ref`` (¼), all ``fine`` — the sine's
extremes and zero crossings, not its shape; the controller's EGM stream reports the motion.

Units change here and nowhere else: RWS gives degrees and mm; the driver gives rad and mm
(degrees losslessly: :mod:`services.robot_adapter.abb.rws_units`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from libcal._validation import FloatArray
from libcal.frames import make_transform
from libcal.orientations import abb_quaternion_to_matrix
from services.bus import Refused
from services.robot_adapter.abb.rws_client import ControllerError, RwsClient
from services.robot_adapter.abb.rws_units import degrees_text, radians_from_text
from services.robot_adapter.driver import Reading, check_targets

#: Where the shipped RAPID module runs and what it is called.
TASK = "T_ROB1"
MODULE = "GcServer"
MECHUNIT = "ROB_1"
#: The resource the emulators serve the simulated truth on — no controller has it.
SIMULATION_TRUTH = "grindcell-simulation/truth"
#: The value RAPID uses for unused external axes.
_NO_AXIS = "9E+09"


@dataclass(frozen=True)
class ControllerStatus:
    """What the controller says about itself.

    Attributes
    ----------
    opmode : ``AUTO``, ``MANR`` (manual reduced speed), ``MANF`` (manual full speed).
    ctrlstate : ``motoron``, ``motoroff``, ``guardstop``, ``emergencystop``, ``sysfail``, …
    execution : RAPID execution, ``running`` or ``stopped``.
    mastership : ``nomaster``, ``remote`` or ``local``; ``held_by_me`` whether this session has it.
    """

    opmode: str
    ctrlstate: str
    execution: str
    mastership: str
    held_by_me: bool

    def problems(self) -> list[str]:
        """Why the controller will not take a move now (empty: it will)."""
        out = []
        if self.opmode != "AUTO":
            out.append(f"the controller is in manual mode ({self.opmode}): switch it to AUTO")
        if self.ctrlstate != "motoron":
            out.append(f"the motors are off (controller state {self.ctrlstate}): switch them on")
        if self.execution != "running":
            out.append(f"RAPID is {self.execution}: start the task {TASK} (module {MODULE})")
        if self.mastership != "nomaster" and not self.held_by_me:
            out.append(f"another client holds the mastership ({self.mastership}): release it there")
        return out


def _num(entry: dict[str, Any], key: str, where: str, parse: Callable[[str], float] = float) -> float:
    try:
        return parse(str(entry[key]))
    except (KeyError, ValueError):
        raise ControllerError(f"{where}: field {key!r} missing or not a number: {entry.get(key)!r}") from None


def jointtarget_value(q: FloatArray) -> str:
    """The RAPID literal of the jointtarget at ``q`` (n,) rad: robot axes in degrees, losslessly
    (:func:`degrees_text`), external axes unused."""
    axes = ",".join(degrees_text(x) for x in np.asarray(q, dtype=np.float64))
    return f"[[{axes}],[{','.join([_NO_AXIS] * 6)}]]"


class RwsRobot:
    """An ABB robot on an IRC5 (RWS 1.0) or OmniCore (RWS 2.0) controller.

    Parameters
    ----------
    client : the controller's RWS session.
    joint_limits : (n, 2) rad, the model's joint limits (targets beyond them are refused here,
        before the controller sees them).
    move_timeout_s : the longest a move may take from request to in-position, s (a sweep: its
        duration plus this).
    poll_s : the interval of polling the module's done/error flags, s.
    simulation_truth : also read the simulated true flange pose from an emulator (simulation
        only: a real controller has no such resource, and reading it then fails).
    """

    def __init__(
        self,
        client: RwsClient,
        joint_limits: FloatArray,
        *,
        move_timeout_s: float = 60.0,
        poll_s: float = 0.02,
        simulation_truth: bool = False,
    ) -> None:
        self._client = client
        self._limits = np.asarray(joint_limits, dtype=np.float64)
        self._timeout = move_timeout_s
        self._poll = poll_s
        self._truth = simulation_truth
        self._moving = False
        self._move_lock = threading.Lock()

    @property
    def joint_limits(self) -> FloatArray:
        """(n, 2) rad."""
        return self._limits

    def close(self) -> None:
        """End the RWS session."""
        self._client.close()

    def status(self) -> ControllerStatus:
        """Operating mode, controller state, RAPID execution and mastership."""
        c, d = self._client, self._client.dialect
        opmode = c.state("rw/panel/opmode", "pnl-opmode").get("opmode", "?")
        ctrl = c.state(d.ctrlstate, "pnl-ctrlstate").get("ctrlstate", "?")
        execution = c.state("rw/rapid/execution", "rap-execution").get("ctrlexecstate", "?")
        msh = c.state(d.mastership, "msh-resource")
        return ControllerStatus(
            opmode=str(opmode),
            ctrlstate=str(ctrl),
            execution=str(execution),
            mastership=str(msh.get("mastership", "?")),
            held_by_me=str(msh.get("mastershipheldbyme", "FALSE")).upper() == "TRUE",
        )

    def _joints(self) -> FloatArray:
        path = f"rw/motionsystem/mechunits/{MECHUNIT}/jointtarget"
        entry = self._client.state(path, "ms-jointtarget")
        keys = [f"rax_{i + 1}" for i in range(len(self._limits))]
        return np.array([_num(entry, key, path, radians_from_text) for key in keys])

    def _flange(self) -> FloatArray:
        path = f"rw/motionsystem/mechunits/{MECHUNIT}/robtarget"
        query = {"tool": "tool0", "wobj": "wobj0", "coordinate": "Base"}
        entry = self._client.state(path, "ms-robtargets", query)
        xyz = np.array([_num(entry, k, path) for k in ("x", "y", "z")])
        quat = np.array([_num(entry, k, path) for k in ("q1", "q2", "q3", "q4")])
        try:
            R = abb_quaternion_to_matrix(quat)[0]
        except ValueError as exc:
            raise ControllerError(f"{path}: {exc}") from None
        return make_transform(R, xyz)

    def _simulated_truth(self) -> FloatArray:
        body = self._client.state(SIMULATION_TRUTH, "grindcell-simulation-truth")
        T = np.asarray(body.get("T_B_E"), dtype=np.float64)
        if T.shape != (4, 4):
            raise ControllerError(f"{SIMULATION_TRUTH}: T_B_E is not 4×4")
        return T

    def read(self) -> Reading:
        """Joint readings (rad) and the flange pose tool0 in wobj0 (= {B}, mm) as the controller
        reports them; with ``simulation_truth`` the emulator's true flange pose beside them."""
        q = self._joints()
        T_B_E = self._flange()
        truth = self._simulated_truth() if self._truth else None
        return Reading(q, T_B_E, self._moving, truth)

    def _variable(self, name: str) -> str:
        d = self._client.dialect
        entry = self._client.state(d.symbol(TASK, MODULE, name), "rap-data")
        return str(entry.get("value", ""))

    def _counter(self, name: str) -> int:
        text = self._variable(name)
        try:
            return round(float(text))
        except ValueError:
            raise ControllerError(f"RAPID {MODULE}.{name} is not a number: {text!r}") from None

    def _write(self, name: str, value: str) -> None:
        path, query = self._client.dialect.symbol_set(TASK, MODULE, name)
        self._client.post(path, query, {"value": value})

    def _last_event(self) -> int:
        entries = self._client.states("rw/elog/0", {"lang": "en"})
        return max((_sequence(e) for e in entries), default=0)

    def _event_since(self, seq: int) -> str:
        entries = [e for e in self._client.states("rw/elog/0", {"lang": "en"}) if _sequence(e) > seq]
        if not entries:
            return "the controller logged no event"
        e = max(entries, key=_sequence)
        return f"event {e.get('code', '?')}: {e.get('title', '')}: {e.get('desc', '')}".rstrip(": ")

    def _refuse_unless_ready(self) -> None:
        problems = self.status().problems()
        if problems:
            raise ControllerError(
                f"{self._client.dialect.label} at {self._client.base}: " + "; ".join(problems)
            )

    def move(self, q: FloatArray, speed: float | None) -> float:
        """Move to ``q`` (n,) rad through the RAPID module and wait until in position.

        ``speed`` is not forwarded: the module moves at its ``gc_speed``. Returns the time from
        request to in-position, s.

        Raises
        ------
        Refused
            Targets outside the joint limits (before anything is sent); :class:`ControllerError`
            when the controller is not ready (manual mode, motors off, RAPID stopped, mastership
            held elsewhere), unreachable, refuses the credentials, reports the move failed (with
            its event-log message), or the robot is not in position within ``move_timeout_s``.
        """
        target = check_targets(q, self._limits)
        if not self._move_lock.acquire(blocking=False):
            raise ControllerError("the robot is already moving")
        try:
            self._moving = True
            return self._move(target)
        finally:
            self._moving = False
            self._move_lock.release()

    def _move(self, target: FloatArray) -> float:
        writes = [("gc_target", jointtarget_value(target)), ("gc_kind", "0")]
        return self._run("move", writes, self._timeout)[1]

    def sweep(self, dq: FloatArray, duration: float) -> float:
        """Sweep ``dq`` (n,) rad about the current joints for ``duration`` s through the RAPID
        module (see the module docstring for the trajectory: ``q_ref ± dq`` at the sine's
        extremes, not a sine in between) and wait until back at ``q_ref``.

        Returns the wall-clock time (``time.time()``, this host) of sending the request: the
        controller starts within its poll period (40 ms in ``GcServer``) later; the EGM stream
        carries the actual motion, and a profiles scan's latency estimate absorbs a constant lag.

        Raises
        ------
        Refused
            A non-positive duration, amplitudes that do not match the joints, ``q_ref ± dq``
            outside the joint limits (before anything is sent), or the robot already moving;
            :class:`ControllerError` as for :meth:`move`, the deadline being ``duration`` plus
            ``move_timeout_s``.
        """
        dq = np.asarray(dq, dtype=np.float64)
        if not np.isfinite(duration) or duration <= 0:
            raise Refused(f"duration_s: a sweep takes a positive time, got {duration}")
        if dq.shape != (len(self._limits),):
            raise Refused(f"dq: the robot has {len(self._limits)} joints, got {dq.size} amplitudes")
        if not self._move_lock.acquire(blocking=False):
            raise Refused("the robot is already moving")
        try:
            q_ref = self._joints()
            for end in (q_ref + dq, q_ref - dq):
                check_targets(end, self._limits)
            self._moving = True
            writes = [("gc_sweep_dq", jointtarget_value(dq)), ("gc_sweep_s", repr(float(duration)))]
            return self._run("sweep", [*writes, ("gc_kind", "1")], duration + self._timeout)[0]
        finally:
            self._moving = False
            self._move_lock.release()

    def _run(self, what: str, writes: list[tuple[str, str]], timeout: float) -> tuple[float, float]:
        """Write ``writes`` (variable, RAPID value), then the next ``gc_request``, and wait for the
        module's done; (wall-clock time of the request, seconds from request to done)."""
        self._refuse_unless_ready()
        seq = self._last_event()
        request = self._counter("gc_request") + 1
        start = time.monotonic()
        request_path, request_query = self._client.dialect.mastership_action("request")
        self._client.post(request_path, request_query)
        try:
            for name, value in writes:
                self._write(name, value)
            sent = time.time()
            self._write("gc_request", str(request))
        finally:
            release_path, release_query = self._client.dialect.mastership_action("release")
            self._client.post(release_path, release_query)
        deadline = start + timeout
        while True:
            if self._counter("gc_done") == request:
                return sent, time.monotonic() - start
            if self._counter("gc_error") == request:
                why = self._event_since(seq)
                raise ControllerError(f"the controller did not make {what} {request}: {why}")
            problems = self.status().problems()
            if problems:
                why = "; ".join(problems)
                raise ControllerError(f"{what} {request} interrupted: {why}; {self._event_since(seq)}")
            if time.monotonic() > deadline:
                raise ControllerError(
                    f"{what} {request}: not in position within {timeout:g} s; {self._event_since(seq)}"
                )
            time.sleep(self._poll)


def _sequence(entry: dict[str, Any]) -> int:
    """The sequence number of an event-log entry (the last part of its ``_title``)."""
    try:
        return int(str(entry.get("_title", "")).rstrip("/").split("/")[-1])
    except ValueError:
        return 0
