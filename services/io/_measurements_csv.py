"""Measurements from what a user has: a CSV/TSV of joint readings and sphere centres → a dataset.

Columns are found by header, case-insensitive, in any order (``.csv``: commas, ``.tsv``: tabs):

=====================================  =========================================================
``id``                                 observation name (optional; default ``p000``, ``p001``, …)
``q1..qn`` or ``j1..jn`` or ``a1..an``  joint readings as the controller reports them (one family)
``x, y, z``                            measured sphere centre in the scanner frame {S}
``flange_x, flange_y, flange_z``       the controller's nominal flange position in {B} (optional)
``flange_qx, flange_qy, flange_qz,     its orientation as a quaternion (x, y, z, w), or
flange_qw``
``flange_q1 … flange_q4``              as an ABB quaternion (w, x, y, z), or
``flange_a, flange_b, flange_c``       as KUKA A, B, C (degrees, Z-Y'-X''), or
``flange_w, flange_p, flange_r``       as FANUC W, P, R (degrees, fixed X-Y-Z)
``sigma`` or ``sigma_x, sigma_y,       per-row centre σ (one for all axes, or per axis of {S});
sigma_z``                              the dataset's ``centre_cov`` is then diag(σ²)
=====================================  =========================================================

Units: joint readings in rad and lengths in mm unless declared — by the caller's flag
(``angle_unit``, ``length_unit``) or by a header suffix (``q1_deg``, ``q1_rad``, ``x_mm``,
``x_m``, ``sigma_mm``). A suffix that contradicts the flag is refused, as is a suffix of the wrong
kind (``q1_mm``). KUKA and FANUC angles are degrees, as those controllers give them (a ``_deg``
suffix is allowed, ``_rad`` refused). Other columns are listed as ignored.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from libcal import FloatArray, RobotModel
from libcal.identification import Observations
from services.io._dataset import CalibrationData, check_plausible, default_ids
from services.io._errors import DocumentError
from services.io._files import read_user_text
from services.io._flange_poses import FlangeConvention, flange_poses
from services.io._targets import QUATERNION_NORM_TOL

AngleUnit = Literal["rad", "deg"]
LengthUnit = Literal["mm", "m"]

#: File suffix → delimiter.
DELIMITERS = {".csv": ",", ".tsv": "\t"}
_ANGLE_SCALE = {"rad": 1.0, "deg": np.pi / 180.0}
_LENGTH_SCALE = {"mm": 1.0, "m": 1000.0}
_SUFFIX = re.compile(r"^(?P<base>.+?)_(?P<unit>deg|rad|mm|m)$")
_JOINT = re.compile(r"^(?P<family>[qja])(?P<index>[1-9][0-9]*)$")
#: Orientation convention → its columns, in the order of the conversion's input.
ORIENTATION_COLUMNS: Mapping[FlangeConvention, tuple[str, ...]] = {
    "quaternion": ("flange_qx", "flange_qy", "flange_qz", "flange_qw"),
    "abb-quaternion": ("flange_q1", "flange_q2", "flange_q3", "flange_q4"),
    "kuka-abc": ("flange_a", "flange_b", "flange_c"),
    "fanuc-wpr": ("flange_w", "flange_p", "flange_r"),
}
_CENTRE = ("x", "y", "z")
_FLANGE = ("flange_x", "flange_y", "flange_z")
_SIGMAS = ("sigma_x", "sigma_y", "sigma_z")
_DEGREE_CONVENTIONS = ("kuka-abc", "fanuc-wpr")
_LENGTH_MEANING = {
    **{c: f"centre {c} in {{S}}" for c in _CENTRE},
    **{c: f"flange {c[-1]} in {{B}}" for c in _FLANGE},
    **{c: f"centre σ {c[-1]} in {{S}}" for c in _SIGMAS},
    "sigma": "centre σ per axis",
}

#: How to fix each implausible finding in a CSV import.
CSV_FIXES: Mapping[str, str] = {
    "degrees-as-radians": "declare the unit: --angle-unit deg, or a _deg header suffix such as q1_deg",
    "out-of-limits": "is --robot the robot these readings belong to (its joint limits, directions and "
    "zero offsets as the controller counts them)? are the joint columns in the right order?",
    "metres-as-mm": "declare the unit: --length-unit m, or an _m header suffix such as x_m",
}


@dataclass(frozen=True)
class ColumnUse:
    """What one CSV column was taken for.

    Attributes
    ----------
    column : the header as written.
    meaning : e.g. ``"joint reading q1"``, ``"centre x in {S}"``, ``"ignored"``.
    unit : the unit the values were read in (``""`` for none).
    low, high : range of the values as written (None for text or ignored columns).
    """

    column: str
    meaning: str
    unit: str
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True)
class MeasurementImport:
    """A CSV read into a dataset, and what was understood of it.

    Attributes
    ----------
    data : the dataset's libcal objects (readings rad, lengths mm).
    columns : every column, in file order, with its meaning, unit and range.
    lines : the file line of each observation (N,).
    flange : the orientation convention of the flange columns, or None.
    covariance : ``"none"``, ``"sigma"`` or ``"sigma per axis"``.
    """

    data: CalibrationData
    columns: tuple[ColumnUse, ...]
    lines: tuple[int, ...]
    flange: FlangeConvention | None
    covariance: str

    def summary(self) -> dict[str, Any]:
        """What was understood, as JSON data."""
        return {
            "poses": self.data.observations.n,
            "robot": self.data.robot.name,
            "joints": self.data.robot.n_joints,
            "sphere_diameter_mm": self.data.sphere_diameter,
            "flange_orientation": self.flange,
            "covariance": self.covariance,
            "columns": [
                {"column": c.column, "meaning": c.meaning, "unit": c.unit, "min": c.low, "max": c.high}
                for c in self.columns
            ],
        }


@dataclass(frozen=True)
class _Header:
    """A parsed header: column index by base name, and the unit each column declares."""

    index: dict[str, int]
    suffix: dict[str, str | None]
    raw: list[str]


def _parse_header(path: Path, raw: list[str]) -> _Header:
    index: dict[str, int] = {}
    suffix: dict[str, str | None] = {}
    for k, text in enumerate(raw):
        name = text.strip().lower()
        m = _SUFFIX.match(name)
        base, unit = (m["base"], m["unit"]) if m else (name, None)
        if base in index:
            raise DocumentError(path, f"line 1, column {text.strip()!r}: {base!r} is given twice")
        index[base], suffix[base] = k, unit
    return _Header(index, suffix, [t.strip() for t in raw])


def _unit(path: Path, header: _Header, base: str, kind: str, flag: str | None, default: str) -> str:
    """The unit of column ``base`` of ``kind`` (angle / length / degrees / none), checked."""
    given = header.suffix[base]
    column = header.raw[header.index[base]]
    allowed = {"angle": ("deg", "rad"), "length": ("mm", "m"), "degrees": ("deg",), "none": ()}[kind]
    if given is not None and given not in allowed:
        what = {"angle": "an angle", "length": "a length", "degrees": "in degrees", "none": "without unit"}
        raise DocumentError(
            path, f"line 1, column {column!r}: unit suffix _{given} on a column that is {what[kind]}"
        )
    if given is not None and flag is not None and given != flag:
        option = "--angle-unit" if kind == "angle" else "--length-unit"
        raise DocumentError(
            path, f"line 1, column {column!r}: the header says {given}, {option} says {flag}; give one"
        )
    return given or flag or default


def _joint_columns(path: Path, header: _Header, n: int) -> list[str]:
    families: dict[str, dict[int, str]] = {}
    for base in header.index:
        m = _JOINT.match(base)
        if m:
            families.setdefault(m["family"], {})[int(m["index"])] = base
    if not families:
        raise DocumentError(path, f"line 1: no joint columns (q1..q{n}, j1..j{n} or a1..a{n})")
    if len(families) > 1:
        names = ", ".join(f"{f}1.." for f in sorted(families))
        raise DocumentError(path, f"line 1: joint columns of several families ({names}); use one")
    ((family, cols),) = families.items()
    indices = sorted(cols)
    if indices != list(range(1, len(indices) + 1)):
        raise DocumentError(
            path, f"line 1: joint columns {family}{indices} are not {family}1..{family}{len(indices)}"
        )
    if len(indices) != n:
        raise DocumentError(
            path,
            f"line 1: the robot has {n} joints, the file gives {len(indices)} readings "
            f"({family}1..{family}{len(indices)})",
        )
    return [cols[i] for i in indices]


def _present(path: Path, header: _Header, names: Sequence[str], what: str) -> bool:
    """All of ``names`` are columns (True), none is (False), or refuse a partial set."""
    have = [c for c in names if c in header.index]
    if have and len(have) != len(names):
        missing = [c for c in names if c not in header.index]
        raise DocumentError(
            path, f"line 1: {what} needs columns {', '.join(names)}; missing {', '.join(missing)}"
        )
    return bool(have)


def _orientation(path: Path, header: _Header) -> FlangeConvention | None:
    found = [conv for conv, cols in ORIENTATION_COLUMNS.items() if _present(path, header, cols, conv)]
    if len(found) > 1:
        raise DocumentError(path, f"line 1: flange orientation given twice ({', '.join(found)}); give one")
    return found[0] if found else None


def _number(path: Path, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DocumentError(path, f"line {line}, column {column!r}: not a number ({text!r})") from None
    if not np.isfinite(value):
        raise DocumentError(path, f"line {line}, column {column!r}: not finite ({text!r})")
    return value


def _rows(path: Path, text: str, delimiter: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    try:
        raw = next(reader)
    except StopIteration:
        raise DocumentError(path, "line 1: empty file, expected a header") from None
    rows: list[tuple[int, list[str]]] = []
    for fields in reader:
        if not any(f.strip() for f in fields):
            continue
        if len(fields) != len(raw):
            raise DocumentError(
                path, f"line {reader.line_num}: {len(fields)} fields, the header has {len(raw)}"
            )
        rows.append((reader.line_num, [f.strip() for f in fields]))
    if not rows:
        raise DocumentError(path, "no data rows below the header")
    return raw, rows


@dataclass(frozen=True)
class _Layout:
    """What each column is: the joint and σ columns, the flange convention, and per column its
    meaning, unit and scale to rad / mm."""

    joints: list[str]
    convention: FlangeConvention | None
    sigmas: list[str]
    meaning: dict[str, tuple[str, str, float]]


def _layout(
    path: Path, header: _Header, n: int, angle_unit: AngleUnit | None, length_unit: LengthUnit | None
) -> _Layout:
    """The columns' meanings, units and scales, every header rule checked (line 1)."""
    joints = _joint_columns(path, header, n)
    for c in _CENTRE:
        if c not in header.index:
            raise DocumentError(path, f"line 1: missing column {c!r} (the sphere centre x, y, z in {{S}})")
    convention = _orientation(path, header)
    has_flange = _present(path, header, _FLANGE, "the flange position")
    if has_flange and convention is None:
        raise DocumentError(
            path,
            "line 1: the flange pose needs an orientation "
            "(flange_qx.., flange_q1.., flange_a.. or flange_w..)",
        )
    if convention is not None and not has_flange:
        raise DocumentError(path, f"line 1: the flange orientation needs the position {', '.join(_FLANGE)}")
    per_axis = _present(path, header, _SIGMAS, "per-axis σ")
    if per_axis and "sigma" in header.index:
        raise DocumentError(path, "line 1: give sigma or sigma_x, sigma_y, sigma_z, not both")
    sigmas = list(_SIGMAS) if per_axis else (["sigma"] if "sigma" in header.index else [])
    meaning: dict[str, tuple[str, str, float]] = {}
    for j, base in enumerate(joints):
        unit = _unit(path, header, base, "angle", angle_unit, "rad")
        meaning[base] = (f"joint reading q{j + 1}", unit, _ANGLE_SCALE[unit])
    for base in [*_CENTRE, *(_FLANGE if has_flange else ()), *sigmas]:
        unit = _unit(path, header, base, "length", length_unit, "mm")
        meaning[base] = (_LENGTH_MEANING[base], unit, _LENGTH_SCALE[unit])
    if convention is not None:
        kind = "degrees" if convention in _DEGREE_CONVENTIONS else "none"
        for base in ORIENTATION_COLUMNS[convention]:
            unit = _unit(path, header, base, kind, None, "deg" if kind == "degrees" else "")
            meaning[base] = (f"flange orientation {base[7:]} ({convention})", unit, 1.0)
    if "id" in header.index:
        _unit(path, header, "id", "none", None, "")
    return _Layout(joints, convention, sigmas, meaning)


