"""A robot from a URDF file: the serial revolute chain from a base link to a flange link.

Parsed with the standard library's XML parser (no ROS needed). Fixed joints on the way are folded
into the next joint's origin; the axis lines at the zero reading become modified DH in libcal
(:func:`libcal.kinematics.modified_dh_from_axes`). A chain that is not serial and revolute is
refused naming the joint.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from libcal import FloatArray, RobotModel
from libcal.export import UrdfJoint
from libcal.frames import make_transform, rot_x, rot_y, rot_z
from libcal.kinematics import modified_dh_from_axes
from services.io._errors import DocumentError
from services.io._files import read_user_text

#: Limits given to a ``continuous`` joint (the model needs limits): two turns, rad.
CONTINUOUS_LIMIT = 2 * np.pi


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: FloatArray  # (4, 4) mm
    axis: FloatArray  # (3,)
    limits: tuple[float, float] | None
    mimic: bool


@dataclass(frozen=True)
class UrdfRobot:
    """The robot of a URDF and what was read: joint names, base and flange links, notes."""

    robot: RobotModel
    joints: tuple[str, ...]
    base: str
    flange: str
    notes: tuple[str, ...]


def _floats(path: Path, where: str, text: str | None, default: str) -> FloatArray:
    try:
        values = np.array([float(v) for v in (text if text is not None else default).split()])
    except ValueError:
        raise DocumentError(path, f"{where}: not numbers ({text!r})") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise DocumentError(path, f"{where}: expected three finite numbers, got {text!r}")
    return values


def _origin(path: Path, where: str, el: ET.Element | None) -> FloatArray:
    """The ``<origin xyz rpy>`` transform, metres → mm (URDF: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    if el is None:
        return np.eye(4)
    xyz = _floats(path, f"{where} origin xyz", el.get("xyz"), "0 0 0") * 1000.0
    r, p, y = _floats(path, f"{where} origin rpy", el.get("rpy"), "0 0 0")
    return make_transform(rot_z(y) @ rot_y(p) @ rot_x(r), xyz)


def _joints(path: Path, root: ET.Element) -> dict[str, _Joint]:
    """Every joint by its child link."""
    by_child: dict[str, _Joint] = {}
    for el in root.findall("joint"):
        name = el.get("name", "?")
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None or not parent.get("link") or not child.get("link"):
            raise DocumentError(path, f"joint {name!r}: needs <parent link> and <child link>")
        limit = el.find("limit")
        limits = None
        if limit is not None and limit.get("lower") is not None and limit.get("upper") is not None:
            try:
                limits = (float(limit.get("lower", "")), float(limit.get("upper", "")))
            except ValueError:
                raise DocumentError(path, f"joint {name!r}: limit lower/upper are not numbers") from None
        axis_el = el.find("axis")
        axis = _floats(path, f"joint {name!r} axis", None if axis_el is None else axis_el.get("xyz"), "1 0 0")
        joint = _Joint(
            name=name,
            kind=el.get("type", ""),
            parent=str(parent.get("link")),
            child=str(child.get("link")),
            origin=_origin(path, f"joint {name!r}", el.find("origin")),
            axis=axis,
            limits=limits,
            mimic=el.find("mimic") is not None,
        )
        if joint.child in by_child:
            raise DocumentError(path, f"link {joint.child!r} is the child of two joints; not a tree")
        by_child[joint.child] = joint
    return by_child


def _default_tip(path: Path, by_child: dict[str, _Joint], base: str) -> str:
    """The leaf link below ``base`` that every movable joint leads to (down fixed joints after the
    last movable one, as far as they go without a fork)."""
    children: dict[str, list[_Joint]] = {}
    for j in by_child.values():
        children.setdefault(j.parent, []).append(j)
    link = base
    while children.get(link):
        nexts = children[link]
        movable = [j for j in nexts if j.kind != "fixed" or _moves_below(j.child, children)]
        if len(movable) > 1:
            raise DocumentError(
                path,
                f"link {link!r} branches into joints {', '.join(repr(j.name) for j in movable)}: "
                "not a serial chain; give --tip LINK to pick the branch",
            )
        if not movable and len(nexts) > 1:
            leaves = ", ".join(j.child for j in nexts)
            raise DocumentError(path, f"several flange candidates below {link!r} ({leaves}); give --tip LINK")
        link = (movable or nexts)[0].child
    return link


def _moves_below(link: str, children: dict[str, list[_Joint]]) -> bool:
    return any(j.kind != "fixed" or _moves_below(j.child, children) for j in children.get(link, []))


def _path(path: Path, by_child: dict[str, _Joint], base: str, tip: str) -> list[_Joint]:
    """The joints from ``base`` down to ``tip``."""
    chain: list[_Joint] = []
    link = tip
    while link != base:
        if link not in by_child:
            raise DocumentError(path, f"link {tip!r} is not below the base link {base!r}")
        chain.append(by_child[link])
        link = by_child[link].parent
    return chain[::-1]


def parse_urdf_robot(text: str, path: Path, base: str | None = None, tip: str | None = None) -> UrdfRobot:
    """The modified-DH robot of the URDF ``text`` between links ``base`` (default: the root) and
    ``tip`` (default: the leaf the movable joints lead to).

    Raises
    ------
    DocumentError
        Naming the joint or link: not XML, not a tree, a branch of movable joints, a prismatic /
        planar / floating joint or a mimic joint, a revolute joint without limits, or a link that
        modified DH cannot write (the message says why).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise DocumentError(path, f"not valid XML ({exc})") from None
    if root.tag != "robot":
        raise DocumentError(path, f"not a URDF: the root element is <{root.tag}>, not <robot>")
    by_child = _joints(path, root)
    links = {el.get("name") for el in root.findall("link")}
    roots = sorted(str(lk) for lk in links if lk not in by_child)
    if base is None:
        if len(roots) != 1:
            raise DocumentError(path, f"expected one root link, found {roots}; give --base LINK")
        base = roots[0]
    tip = tip or _default_tip(path, by_child, base)
    chain = _path(path, by_child, base, tip)
    T = np.eye(4)
    points, axes, names, limits, notes = [], [], [], [], []
    for j in chain:
        T = T @ j.origin
        if j.kind == "fixed":
            continue
        if j.mimic:
            raise DocumentError(path, f"joint {j.name!r}: a mimic joint is not an independent axis")
        if j.kind not in ("revolute", "continuous"):
            raise DocumentError(
                path,
                f"joint {j.name!r}: type {j.kind!r}; only revolute (and continuous) joints can be modelled",
            )
        if j.kind == "continuous":
            lo, hi = -CONTINUOUS_LIMIT, CONTINUOUS_LIMIT
            notes.append(f"joint {j.name!r} is continuous: limits set to ±{np.degrees(CONTINUOUS_LIMIT):g}°")
        elif j.limits is None:
            raise DocumentError(path, f"joint {j.name!r}: a revolute joint needs <limit lower upper>")
        else:
            lo, hi = j.limits
        if np.linalg.norm(j.axis) < 1e-12:
            raise DocumentError(path, f"joint {j.name!r}: axis is zero")
        points.append(T[:3, 3].copy())
        axes.append(T[:3, :3] @ j.axis)
        names.append(j.name)
        limits.append((lo, hi))
    if not names:
        raise DocumentError(path, f"no movable joint between {base!r} and {tip!r}")
    try:
        m = modified_dh_from_axes(np.array(points), np.array(axes), T, names)
        robot = RobotModel(
            name=str(root.get("name") or "robot"),
            a=m.a,
            alpha=m.alpha,
            d=m.d,
            theta_offset=m.theta_offset,
            joint_limits=np.array(limits),
            direction=m.direction,
        )
    except ValueError as exc:
        raise DocumentError(path, str(exc)) from exc
    return UrdfRobot(robot, tuple(names), base, tip, tuple(notes))


def read_urdf_robot(path: Path, base: str | None = None, tip: str | None = None) -> UrdfRobot:
    """:func:`parse_urdf_robot` of the file ``path``."""
    text = read_user_text(path, "utf-8")
    return parse_urdf_robot(text, path, base, tip)


@dataclass(frozen=True)
class UrdfChain:
    """The revolute joints of a URDF from its base link out (for a calibration overlay).

    Attributes
    ----------
    joints : the joints (origins in mm, axes, the package's limits).
    parents, children : the links each joint connects.
    base, tip : the chain's first and last link.
    """

    joints: tuple[UrdfJoint, ...]
    parents: tuple[str, ...]
    children: tuple[str, ...]
    base: str
    tip: str


def _limit(path: Path, el: ET.Element | None, name: str) -> tuple[float, float, float, float]:
    if el is None or el.get("lower") is None or el.get("upper") is None:
        raise DocumentError(path, f"joint {name!r}: a revolute joint needs <limit lower upper>")
    try:
        return (
            float(el.get("lower", "")),
            float(el.get("upper", "")),
            float(el.get("effort", "0")),
            float(el.get("velocity", "0")),
        )
    except ValueError:
        raise DocumentError(path, f"joint {name!r}: limit attributes are not numbers") from None


def parse_urdf_chain(text: str, path: Path, base: str | None = None, tip: str | None = None) -> UrdfChain:
    """The consecutive revolute joints of the URDF ``text`` from ``base`` (default: the root) to
    ``tip`` (default: the leaf the movable joints lead to); fixed joints may follow the last one.

    Raises
    ------
    DocumentError
        As :func:`parse_urdf_robot`, and for a fixed joint before or between the revolute joints
        (the overlay replaces the origins of the revolute joints only), naming it.
    """
    parse_urdf_robot(text, path, base, tip)  # the same checks: XML, tree, serial, revolute, limits
    root = ET.fromstring(text)
    by_child = _joints(path, root)
    elements = {el.get("name"): el for el in root.findall("joint")}
    if base is None:
        links = {el.get("name") for el in root.findall("link")}
        base = next(str(lk) for lk in links if lk not in by_child)
    tip = tip or _default_tip(path, by_child, base)
    chain = _path(path, by_child, base, tip)
    movable = [k for k, j in enumerate(chain) if j.kind != "fixed"]
    for k in range(movable[-1]):
        if chain[k].kind == "fixed":
            raise DocumentError(
                path,
                f"joint {chain[k].name!r}: a fixed joint before the last revolute one; the overlay "
                "replaces revolute origins only (fold it into the next joint's origin)",
            )
    joints = tuple(
        UrdfJoint(j.name, j.origin, j.axis, _limit(path, elements[j.name].find("limit"), j.name))
        for j in chain[: movable[-1] + 1]
    )
    kept = chain[: movable[-1] + 1]
    return UrdfChain(joints, tuple(j.parent for j in kept), tuple(j.child for j in kept), base, tip)


def read_urdf_chain(path: Path, base: str | None = None, tip: str | None = None) -> UrdfChain:
    """:func:`parse_urdf_chain` of the file ``path``."""
    text = read_user_text(path, "utf-8")
    return parse_urdf_chain(text, path, base, tip)
