"""Helpers of the integration tests: free ports, joint targets, the coarse blade settings."""

from __future__ import annotations

from cell_processes import BLADE_MESH, CELL, MODEL_SPACING, joint_targets

from services.cell.ports import free_base_port

__all__ = ["BLADE_MESH", "CELL", "MODEL_SPACING", "free_base_port", "joint_targets"]
