"""Validation of uploads before anything is stored: size, media type, content.

A blade model is a point cloud of the blade's surface in its CAD frame {W} (PLY, PCD, NPY, XYZ or
CSV, mm); a grinding path is a ``grindcell.grinding-path/1`` JSON document of rigid contact frames.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import Request

from services.gateway.api_models import GrindingPathDocument
from services.gateway.problems import ProblemError
from services.io import DocumentError
from services.io.pointclouds import read_cloud

#: Media type → file suffix the point-cloud readers know.
CLOUD_MEDIA_TYPES = {
    "application/vnd.grindcell.ply": ".ply",
    "application/vnd.grindcell.pcd": ".pcd",
    "application/vnd.grindcell.npy": ".npy",
    "text/csv": ".csv",
    "text/plain": ".xyz",
}
#: Orthonormality tolerance of a path frame's rotation.
ROTATION_TOL = 1e-6


def media_type(request: Request) -> str:
    """The request's media type without parameters, lower case."""
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


async def read_limited(request: Request, limit: int) -> bytes:
    """The request body, refused with 413 past ``limit`` bytes (declared or streamed)."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise ProblemError(
            "too-large", 413, f"the upload is {declared} bytes; the limit is {limit}", limit=limit
        )
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise ProblemError(
                "too-large", 413, f"the upload exceeds the limit of {limit} bytes", limit=limit
            )
        chunks.append(chunk)
    if size == 0:
        raise ProblemError("empty-upload", 422, "the upload is empty")
    return b"".join(chunks)


def blade_model_summary(data: bytes, media: str) -> dict[str, Any]:
    """Read ``data`` as a point cloud of type ``media``; its point count and extent (mm).

    Raises the 415 problem for an unknown type and the 422 problem for a file that does not read.
    """
    suffix = CLOUD_MEDIA_TYPES.get(media)
    if suffix is None:
        raise ProblemError(
            "unsupported-media-type",
            415,
            f"blade models are point clouds: send one of {sorted(CLOUD_MEDIA_TYPES)}",
        )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"upload{suffix}"
        path.write_bytes(data)
        try:
            points = read_cloud(path)
        except DocumentError as exc:
            raise ProblemError(
                "invalid-blade-model", 422, f"not a readable {suffix[1:]} point cloud: {exc.problem}"
            ) from None
    lo, hi = points.min(axis=0), points.max(axis=0)
    return {"points": len(points), "min_mm": lo.tolist(), "max_mm": hi.tolist(), "suffix": suffix}


def path_summary(doc: GrindingPathDocument) -> dict[str, Any]:
    """Check every contact frame is rigid; the frame count and the extent of the origins (mm)."""
    T = np.asarray(doc.T_W_P, dtype=float)
    R = T[:, :3, :3]
    err = np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero((err > ROTATION_TOL) | (np.linalg.det(R) <= 0))
    if len(bad):
        raise ProblemError(
            "invalid-path", 422, f"T_W_P[{int(bad[0])}]: the rotation is not orthonormal and proper"
        )
    rows = np.flatnonzero(np.abs(T[:, 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > 0)
    if len(rows):
        raise ProblemError("invalid-path", 422, f"T_W_P[{int(rows[0])}]: the last row must be 0 0 0 1")
    origins = T[:, :3, 3]
    return {
        "frames": len(T),
        "blade": doc.blade,
        "min_mm": origins.min(axis=0).tolist(),
        "max_mm": origins.max(axis=0).tolist(),
    }