def _ids(path: Path, header: _Header, rows: list[tuple[int, list[str]]]) -> tuple[str, ...]:
    """The observation ids: the ``id`` column (empty cells defaulted), each used once."""
    ids = default_ids("p", len(rows))
    if "id" not in header.index:
        return ids
    col = header.index["id"]
    ids = tuple(r[col] or ids[k] for k, (_, r) in enumerate(rows))
    seen: dict[str, int] = {}
    for (line, _), name in zip(rows, ids, strict=True):
        if name in seen:
            raise DocumentError(path, f"line {line}, column 'id': {name!r} is used on line {seen[name]} too")
        seen[name] = line
    return ids


def _flange(
    path: Path, header: _Header, layout: _Layout, values: dict[str, FloatArray], lines: tuple[int, ...]
) -> FloatArray | None:
    """The controller's flange poses ``(N, 4, 4)`` in {B}, mm, or None without flange columns."""
    if layout.convention is None:
        return None
    cols = ORIENTATION_COLUMNS[layout.convention]
    orient = np.stack([values[c] for c in cols], axis=1)
    if orient.shape[1] == 4:
        norm = np.linalg.norm(orient, axis=1)
        bad = np.flatnonzero(np.abs(norm - 1.0) > QUATERNION_NORM_TOL)
        if bad.size:
            names = ", ".join(header.raw[header.index[c]] for c in cols)
            raise DocumentError(
                path,
                f"line {lines[bad[0]]}, columns {names}: quaternion norm {norm[bad[0]]:.6g} is not 1 "
                f"(±{QUATERNION_NORM_TOL})",
            )
    return flange_poses(np.stack([values[c] for c in _FLANGE], axis=1), orient, layout.convention)


