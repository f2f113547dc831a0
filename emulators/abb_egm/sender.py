"""The EGM sender: a simulated robot's feedback at the EGM rate, with the faults of a real network.

The robot moves its joints ``q(t) = q_ref + sin(2π(t − epoch)/period)·dq`` (rad, ``t`` this host's
wall clock); the pose is the forward kinematics of the robot model. Every ``1/rate`` s one
``EgmRobot`` is sent: stamped ``t + clock_offset`` (the controller's clock), delivered ``latency``
s later; with probability ``loss`` a packet is dropped, and every ``late_every``-th packet is held
back a further ``late_by`` s.
"""

from __future__ import annotations

import argparse
import heapq
import socket
import time
from dataclasses import dataclass

import numpy as np

from libcal import RobotModel, forward_kinematics, load_robot
from libcal._validation import FloatArray
from libcal.simulation import joint_sweep
from services.robot_adapter.egm.receiver import encode


@dataclass(frozen=True)
class Motion:
    """The simulated robot's joint motion (rad, s)."""

    q_ref: FloatArray
    dq: FloatArray
    period: float
    epoch: float

    def q(self, t: float) -> FloatArray:
        """Joints (n,) rad at wall-clock time ``t`` (:func:`libcal.simulation.joint_sweep`)."""
        return joint_sweep(self.q_ref, self.dq, self.period, self.epoch, np.array([t]))[0]


@dataclass(frozen=True)
class Faults:
    """What the network and the controller do to the stream."""

    latency: float = 0.002
    clock_offset: float = 0.0
    loss: float = 0.0
    late_every: int = 0
    late_by: float = 0.0


def run(
    target: tuple[str, int],
    robot: RobotModel,
    motion: Motion,
    faults: Faults,
    rng: np.random.Generator,
    *,
    rate: float = 250.0,
    duration: float | None = None,
) -> int:
    """Send until ``duration`` s have passed (None: forever); returns the packets sent."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    start = time.time()
    period = 1.0 / rate
    pending: list[tuple[float, int, bytes]] = []
    seqno, sent = 0, 0
    next_tick = start
    try:
        while duration is None or time.time() - start < duration:
            now = time.time()
            if now >= next_tick:
                seqno += 1
                q = motion.q(next_tick)
                T = forward_kinematics(robot, q[None])[0]
                data = encode(seqno, next_tick + faults.clock_offset, q, T)
                delay = faults.latency
                if faults.late_every and seqno % faults.late_every == 0:
                    delay += faults.late_by
                if rng.random() >= faults.loss:
                    heapq.heappush(pending, (next_tick + delay, seqno, data))
                next_tick += period
            while pending and pending[0][0] <= time.time():
                sock.sendto(heapq.heappop(pending)[2], target)
                sent += 1
            wake = min(next_tick, pending[0][0] if pending else next_tick)
            time.sleep(max(0.0, min(wake - time.time(), 0.001)))
    finally:
        sock.close()
    return sent


def main(argv: list[str] | None = None) -> None:
    """``python -m emulators.abb_egm --port P [...]``: stream to 127.0.0.1:P until killed."""
    ap = argparse.ArgumentParser(prog="python -m emulators.abb_egm", description=__doc__)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True, help="the receiver's UDP port")
    ap.add_argument("--robot", default="abb-irb6650s", help="built-in robot model")
    ap.add_argument("--q", type=float, nargs="+", help="reference joints, rad (default all 0)")
    ap.add_argument("--dq", type=float, nargs="+", help="motion amplitude per joint, rad")
    ap.add_argument("--period", type=float, default=2.0, help="motion period, s")
    ap.add_argument("--epoch", type=float, default=None, help="wall-clock time of phase 0 (default now)")
    ap.add_argument("--rate", type=float, default=250.0, help="EGM rate, Hz")
    ap.add_argument("--latency", type=float, default=0.002, help="delivery delay, s")
    ap.add_argument("--clock-offset", type=float, default=0.0, help="controller clock − host clock, s")
    ap.add_argument("--loss", type=float, default=0.0, help="probability of dropping a packet")
    ap.add_argument("--late-every", type=int, default=0, help="hold back every N-th packet (0: none)")
    ap.add_argument("--late-by", type=float, default=0.0, help="how much longer, s")
    ap.add_argument("--duration", type=float, default=None, help="stop after this many s")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    robot = load_robot(a.robot)
    n = robot.n_joints
    q_ref = np.zeros(n) if a.q is None else np.asarray(a.q, dtype=np.float64)
    dq = np.zeros(n) if a.dq is None else np.asarray(a.dq, dtype=np.float64)
    if q_ref.shape != (n,) or dq.shape != (n,):
        ap.error(f"--q and --dq: the robot has {n} joints")
    motion = Motion(q_ref, dq, a.period, time.time() if a.epoch is None else a.epoch)
    faults = Faults(a.latency, a.clock_offset, a.loss, a.late_every, a.late_by)
    run(
        (a.host, a.port),
        robot,
        motion,
        faults,
        np.random.default_rng(a.seed),
        rate=a.rate,
        duration=a.duration,
    )
