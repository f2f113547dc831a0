"""A vendor's DH table as CSV: read at the door, in the user's units, checked row by row.

Columns (found by header, any order): ``a, alpha, d, theta_offset, q_min, q_max`` and optionally
``direction`` (+1 / −1, default +1). Lines starting with ``#`` are comments. Units are declared by
the caller (``--length-unit``, ``--angle-unit``) and converted to mm / rad here, never later.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from libcal import FloatArray
from services.io._errors import DocumentError
from services.io._files import read_user_text

LengthUnit = Literal["mm", "m"]
AngleUnit = Literal["deg", "rad"]
LENGTH_SCALE: dict[str, float] = {"mm": 1.0, "m": 1000.0}
ANGLE_SCALE: dict[str, float] = {"rad": 1.0, "deg": np.pi / 180.0}
TABLE_COLUMNS = ("a", "alpha", "d", "theta_offset", "q_min", "q_max", "direction")
_REQUIRED = TABLE_COLUMNS[:6]
_LENGTHS, _ANGLES = ("a", "d"), ("alpha", "theta_offset", "q_min", "q_max")

TABLE_TEMPLATE = """\
# grindcell robot table: one row per joint, from the base (joint 1) to the flange (joint n).
# Fill in your vendor's DH table, then: grindcell robot new --table THIS.csv -o robot.json \\
#   --name my-robot --convention standard|modified --length-unit mm|m --angle-unit deg|rad --source "..."
#
# Columns (lengths in --length-unit, angles in --angle-unit):
#   a, alpha       standard DH: a_i, alpha_i of row i;  modified DH (Craig): a_{i-1}, alpha_{i-1}
#   d              d_i (along joint i's z axis)
#   theta_offset   the model angle theta_i when the controller shows 0 for joint i
#   q_min, q_max   joint limits as the controller states them (its readings, not theta)
#   direction      +1 if a positive reading turns about the model's z_i axis, -1 if the controller
#                  counts the other way (KUKA: A1, A4, A6). Find it by jogging one axis positive.
# Standard DH: the last row's a and alpha must be 0 (a flange offset goes into the tool).
# Example: the UR10e (standard DH, metres, degrees).
a,alpha,d,theta_offset,q_min,q_max,direction
0,90,0.1807,0,-360,360,1
-0.6127,0,0,0,-360,360,1
-0.57155,0,0,0,-360,360,1
0,90,0.17415,0,-360,360,1
0,-90,0.11985,0,-360,360,1
0,0,0.11655,0,-360,360,1
"""


@dataclass(frozen=True)
class RobotTable:
    """A DH table as typed (``values`` in the user's units) and converted (mm / rad).

    Attributes
    ----------
    a, alpha, d, theta_offset : (n,) mm / rad, in the table's own convention.
    joint_limits : (n, 2) rad, controller readings.
    direction : (n,) ±1.
    length_unit, angle_unit : what the user declared.
    """

    a: FloatArray
    alpha: FloatArray
    d: FloatArray
    theta_offset: FloatArray
    joint_limits: FloatArray
    direction: FloatArray
    length_unit: LengthUnit
    angle_unit: AngleUnit

    @property
    def n_joints(self) -> int:
        """Number of rows (joints)."""
        return len(self.a)


def _header(path: Path, fields: Sequence[str] | None) -> list[str]:
    if not fields:
        raise DocumentError(path, f"no header line; expected columns {', '.join(TABLE_COLUMNS)}")
    names = [f.strip().lower() for f in fields]
    unknown = [f for f in names if f not in TABLE_COLUMNS]
    if unknown:
        raise DocumentError(
            path, f"header: unknown column {unknown[0]!r}; columns are {', '.join(TABLE_COLUMNS)}"
        )
    missing = [c for c in _REQUIRED if c not in names]
    if missing:
        raise DocumentError(
            path, f"header: missing column {missing[0]!r}; columns are {', '.join(TABLE_COLUMNS)}"
        )
    return names


def _cell(path: Path, row: int, column: str, text: str | None) -> float:
    try:
        value = float((text or "").strip())
    except ValueError:
        raise DocumentError(path, f"row {row}, column {column}: not a number ({text!r})") from None
    if not np.isfinite(value):
        raise DocumentError(path, f"row {row}, column {column}: not a finite number ({text!r})")
    return value


def _units_look_wrong(path: Path, t: Mapping[str, FloatArray], length_unit: str, angle_unit: str) -> None:
    """Refuse tables whose numbers contradict the declared units, spelling out the fix."""
    longest = float(np.max(np.abs(np.concatenate([t["a"], t["d"]]))))
    if length_unit == "mm" and 0 < longest < 10.0:
        raise DocumentError(
            path,
            f"lengths: the longest link is {longest:g} mm — that is a robot in metres; use --length-unit m",
        )
    if length_unit == "m" and longest > 50.0:
        raise DocumentError(
            path, f"lengths: the longest link is {longest:g} m — that is a robot in mm; use --length-unit mm"
        )
    twists = np.abs(t["alpha"])
    widest = float(np.max(np.abs(np.concatenate([t["q_min"], t["q_max"]]))))
    if angle_unit == "rad" and (float(np.max(twists)) > 2 * np.pi + 1e-9 or widest > 8 * np.pi):
        raise DocumentError(
            path,
            f"angles: alpha up to {float(np.max(twists)):g} rad, limits up to {widest:g} rad — those are "
            "degrees; use --angle-unit deg",
        )
    if angle_unit == "deg" and np.any(twists > 0) and float(np.max(twists)) < 3.2 and widest < 7.0:
        raise DocumentError(
            path,
            f"angles: alpha at most {float(np.max(twists)):g}° and limits within ±{widest:g}° — those are "
            "radians; use --angle-unit rad",
        )


def parse_robot_table(text: str, path: Path, length_unit: LengthUnit, angle_unit: AngleUnit) -> RobotTable:
    """The table of CSV ``text`` (``path`` names it in errors), converted to mm / rad.

    Raises
    ------
    DocumentError
        Naming the row (1-based, data rows only) and the column: a missing or unknown column, a
        cell that is not a number, ``q_min ≥ q_max``, a direction other than ±1, no rows, or
        numbers that contradict the declared units (the message says which flag to use).
    """
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(io.StringIO("\n".join(lines)))
    names = _header(path, reader.fieldnames)
    reader.fieldnames = names
    cols: dict[str, list[float]] = {c: [] for c in TABLE_COLUMNS}
    for k, record in enumerate(reader, start=1):
        if None in record:
            raise DocumentError(path, f"row {k}: more cells than the header has columns")
        for c in _REQUIRED:
            cols[c].append(_cell(path, k, c, record.get(c)))
        raw = record.get("direction")
        sign = 1.0 if raw is None or not raw.strip() else _cell(path, k, "direction", raw)
        if sign not in (1.0, -1.0):
            raise DocumentError(path, f"row {k}, column direction: must be 1 or -1, got {raw!r}")
        cols["direction"].append(sign)
        if cols["q_min"][-1] >= cols["q_max"][-1]:
            raise DocumentError(
                path, f"row {k}, column q_min: {cols['q_min'][-1]:g} is not below q_max {cols['q_max'][-1]:g}"
            )
    if not cols["a"]:
        raise DocumentError(path, "no rows: one row per joint is needed")
    t = {c: np.asarray(v, dtype=np.float64) for c, v in cols.items()}
    _units_look_wrong(path, t, length_unit, angle_unit)
    ls, ang = LENGTH_SCALE[length_unit], ANGLE_SCALE[angle_unit]
    return RobotTable(
        a=t["a"] * ls,
        alpha=t["alpha"] * ang,
        d=t["d"] * ls,
        theta_offset=t["theta_offset"] * ang,
        joint_limits=np.stack([t["q_min"], t["q_max"]], axis=1) * ang,
        direction=t["direction"],
        length_unit=length_unit,
        angle_unit=angle_unit,
    )


def read_robot_table(path: Path, length_unit: LengthUnit, angle_unit: AngleUnit) -> RobotTable:
    """:func:`parse_robot_table` of the file ``path``; a missing file raises :class:`DocumentError`."""
    text = read_user_text(path)
    return parse_robot_table(text, path, length_unit, angle_unit)
