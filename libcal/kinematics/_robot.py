"""The robot model: a modified Denavit–Hartenberg table (seed eq. 6), Hayati tilts, joint limits."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array

#: The four modified-DH quantities of a row, in the order of the paper's Δq (eq. 5).
DH_QUANTITIES: tuple[str, ...] = ("a", "alpha", "d", "theta")

#: A row i ≥ 2 whose twist |α_{i-1}| is below this (rad) joins two (nearly) parallel axes and
#: carries a Hayati tilt β_{i-1}: 1e-3 rad, so a calibrated α (errors of 1e-5–1e-4 rad) keeps it.
PARALLEL_TWIST_TOL = 1e-3


def _tilt_rows(alpha: FloatArray, beta: FloatArray) -> tuple[int, ...]:
    """Rows (0-based, ≥ 1) of nearly parallel consecutive axes, or with a tilt already set."""
    return tuple(int(i) for i in range(1, len(alpha)) if abs(alpha[i]) < PARALLEL_TWIST_TOL or beta[i] != 0.0)


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A serial robot in modified DH with Hayati tilts:
    ``T_{i-1,i} = Tx(a_{i-1}) Rx(α_{i-1}) Ry(β_{i-1}) Tz(d_i) Rz(θ_i)``.

    Row ``i`` (1-based, as in the paper's Table I) holds ``a_{i-1}`` (mm), ``α_{i-1}`` (rad),
    ``d_i`` (mm) and ``θ_i``'s offset (rad): the joint angle is
    ``θ_i = direction_i · q_i + theta_offset_i`` where ``q_i`` is the controller's reading and
    ``direction_i`` is +1 where the controller counts about the model's ``z_i`` axis, −1 where it
    counts the other way (KUKA's A1, A4, A6). ``joint_limits`` (n, 2) bound the readings ``q``.

    ``β_{i-1}`` (Hayati & Mirmirani 1985) tilts axis ``z_i`` about the ``y`` axis of frame i-1
    after its twist — the one direction modified DH cannot reach when ``z_{i-1} ∥ z_i`` (the
    common normal is then anywhere, and a small tilt about it is α, but one about its
    perpendicular has no parameter). Only the :attr:`tilt_rows` carry one (default: rows 2..n
    whose ``|α_{i-1}| <`` :data:`PARALLEL_TWIST_TOL`, and any row given a nonzero β); β = 0
    everywhere is plain modified DH. With ``α_{i-1} = 0`` the origin of frame i is
    ``(a + d·sin β, 0, d·cos β)`` in frame i-1, a combination of ``a_{i-1}`` and ``d_{i-1}``
    (which moves frame i-1 along the same ``z``): so ``d_i`` stays the redundant one of the pair,
    whatever β, as in Hayati's model.

    Attributes
    ----------
    name : str
    a, alpha, d, theta_offset : (n,) float arrays, mm / rad.
    beta : (n,) float array, rad; empty (the default) means 0 in every row.
    tilt_rows : 0-based rows that carry a β parameter; None (the default) takes the rule above.
    joint_limits : (n, 2) float array, rad, ``[lower, upper]`` per joint reading.
    description : str
    metadata : mapping, e.g. ``source``, ``repeatability_mm``, ``reach_mm``.
    direction : (n,) float array of ±1; empty (the default) means +1 for every joint.
    """

    name: str
    a: FloatArray
    alpha: FloatArray
    d: FloatArray
    theta_offset: FloatArray
    joint_limits: FloatArray
    description: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    direction: FloatArray = field(default_factory=lambda: np.ones(0))
    beta: FloatArray = field(default_factory=lambda: np.zeros(0))
    tilt_rows: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        n = np.asarray(self.a).shape[0] if np.ndim(self.a) == 1 else -1
        if n < 1:
            raise ValueError(f"robot {self.name!r}: field 'a' must be a 1-D array of link lengths")
        for key in DH_QUANTITIES[1:3]:
            object.__setattr__(self, key, as_array(getattr(self, key), (n,), key))
        object.__setattr__(self, "a", as_array(self.a, (n,), "a"))
        object.__setattr__(self, "theta_offset", as_array(self.theta_offset, (n,), "theta_offset"))
        limits = as_array(self.joint_limits, (n, 2), "joint_limits")
        if np.any(limits[:, 0] >= limits[:, 1]):
            raise ValueError("joint_limits: every lower limit must be below its upper limit")
        object.__setattr__(self, "joint_limits", limits)
        direction = (
            np.ones(n) if np.size(self.direction) == 0 else as_array(self.direction, (n,), "direction")
        )
        bad = np.flatnonzero(np.abs(direction) != 1.0)
        if bad.size:
            raise ValueError(
                f"direction: joint {bad[0] + 1} has {float(direction[bad[0]]):g}; "
                "each direction must be +1 or -1"
            )
        object.__setattr__(self, "direction", direction)
        beta = np.zeros(n) if np.size(self.beta) == 0 else as_array(self.beta, (n,), "beta")
        object.__setattr__(self, "beta", beta)
        rows = (
            _tilt_rows(self.alpha, beta) if self.tilt_rows is None else tuple(int(i) for i in self.tilt_rows)
        )
        if any(not 1 <= i < n for i in rows) or len(set(rows)) != len(rows):
            raise ValueError(
                f"tilt_rows: {rows} must be distinct rows 1..{n - 1} (0-based; row 0 is the base)"
            )
        untilted = [i for i in np.flatnonzero(beta) if i not in rows]
        if untilted:
            raise ValueError(
                f"beta: row {untilted[0] + 1} has a tilt {float(beta[untilted[0]]):g} rad "
                "but is not a tilt row"
            )
        object.__setattr__(self, "tilt_rows", tuple(sorted(rows)))
        arrays = (self.a, self.alpha, self.d, self.theta_offset, self.joint_limits, self.direction, beta)
        for arr in arrays:
            arr.setflags(write=False)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.a.shape[0])

    def joint_angles(self, q: FloatArray) -> FloatArray:
        """Model angles ``θ = direction · q + theta_offset`` (..., n) rad of readings ``q`` (..., n) rad."""
        return np.asarray(self.direction * np.asarray(q, dtype=np.float64) + self.theta_offset)

    def joint_readings(self, theta: FloatArray) -> FloatArray:
        """Controller readings ``q = direction · (θ − theta_offset)`` ``(..., n)`` rad of angles θ."""
        return np.asarray(self.direction * (np.asarray(theta, dtype=np.float64) - self.theta_offset))

    @property
    def dh_params(self) -> FloatArray:
        """The DH table as a vector ``(4n,)`` in the order of the paper's Δq (eq. 5).

        ``[a_0..a_{n-1}, α_0..α_{n-1}, d_1..d_n, θoff_1..θoff_n]``, mm and rad.
        """
        return np.concatenate([self.a, self.alpha, self.d, self.theta_offset])

    @property
    def n_kinematic(self) -> int:
        """Length ``4n + t`` of :attr:`kinematic_params` (t = number of :attr:`tilt_rows`)."""
        return 4 * self.n_joints + len(self.tilt_rows or ())

    @property
    def kinematic_params(self) -> FloatArray:
        """Every geometric parameter ``(4n + t,)``: :attr:`dh_params`, then β of the tilt rows, rad."""
        return np.concatenate([self.dh_params, self.beta[list(self.tilt_rows or ())]])

    def with_dh_params(self, params: FloatArray) -> RobotModel:
        """A copy with the DH vector ``params`` ``(4n,)`` (same order as :attr:`dh_params`), β kept."""
        n = self.n_joints
        p = as_array(params, (4 * n,), "params")
        return self._copy(p, self.beta, checked=True)

    def _copy(self, p: FloatArray, beta: FloatArray, *, checked: bool = False) -> RobotModel:
        """This robot with the DH vector ``p`` (4n,) and tilts ``beta`` (n,).

        ``checked``: ``p`` and ``beta`` are finite float arrays of those shapes and ``beta`` is
        zero off the tilt rows, so the new model skips :meth:`__post_init__` (every solver
        iteration updates the robot: the checks cost more than the kinematics of 80 poses).
        """
        n = self.n_joints
        fields: dict[str, Any] = {
            "name": self.name,
            "a": p[:n],
            "alpha": p[n : 2 * n],
            "d": p[2 * n : 3 * n],
            "theta_offset": p[3 * n : 4 * n],
            "joint_limits": self.joint_limits,
            "description": self.description,
            "metadata": self.metadata,
            "direction": self.direction,
            "beta": beta,
            "tilt_rows": self.tilt_rows,
        }
        if not checked:
            return RobotModel(**fields)
        new = object.__new__(RobotModel)
        for key, value in fields.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(new, key, value)
        return new

    def with_kinematic_params(self, params: FloatArray) -> RobotModel:
        """A copy with every geometric parameter ``params`` ``(4n + t,)`` (:attr:`kinematic_params` order)."""
        p = as_array(params, (self.n_kinematic,), "params")
        beta = np.zeros(self.n_joints)
        beta[list(self.tilt_rows or ())] = p[4 * self.n_joints :]
        return self._copy(p, beta, checked=True)

    def with_errors(self, delta: FloatArray) -> RobotModel:
        """A copy with DH errors ``delta`` ``(4n,)`` added (mm / rad, :attr:`dh_params` order), β kept."""
        return self.with_dh_params(self.dh_params + as_array(delta, (4 * self.n_joints,), "delta"))

    def with_kinematic_errors(self, delta: FloatArray) -> RobotModel:
        """A copy with ``delta`` ``(4n + t,)`` added to :attr:`kinematic_params` (mm / rad)."""
        return self.with_kinematic_params(
            self.kinematic_params + as_array(delta, (self.n_kinematic,), "delta")
        )

    def with_tilts(self, beta: FloatArray) -> RobotModel:
        """A copy with the tilts ``beta`` ``(n,)`` rad (nonzero only in :attr:`tilt_rows`)."""
        return self._copy(self.dh_params, as_array(beta, (self.n_joints,), "beta"))

    def kinematic_parameter_names(self) -> list[str]:
        """Names of :attr:`kinematic_params`: the DH names, then ``beta{i-1}`` of each tilt row i."""
        return [*self.dh_parameter_names(), *(f"beta{i}" for i in self.tilt_rows or ())]

    def dh_parameter_names(self) -> list[str]:
        """Names of the DH vector's entries: ``a0, …, alpha0, …, d1, …, theta1, …``."""
        n = self.n_joints
        return (
            [f"a{i}" for i in range(n)]
            + [f"alpha{i}" for i in range(n)]
            + [f"d{i + 1}" for i in range(n)]
            + [f"theta{i + 1}" for i in range(n)]
        )

    def within_limits(self, q: FloatArray) -> np.ndarray:
        """Boolean ``(N,)``: which joint readings ``q`` ``(N, n)`` rad lie inside the joint limits."""
        q = np.asarray(q, dtype=np.float64)
        return np.asarray(np.all((q >= self.joint_limits[:, 0]) & (q <= self.joint_limits[:, 1]), axis=-1))

    def to_dict(self) -> dict[str, Any]:
        """The model as a plain mapping in the robot-file layout (see ``libcal/robots/*.json``)."""
        rows = [
            {
                "a_mm": float(self.a[i]),
                "alpha_rad": float(self.alpha[i]),
                "d_mm": float(self.d[i]),
                "theta_offset_rad": float(self.theta_offset[i]),
                "q_min_rad": float(self.joint_limits[i, 0]),
                "q_max_rad": float(self.joint_limits[i, 1]),
                "direction": int(self.direction[i]),
                **({"beta_rad": float(self.beta[i])} if self.beta[i] != 0.0 else {}),
            }
            for i in range(self.n_joints)
        ]
        out: dict[str, Any] = {"name": self.name, "convention": "modified-dh", "rows": rows}
        if self.description:
            out["description"] = self.description
        if self.metadata:
            out["metadata"] = dict(self.metadata)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RobotModel:
        """Build a model from the robot-file layout; errors name the offending field."""
        if data.get("convention", "modified-dh") != "modified-dh":
            raise ValueError(f"convention: only 'modified-dh' is supported, got {data.get('convention')!r}")
        rows = data.get("rows")
        if not isinstance(rows, Sequence) or len(rows) == 0:
            raise ValueError("rows: expected a non-empty list of DH rows")
        keys = ("a_mm", "alpha_rad", "d_mm", "theta_offset_rad", "q_min_rad", "q_max_rad")
        table = np.zeros((len(rows), 6))
        direction = np.ones(len(rows))
        beta = np.zeros(len(rows))
        for i, row in enumerate(rows):
            for j, key in enumerate(keys):
                if not isinstance(row, Mapping) or key not in row:
                    raise ValueError(f"rows[{i}].{key}: missing")
                try:
                    table[i, j] = float(row[key])
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"rows[{i}].{key}: not a number ({row[key]!r})") from exc
            sign = row.get("direction", 1)
            if isinstance(sign, bool) or sign not in (1, -1):
                raise ValueError(f"rows[{i}].direction: must be 1 or -1, got {sign!r}")
            direction[i] = float(sign)
            tilt = row.get("beta_rad", 0.0)
            if isinstance(tilt, bool) or not isinstance(tilt, int | float) or not np.isfinite(tilt):
                raise ValueError(f"rows[{i}].beta_rad: not a finite number ({tilt!r})")
            beta[i] = float(tilt)
        return cls(
            name=str(data.get("name", "robot")),
            a=table[:, 0],
            alpha=table[:, 1],
            d=table[:, 2],
            theta_offset=table[:, 3],
            joint_limits=table[:, 4:6],
            description=str(data.get("description", "")),
            metadata=dict(data.get("metadata", {})),
            direction=direction,
            beta=beta,
        )
