"""A simple collision model of the cell: oriented boxes against the robot's kinematic skeleton."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array, as_transform
from libcal.cell import CellModel
from libcal.frames import invert, make_transform, transform_points
from libcal.kinematics import link_frames


@dataclass(frozen=True, eq=False)
class Box:
    """An oriented box obstacle: pose ``T_B_box`` (4, 4) in {B}, ``half_extents`` (3,) mm."""

    name: str
    T_B_box: FloatArray
    half_extents: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_B_box", as_transform(self.T_B_box, f"{self.name}.T_B_box"))
        ext = as_array(self.half_extents, (3,), f"{self.name}.half_extents")
        if np.any(ext <= 0):
            raise ValueError(f"{self.name}.half_extents: must be positive, got {ext.tolist()}")
        object.__setattr__(self, "half_extents", ext)

    def contains(self, p_B: FloatArray, margin: float = 0.0) -> np.ndarray:
        """Boolean ``(...)``: points ``(..., 3)`` mm in {B} inside the box grown by ``margin`` mm."""
        local = transform_points(invert(self.T_B_box), p_B)
        return np.asarray(np.all(np.abs(local) <= self.half_extents + margin, axis=-1))


def skeleton_points(cell: CellModel, q: FloatArray, samples_per_segment: int = 12) -> FloatArray:
    """Points along the robot's links and the sphere stem, ``(N, M, 3)`` mm in {B}.

    Each DH row contributes the two segments of the modified-DH chain (``a_{i-1}`` along
    ``x_{i-1}``, then ``d_i`` along ``z_i``); the stem runs from the flange to the sphere centre.
    """
    frames = link_frames(cell.robot, q)
    origins = frames[:, :, :3, 3]
    n = cell.robot.n_joints
    corners = [origins[:, 0]]
    for i in range(n):
        corners.append(origins[:, i] + cell.robot.a[i] * frames[:, i, :3, 0])
        corners.append(origins[:, i + 1])
    corners.append(transform_points(frames[:, -1], cell.c_E))
    chain = np.stack(corners, axis=1)  # (N, K, 3)
    t = np.linspace(0.0, 1.0, samples_per_segment)[None, None, :, None]
    seg = chain[:, :-1, None, :] + t * (chain[:, 1:, None, :] - chain[:, :-1, None, :])
    return np.asarray(seg.reshape(len(q), -1, 3))


def in_collision(
    cell: CellModel, q: FloatArray, obstacles: Sequence[Box], link_radius: float = 120.0
) -> np.ndarray:
    """Boolean ``(N,)``: poses ``q`` ``(N, n)`` rad whose skeleton, grown by ``link_radius`` mm, hits a box.

    The base link (frame 0 to 1) is exempt: it stands where it is mounted.
    """
    samples = 12
    # Drop the first DH row's two segments (a_0, then the base column d_1).
    pts = skeleton_points(cell, q, samples)[:, 2 * samples :]
    hit = np.zeros(len(q), dtype=bool)
    for box in obstacles:
        hit |= box.contains(pts, margin=link_radius).any(axis=1)
    return hit


def seed_cell_obstacles(cell: CellModel) -> tuple[Box, ...]:
    """The obstacles of the seed paper's cell, as boxes in {B}.

    The scanner housing (behind the scanner window, in {S}), the floor 400 mm below the scanner's
    origin, and a belt grinder beside the robot. They are a plausible layout for the simulated
    cell, not a survey of a real one; a real cell passes its own boxes.
    """
    T_B_S = invert(cell.T_S_B)
    housing = Box(
        "scanner_housing",
        T_B_S @ make_transform(np.eye(3), np.array([0.0, 0.0, -110.0])),
        np.array([90.0, 70.0, 110.0]),
    )
    floor_z = float(T_B_S[2, 3]) - 400.0
    floor = Box(
        "floor",
        make_transform(np.eye(3), np.array([0.0, 0.0, floor_z - 50.0])),
        np.array([5000.0, 5000.0, 50.0]),
    )
    grinder = Box(
        "belt_grinder",
        make_transform(np.eye(3), np.array([-1200.0, 1400.0, floor_z + 500.0])),
        np.array([350.0, 250.0, 500.0]),
    )
    return housing, floor, grinder
