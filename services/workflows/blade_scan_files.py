"""A blade scan from files, registered to its CAD model: the one code path of ``grindcell register``
and the gateway's ``POST /v1/blade-scan-registrations``.

The scan is a ``.npz`` archive or one point-cloud file per view (:func:`services.io.blade_files.
read_any_blade_scan`), in {S} at the robot's joint readings (``scanner-robot``, the readings in a
sidecar for cloud files), in {E} already (``flange``) or of a part on a fixture (``fixture``: no
robot, the pose in {S}). Each surface names its inputs its own way (``--joints`` on the command
line, the form field ``joints`` over REST): :class:`InputNames` carries those names into the
messages, which are otherwise the same.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from libcal import CellModel, FloatArray
from libcal.path import nominal_blade_clamping
from libcal.registration import RegistrationModel, RegistrationSettings
from schemas.blade import BladeRegistrationDocument, ScanFrame
from services.io import about_file
from services.io.blade_files import read_any_blade_scan
from services.workflows.blade import BladeScanData, register_blade, registration_figures, scan_readings


@dataclass(frozen=True)
class InputNames:
    """How a surface names the inputs of a registration from files, for its messages."""

    joints: str = "--joints"
    frame: str = "--frame"
    calibration: str = "--calibration"
    prior_rotvec: str = "--prior-rotvec-deg"


#: The command line's names (``grindcell register``).
CLI_NAMES = InputNames()
#: The CAD model's surface sampling of a registration from files, mm (``--model-spacing``).
MODEL_SPACING = 0.7


def nominal_prior(
    standoff: float, rotvec_deg: Sequence[float] | str | None, names: InputNames = CLI_NAMES
) -> FloatArray:
    """The nominal clamping ``T_E_W`` (4, 4) mm (:func:`libcal.path.nominal_blade_clamping`): the
    root's bottom face ``standoff`` mm out along z_E, {W} turned in {E} by the rotation vector
    ``rotvec_deg`` (3,) degrees, or its text ``"rx,ry,rz"`` (None: aligned). Raises ValueError
    naming ``names.prior_rotvec``."""
    rotvec = None
    if rotvec_deg is not None:
        problem = f"{names.prior_rotvec}: expected three numbers rx,ry,rz (degrees), got {rotvec_deg!r}"
        try:
            values = [float(v) for v in rotvec_deg.split(",")] if isinstance(rotvec_deg, str) else rotvec_deg
            rotvec = np.deg2rad(np.asarray(values, dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise ValueError(problem) from exc
        if rotvec.shape != (3,) or not np.isfinite(rotvec).all():
            raise ValueError(problem)
    return np.asarray(nominal_blade_clamping(standoff, rotvec))


def scan_files(
    scans: list[Path], joints: Path | None, frame: ScanFrame, names: InputNames = CLI_NAMES
) -> BladeScanData:
    """The scan of ``scans`` (a ``.npz``, or cloud files with the ``joints`` sidecar) as ``frame``
    says it was taken, not yet checked against a robot (:func:`read_scan_files` does).

    Raises
    ------
    ValueError
        A joints sidecar for a scan no robot held, a ``.npz`` given as a flange-frame scan, cloud
        files in {S} without readings.
    DocumentError
        As the readers raise, naming the file.
    """
    if frame != "scanner-robot" and joints is not None:
        raise ValueError(f"{names.joints}: a {frame} scan needs no joint readings")
    if frame == "flange" and any(s.suffix.lower() == ".npz" for s in scans):
        raise ValueError(
            f"{names.frame} flange: a .npz scan holds points_S in {{S}}; give the {{E}} clouds as cloud files"
        )
    data = read_any_blade_scan(scans, joints)
    if frame == "scanner-robot" and data.q.shape[1] == 0:
        raise ValueError(f"{names.joints}: cloud files in {{S}} need the joint readings of each view")
    label = ", ".join(str(s) for s in scans)
    return BladeScanData(data.points_S, data.pose_index, data.q, "file", label, frame)


def read_scan_files(
    scans: list[Path],
    joints: Path | None,
    frame: ScanFrame,
    cell: CellModel | None,
    *,
    robot: str,
    names: InputNames = CLI_NAMES,
) -> BladeScanData:
    """:func:`scan_files`, checked against the calibrated ``cell`` (its robot named ``robot``) for
    a robot-held scan in {S}: one reading of each joint per view (a DocumentError on the sidecar,
    or the ``.npz``), a ValueError naming ``names.calibration`` without ``cell``."""
    if frame == "scanner-robot" and cell is None:
        raise ValueError(
            f"{names.calibration}: a scan in {{S}} taken by the robot is mapped into {{E}} with one"
        )
    scan = scan_files(scans, joints, frame, names)
    if frame == "scanner-robot":
        with about_file(joints or scans[0]):
            scan_readings(scan, cell, robot)
    return scan


def registration_document(
    model: RegistrationModel,
    cell: CellModel | None,
    scan: BladeScanData,
    *,
    model_name: str,
    calibration: tuple[str, str] | None,
    T_E_W_prior: FloatArray | None,
    settings: RegistrationSettings,
    about: Path,
) -> BladeRegistrationDocument:
    """Register ``scan`` (:func:`services.workflows.blade.register_blade`) and the registration
    document of it: the scan named by its ``archive``, the CAD model ``model_name``, the
    ``calibration`` (name, content SHA-256) it was mapped with, the prior (4, 4) mm. ValueErrors of
    the registration are raised as :class:`DocumentError` on ``about`` (the readings' file)."""
    with about_file(about):
        res = register_blade(model, cell, scan, T_E_W_prior=T_E_W_prior, settings=settings)
    return BladeRegistrationDocument(
        scan=scan.archive or "",
        model=model_name,
        scan_frame=scan.frame,
        calibration=None if calibration is None else calibration[0],
        calibration_sha256=None if calibration is None else calibration[1],
        T_E_W_prior=None if T_E_W_prior is None else np.asarray(T_E_W_prior).tolist(),
        registration=registration_figures(res),
    )