def _uses(header: _Header, layout: _Layout, rows: list[tuple[int, list[str]]]) -> tuple[ColumnUse, ...]:
    """Every column in file order: its meaning, unit and range as written."""
    base_of = {i: b for b, i in header.index.items()}
    uses = []
    for k, text in enumerate(header.raw):
        base = base_of.get(k, "")
        if base == "id":
            uses.append(ColumnUse(text, "observation id", ""))
        elif base in layout.meaning:
            what, unit, _ = layout.meaning[base]
            col = np.array([float(r[k]) for _, r in rows])
            uses.append(ColumnUse(text, what, unit, float(col.min()), float(col.max())))
        else:
            uses.append(ColumnUse(text, "ignored (not a known column)", ""))
    return tuple(uses)


def read_measurements(
    path: Path,
    robot: RobotModel,
    *,
    angle_unit: AngleUnit | None = None,
    length_unit: LengthUnit | None = None,
    sphere_diameter: float = 60.0,
    delimiter: str | None = None,
) -> MeasurementImport:
    """Read the measurement CSV/TSV ``path`` (layout in the module docstring) for ``robot``.

    Parameters
    ----------
    path : the file; its suffix (``.csv``, ``.tsv``) gives the delimiter unless ``delimiter`` does.
    robot : the nominal robot model the controller uses (its joint count is the file's).
    angle_unit, length_unit : declared units of the joint readings and lengths; None: the header
        suffix, else rad and mm.
    sphere_diameter : criterion sphere, mm.

    The readings and centres are not judged here: :func:`check_measurements` does that.

    Raises
    ------
    DocumentError
        Naming the file, the line and the column: unreadable file, unknown suffix, a missing or
        doubled column, a unit conflict, a value that is not a finite number, a σ ≤ 0, a
        quaternion not of unit norm, a joint count other than the robot's.
    ValueError
        A sphere diameter ≤ 0.
    """
    if sphere_diameter <= 0:
        raise ValueError(f"sphere_diameter: must be positive mm, got {sphere_diameter}")
    if delimiter is None:
        if path.suffix.lower() not in DELIMITERS:
            raise DocumentError(path, f"unknown suffix {path.suffix!r}: expected .csv or .tsv")
        delimiter = DELIMITERS[path.suffix.lower()]
    text = read_user_text(path)
    raw, rows = _rows(path, text, delimiter)
    header = _parse_header(path, raw)
    layout = _layout(path, header, robot.n_joints, angle_unit, length_unit)
    values: dict[str, FloatArray] = {}
    for base, (_, _, scale) in layout.meaning.items():
        col, name = header.index[base], header.raw[header.index[base]]
        values[base] = np.array([_number(path, line, name, r[col]) for line, r in rows]) * scale
    lines = tuple(line for line, _ in rows)
    for base in layout.sigmas:
        bad = np.flatnonzero(values[base] <= 0)
        if bad.size:
            column = header.raw[header.index[base]]
            raise DocumentError(path, f"line {lines[bad[0]]}, column {column!r}: σ must be positive")
    cov = None
    if layout.sigmas:
        sigma = np.stack([values[c] for c in layout.sigmas], axis=1) * np.ones((1, 3))
        cov = np.einsum("ni,ij->nij", sigma**2, np.eye(3))
    data = CalibrationData(
        robot=robot,
        observations=Observations(
            np.stack([values[c] for c in layout.joints], axis=1),
            np.stack([values[c] for c in _CENTRE], axis=1),
            cov,
        ),
        ids=_ids(path, header, rows),
        sphere_diameter=sphere_diameter,
        T_B_E=_flange(path, header, layout, values, lines),
        metadata={"source": "grindcell dataset import"},
    )
    covariance = {0: "none", 1: "sigma", 3: "sigma per axis"}[len(layout.sigmas)]
    return MeasurementImport(data, _uses(header, layout, rows), lines, layout.convention, covariance)


def check_measurements(path: Path, imported: MeasurementImport) -> None:
    """Refuse implausible readings or centres of an import (:func:`check_plausible`), naming the
    observation, its file line and the joint, with the CSV's fix (a unit flag or header suffix).

    Raises
    ------
    DocumentError
        Naming the file and every finding.
    """
    data = imported.data
    labels = [f"{i!r} (line {line})" for i, line in zip(data.ids, imported.lines, strict=True)]
    try:
        check_plausible(data.robot, data.observations.q, data.observations.centres_S, labels, CSV_FIXES)
    except ValueError as exc:
        raise DocumentError(path, str(exc)) from None
