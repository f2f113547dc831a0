"""Joint targets for a grinding path: one arm configuration, checked waypoint by waypoint."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array, as_transform
from libcal.blade import GrindingPath
from libcal.kinematics import RobotModel, analytic_ik, inverse_kinematics
from libcal.path._targets import flange_targets

#: ABB IRB 6650S maximum axis speeds (product specification, 110/90/90/190/150/235 °/s), rad/s.
IRB6650S_JOINT_SPEEDS: FloatArray = np.deg2rad(np.array([110.0, 90.0, 90.0, 190.0, 150.0, 235.0]))

#: Problem kinds in :attr:`PathProblem.kind`.
PROBLEM_KINDS = ("unreachable", "configuration", "joint-limit", "joint-jump", "joint-speed")


@dataclass(frozen=True)
class PathProblem:
    """One waypoint the robot cannot execute as planned.

    Attributes
    ----------
    index : waypoint index in the path.
    kind : one of :data:`PROBLEM_KINDS`.
    detail : what and by how much, in words.
    """

    index: int
    kind: str
    detail: str


@dataclass(frozen=True, eq=False)
class JointPath:
    """Joint targets of a grinding path and what stands in their way.

    Attributes
    ----------
    q : (N, n) joint readings, rad, continuous along the path (no 2π jumps).
    T_B_E : (N, 4, 4) the flange targets in {B} they reach on the calibrated model, mm.
    branch : closed-form branch kept along the path (shoulder·4 + elbow·2 + wrist flip).
    position_error : (N,) mm, rotation_error : (N,) rad — inverse-kinematics residuals.
    joint_speed : (N, n) rad/s of the feed move arriving at each waypoint (0 at strip starts).
    ok : (N,) bool, no problem at this waypoint.
    problems : every problem found, in waypoint order (nothing is clipped silently).
    """

    q: FloatArray
    T_B_E: FloatArray
    branch: int
    position_error: FloatArray
    rotation_error: FloatArray
    joint_speed: FloatArray
    ok: np.ndarray
    problems: tuple[PathProblem, ...]

    @property
    def feasible(self) -> bool:
        """Whether every waypoint can be executed as planned."""
        return not self.problems


def plan_joint_path(
    robot: RobotModel,
    path: GrindingPath,
    T_E_W: FloatArray,
    T_T_B: FloatArray,
    *,
    nominal: RobotModel | None = None,
    joint_speed_limits: FloatArray | None = None,
    max_joint_step: float = 0.1,
) -> JointPath:
    """Joint targets on ``robot`` (the calibrated model) for every waypoint of ``path``, in one configuration.

    The flange targets come from eq. (1) (:func:`flange_targets`). The closed-form solutions of
    ``nominal`` (default ``robot``) seed each target; the branch valid at the most waypoints is
    kept for the whole path and unwrapped along it (joint 6 may run past ±π), then every target is
    refined on ``robot`` by :func:`inverse_kinematics` seeded by that branch.

    Parameters
    ----------
    robot : the calibrated robot model.
    path : the grinding path in {W}.
    T_E_W : (4, 4) the blade's clamping, mm, or (N, 4, 4) one per waypoint (:func:`flange_targets`);
        T_T_B : (4, 4) the base in the tool frame, mm.
    joint_speed_limits : (n,) rad/s; default :data:`IRB6650S_JOINT_SPEEDS` for 6 joints, else no check.
    max_joint_step : rad, the largest joint change allowed between neighbouring waypoints of a strip.

    Returns
    -------
    JointPath — with a :class:`PathProblem` for every waypoint that is unreachable, needs another
    configuration, leaves the joint limits, jumps or exceeds the joint speeds.
    """
    T_T_B = as_transform(T_T_B, "T_T_B")
    n = robot.n_joints
    if joint_speed_limits is None:
        limits_v = IRB6650S_JOINT_SPEEDS if n == 6 else None
    else:
        limits_v = as_array(joint_speed_limits, (n,), "joint_speed_limits")
    targets = flange_targets(path, T_E_W, T_T_B)
    seed_model = nominal if nominal is not None else robot
    seeds, valid = analytic_ik(seed_model, targets)
    branch = int(np.argmax(valid.sum(axis=0)))
    wrapped = seeds[:, branch]
    sol = inverse_kinematics(robot, targets, nominal=seed_model, q_near=wrapped)
    # Continuous along the path: shift by whole turns so each joint follows its unwrapped seed.
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    cont = np.unwrap(wrapped, axis=0)
    shift = np.round((np.median(cont, axis=0) - 0.5 * (lo + hi)) / (2 * np.pi))
    cont = cont - 2 * np.pi * shift
    q = sol.q + 2 * np.pi * np.round((cont - sol.q) / (2 * np.pi))

    problems: list[PathProblem] = []
    off_branch = np.abs(q - cont).max(axis=1) > 0.3
    for i in np.flatnonzero(~sol.converged):
        problems.append(
            PathProblem(int(i), "unreachable", f"no solution: flange {sol.position_error[i]:.3g} mm off")
        )
    for i in np.flatnonzero(sol.converged & (~valid[:, branch] | off_branch)):
        problems.append(
            PathProblem(int(i), "configuration", f"needs another arm configuration than branch {branch}")
        )
    outside = (q < lo) | (q > hi)
    for i in np.flatnonzero(sol.converged & outside.any(axis=1)):
        j = int(np.flatnonzero(outside[i])[0])
        problems.append(
            PathProblem(
                int(i),
                "joint-limit",
                f"joint {j + 1} at {q[i, j]:.4f} rad outside [{lo[j]:.4f}, {hi[j]:.4f}]",
            )
        )
    same_strip = np.concatenate([[False], path.strip[1:] == path.strip[:-1]])
    dq = np.zeros_like(q)
    dq[1:] = np.abs(np.diff(q, axis=0))
    dq[~same_strip] = 0.0
    dt = np.ones(len(q))
    dt[1:] = np.linalg.norm(np.diff(path.points, axis=0), axis=1) / path.feed[:-1]
    speed = dq / np.maximum(dt, 1e-12)[:, None]
    for i in np.flatnonzero(dq.max(axis=1) > max_joint_step):
        j = int(np.argmax(dq[i]))
        problems.append(
            PathProblem(
                int(i), "joint-jump", f"joint {j + 1} moves {dq[i, j]:.3f} rad from the previous waypoint"
            )
        )
    if limits_v is not None:
        for i in np.flatnonzero((speed > limits_v).any(axis=1)):
            j = int(np.argmax(speed[i] / limits_v))
            problems.append(
                PathProblem(
                    int(i), "joint-speed", f"joint {j + 1} needs {speed[i, j]:.3f} rad/s > {limits_v[j]:.3f}"
                )
            )
    problems.sort(key=lambda p: (p.index, PROBLEM_KINDS.index(p.kind)))
    ok = np.ones(len(q), dtype=bool)
    ok[[p.index for p in problems]] = False
    return JointPath(
        q=q,
        T_B_E=targets,
        branch=branch,
        position_error=sol.position_error,
        rotation_error=sol.rotation_error,
        joint_speed=speed,
        ok=ok,
        problems=tuple(problems),
    )
