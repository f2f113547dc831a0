"""What the blade commands print: the registration, the check views and the path, for people.

The figures are the contracts' (:class:`~schemas.path_transform.RegistrationFigures`,
:class:`~schemas.path_transform.CheckViewFigures`, mm); only the text here shows µm.
"""

from __future__ import annotations

import json
from collections import Counter
from typing import Any

import numpy as np
import typer

from libcal.blade import GrindingPath
from libcal.frames import matrix_to_rotvec
from libcal.path import JointPath
from schemas.path_transform import CheckViewFigures, RegistrationFigures
from services.cli._report import mm

#: Problems listed on stderr before the rest is counted.
SHOWN_PROBLEMS = 10


def emit(as_json: bool, data: dict[str, Any], lines: list[str]) -> None:
    """``data`` as JSON, or ``lines`` as text, on stdout."""
    typer.echo(json.dumps(data, indent=2) if as_json else "\n".join(lines))


def registration_lines(fig: RegistrationFigures) -> list[str]:
    """What a registration found, for people: the verdict, ``T_E_W``, its σ, points and times."""
    T = np.asarray(fig.T_E_W)
    rotvec = matrix_to_rotvec(T[:3, :3])
    angle = float(np.linalg.norm(rotvec))
    axis = rotvec / angle if angle > 0 else np.array([0.0, 0.0, 1.0])
    lines = [
        f"registration {'accepted' if fig.accepted else 'REFUSED'}: {fig.message}",
        f"T_E_W        origin ({', '.join(f'{v:.4f}' for v in T[:3, 3])}) mm, rotation "
        f"{np.rad2deg(angle):.4f}° about ({', '.join(f'{v:.3f}' for v in axis)})",
    ]
    if fig.covariance is not None:
        sd = np.sqrt(np.clip(np.diag(np.asarray(fig.covariance)), 0.0, None))
        cond = "n/a" if fig.condition_number is None else f"{fig.condition_number:.3g}"
        lines.append(
            f"σ            translation ({', '.join(f'{1e3 * v:.2f}' for v in sd[:3])}) µm, rotation "
            f"({', '.join(f'{1e6 * v:.2f}' for v in sd[3:])}) µrad (condition number {cond})"
        )
    if fig.view_offsets:
        offsets = ", ".join("—" if v is None else f"{1e3 * v:+.1f}" for v in fig.view_offsets)
        lines.append(f"views        offsets along the normals ({offsets}) µm")
    stages = ", ".join(f"{k} {v:.2f}" for k, v in fig.timings.items() if k != "total")
    lines += [
        f"points       {fig.n_points} in the fine fit, {fig.iterations} iterations",
        f"time         {fig.timings.get('total', 0.0):.2f} s ({stages})",
    ]
    return lines


def check_lines(fig: CheckViewFigures) -> list[str]:
    """The check views for people: one line (shifts in µm), and one per rejected view."""
    moved = (
        ""
        if fig.shift_median is None or fig.shift_max is None
        else f": clamping moved {1e3 * fig.shift_median:.1f} µm median, {1e3 * fig.shift_max:.1f} µm at most"
    )
    return [
        f"check views  {fig.n_accepted} of {fig.n_views} accepted (prior σ {fig.prior_sigma:g} mm)" + moved,
        *(f"rejected     {m}" for m in fig.messages),
    ]


def problem_lines(grinding: GrindingPath, plan: JointPath) -> list[str]:
    """The first :data:`SHOWN_PROBLEMS` problems of ``plan``, one a line, and how many more."""
    lines = [
        f"waypoint {p.index} (strip {int(grinding.strip[p.index])}): {p.kind}: {p.detail}"
        for p in plan.problems[:SHOWN_PROBLEMS]
    ]
    if len(plan.problems) > SHOWN_PROBLEMS:
        lines.append(f"… and {len(plan.problems) - SHOWN_PROBLEMS} more problems")
    return lines


def path_data(grinding: GrindingPath, plan: JointPath, files: list[str]) -> dict[str, Any]:
    """The planned path as ``--json`` data (lengths mm)."""
    ok = np.asarray(plan.ok, dtype=bool)
    return {
        "waypoints": len(grinding),
        "strips": len(np.unique(grinding.strip)),
        "branch": plan.branch,
        "feasible": plan.feasible,
        "executable": int(ok.sum()),
        "max_position_error_mm": float(plan.position_error[ok].max()) if ok.any() else None,
        "problems": [{"index": p.index, "kind": p.kind, "detail": p.detail} for p in plan.problems],
        "files": files,
    }


def path_lines(
    grinding: GrindingPath, plan: JointPath, checks: CheckViewFigures | None, files: list[str]
) -> list[str]:
    """The planned path for people: the verdict, the executable waypoints, the check views, the files."""
    kinds = Counter(p.kind for p in plan.problems)
    verdict = "feasible" if plan.feasible else ", ".join(f"{n} {k}" for k, n in kinds.items())
    ok = np.asarray(plan.ok, dtype=bool)
    residual = float(plan.position_error[ok].max()) if ok.any() else None
    return [
        f"path         {len(grinding)} waypoints, arm branch {plan.branch}: {verdict}",
        f"executable   {int(ok.sum())} of {len(grinding)} waypoints"
        + ("" if residual is None else f", IK residual {mm(residual)} mm at most on the calibrated model"),
        *([] if checks is None else check_lines(checks)),
        *(f"wrote {f}" for f in files),
    ]
