"""The report's plots as inline SVG (matplotlib, Agg/SVG backend, no display needed)."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from libcal import FloatArray


def _svg(fig: Figure) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg") :]


def centres_in_flange(before: FloatArray, after: FloatArray) -> str:
    """Fitted sphere centres mapped into {E} ``(K, 3)`` mm, before and after (the seed's Fig. 3(b)).

    Each is drawn about its own mean, so the two scatters compare in spread.
    """
    fig = plt.figure(figsize=(9.0, 4.2))
    for i, (label, c) in enumerate(
        (("before (nominal DH, hand-eye fitted)", before), ("after (calibrated)", after))
    ):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        d = c - c.mean(axis=0)
        ax.scatter(d[:, 0], d[:, 1], d[:, 2], s=12, c="tab:red" if i == 0 else "tab:green")
        spread = float(np.sqrt((d**2).sum(axis=1).mean()))
        ax.set_title(f"{label}\nRMS spread {spread:.4f} mm", fontsize=9)
        ax.set_xlabel("x − mean, mm", fontsize=7)
        ax.set_ylabel("y − mean, mm", fontsize=7)
        ax.set_zlabel("z − mean, mm", fontsize=7)
        ax.tick_params(labelsize=6)
    return _svg(fig)


def residuals_per_pose(ids: list[str], lengths: FloatArray) -> str:
    """Residual length per pose (mm) with the RMS as a line."""
    fig, ax = plt.subplots(figsize=(9.0, 3.0))
    ax.bar(np.arange(len(lengths)), lengths, color="tab:blue")
    rms = float(np.sqrt(np.mean(lengths**2))) if len(lengths) else 0.0
    ax.axhline(rms, color="k", lw=0.8, ls="--", label=f"RMS {rms:.4f} mm")
    ax.set_xlabel("pose")
    ax.set_ylabel("|residual|, mm")
    if len(ids) <= 40:
        ax.set_xticks(np.arange(len(ids)), ids, rotation=90, fontsize=6)
    ax.legend(fontsize=8)
    return _svg(fig)


def error_histogram(lengths: FloatArray) -> str:
    """Histogram of the residual lengths (mm)."""
    fig, ax = plt.subplots(figsize=(4.5, 3.0))
    ax.hist(lengths, bins=max(5, min(30, len(lengths) // 2)), color="tab:purple", edgecolor="white")
    ax.set_xlabel("|residual|, mm")
    ax.set_ylabel("poses")
    return _svg(fig)


def correlation_matrix(names: list[str], corr: FloatArray) -> str:
    """The identified parameters' correlation matrix, −1 … 1."""
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    im = ax.imshow(corr, vmin=-1.0, vmax=1.0, cmap="RdBu_r")
    ax.set_xticks(np.arange(len(names)), names, rotation=90, fontsize=6)
    ax.set_yticks(np.arange(len(names)), names, fontsize=6)
    fig.colorbar(im, ax=ax, shrink=0.8)
    return _svg(fig)
