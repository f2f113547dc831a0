"""Cross-file checks of the blade commands: a registration, check views and a check scan belong to
the path, the clamping, the calibration and the belt they are used with.

Each check raises :class:`~services.io.DocumentError` on the file that does not match, naming the
field; the commands (``grindcell check-views``, ``grindcell path``) call them before planning.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from libcal.blade import GrindingPath
from schemas.blade import BladeRegistrationDocument, CheckViewsDocument
from schemas.path_transform import RegistrationFigures
from services.io import DocumentError
from services.io.blade_files import BladeScanFile


def accepted_registration(
    document: BladeRegistrationDocument, registration: Path, calibration: Path, sha256: str
) -> RegistrationFigures:
    """The figures of ``document`` (read from ``registration``) if it is an accepted registration of
    a robot-held blade made on the calibration ``calibration`` with content digest ``sha256``."""
    fig = document.registration
    if not fig.accepted:
        raise DocumentError(
            registration, f"registration.accepted: false (refused: {fig.message}); no clamping to plan with"
        )
    if document.scan_frame == "fixture":
        raise DocumentError(
            registration, "scan_frame: fixture — T_E_W is the part on its fixture in {S}; no robot holds it"
        )
    if document.calibration_sha256 != sha256:
        used = (
            "no calibration (a flange-frame scan registered without --calibration)"
            if document.calibration_sha256 is None
            else f"{document.calibration} (sha256:{document.calibration_sha256[:12]})"
        )
        raise DocumentError(
            registration,
            f"calibration_sha256: the scan was mapped with {used}, not {calibration} (sha256:{sha256[:12]}); "
            "T_E_W holds on that calibration only — register again with this one",
        )
    return fig


def views_for(
    document: CheckViewsDocument,
    views_file: Path,
    *,
    calibration: Path,
    sha256: str,
    n_joints: int,
    registration: Path,
    T_E_W: np.ndarray,
    path_file: Path,
    grinding: GrindingPath,
    belt: Path | None,
    T_T_S: np.ndarray,
) -> CheckViewsDocument:
    """``document`` (read from ``views_file``) if its views were planned for this path, clamping,
    calibration and belt.

    ``T_E_W`` (4, 4) mm is the registration's clamping, ``T_T_S`` (4, 4) mm the belt frame in use.
    """
    if document.calibration_sha256 != sha256:
        raise DocumentError(
            views_file,
            f"calibration_sha256: the views were solved on {document.calibration} "
            f"(sha256:{document.calibration_sha256[:12]}), not {calibration} (sha256:{sha256[:12]}); "
            "plan them again with this one",
        )
    n = len(document.views[0].q_rad)
    if n != n_joints:
        raise DocumentError(
            views_file, f"views[0].q_rad: {n} joints; the robot of {calibration} has {n_joints}"
        )
    if not np.allclose(document.T_E_W, T_E_W, rtol=0.0, atol=1e-9):
        raise DocumentError(
            views_file,
            f"T_E_W: the views were planned for the clamping of {document.registration}, not the one of "
            f"{registration}; plan them again for this registration",
        )
    if document.waypoints != len(grinding):
        raise DocumentError(
            views_file,
            f"waypoints: {document.waypoints} (planned for {document.path}); {path_file} has {len(grinding)}",
        )
    for k, row in enumerate(document.views):
        strip = int(grinding.strip[row.waypoint])
        if strip != row.strip:
            raise DocumentError(
                views_file,
                f"views[{k}].strip: {row.strip}, but waypoint {row.waypoint} of {path_file} is on "
                f"strip {strip}",
            )
    if not np.allclose(document.T_T_S, T_T_S, rtol=0.0, atol=1e-9):
        raise DocumentError(
            views_file, f"T_T_S: the views were backed off another belt than {belt or 'the simulated cell’s'}"
        )
    return document


def scan_at_views(
    scan: BladeScanFile, scan_file: Path, document: CheckViewsDocument, views_file: Path
) -> None:
    """Refuse a check scan (read from ``scan_file``) with another number of poses than the views."""
    if len(scan.q) != len(document.views):
        raise DocumentError(
            scan_file, f"q: {len(scan.q)} poses; {views_file} has {len(document.views)} check views"
        )
