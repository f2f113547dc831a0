"""The cell reached over the bus: moves, readings and scans as calls on the adapters, cancellable.

A job of the calibration solver and a scan of the path transformer both drive the robot and the
scanner adapters through :class:`BusCell`; cancelling its token ends every pending request.
"""

from __future__ import annotations

from itertools import count

import numpy as np
import zenoh

from libcal import FloatArray
from schemas.motion import MoveReply, MoveRequest, RobotState, StateRequest
from schemas.scan import ScanReply, ScanRequest, ScanTarget
from schemas.topics import Topics
from services.bus import request


class BusCell:
    """Robot moves and readings and scans over the bus; request ids are ``<prefix>-<n>``.

    Parameters
    ----------
    move_timeout_s, state_timeout_s, scan_timeout_s : the longest wait for each reply, s.
    """

    def __init__(
        self,
        session: zenoh.Session,
        topics: Topics,
        prefix: str,
        *,
        move_timeout_s: float,
        state_timeout_s: float,
        scan_timeout_s: float,
    ) -> None:
        self._session = session
        self._topics = topics
        self._prefix = prefix
        self._timeouts = (move_timeout_s, state_timeout_s, scan_timeout_s)
        self._ids = count()
        self.cancel = zenoh.CancellationToken()

    def _rid(self) -> str:
        return f"{self._prefix}-{next(self._ids)}"

    def move(self, q: FloatArray) -> RobotState:
        """Move to joint targets ``q`` (n,) rad; the readings once settled."""
        msg = MoveRequest(request_id=self._rid(), q=tuple(float(x) for x in q))
        key = self._topics.robot_move
        reply = request(self._session, key, msg, (MoveReply,), self._timeouts[0], cancel=self.cancel)
        state: RobotState = reply.message.state
        return state

    def state(self) -> RobotState:
        """The robot's readings now."""
        msg = StateRequest(request_id=self._rid())
        key = self._topics.robot_state
        reply = request(self._session, key, msg, (RobotState,), self._timeouts[1], cancel=self.cancel)
        state: RobotState = reply.message
        return state

    def scan(self, pitch_scale: float | None, target: ScanTarget = "sphere") -> np.ndarray:
        """One scan ``(M, 3)`` float32 mm in {S} (``target``: what a simulated robot holds)."""
        msg = ScanRequest(request_id=self._rid(), pitch_scale=pitch_scale, target=target)
        key = self._topics.scanner_scan
        reply = request(self._session, key, msg, (ScanReply,), self._timeouts[2], cancel=self.cancel)
        return np.asarray(reply.arrays["points"])
