"""A blade scan uploaded as ordinary files and registered to an uploaded blade model, in a worker
process: the request of ``POST /v1/blade-scan-registrations``.

The body is ``multipart/form-data``: one ``cloud`` part per view (PLY, PCD, XYZ/CSV/TXT or E57,
the format by the part's file name; or a single ``.npz`` blade scan) and, for clouds in {S} held
by the robot, a ``joints`` part (CSV or JSON, one row of readings per view, rad). The parts are
saved under their file names (made safe) in a temporary directory and read, checked and
registered by :mod:`services.workflows.blade_scan_files` — what ``grindcell register`` runs —
so the same scan gives the same verdict and figures on both. A refusal names the part's file
(or the field) and the problem in one line.
"""

from __future__ import annotations

import contextlib
import dataclasses
import email.parser
import email.policy
import re
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from schemas.blade import ScanFrame
from schemas.calibration import CalibrationResultDocument
from services.gateway.problems import ProblemError
from services.gateway.uploads import Summarized, load_mesh
from services.io import DocumentError

if TYPE_CHECKING:
    from services.workflows.blade_scan_files import InputNames

#: The form's file parts: the clouds (one per view) and the joint readings' sidecar.
CLOUD_PART, JOINTS_PART = "cloud", "joints"
#: Most cloud parts (views) of one request.
MAX_VIEWS = 64
_KIND = "blade-scan"


def _rest_names() -> InputNames:
    from services.workflows.blade_scan_files import InputNames

    return InputNames(
        joints=JOINTS_PART, frame="frame", calibration="calibration", prior_rotvec="prior_rotvec_deg"
    )


@dataclass(frozen=True)
class ScanFileOptions:
    """What the query says of an uploaded scan: its frame, the prior and the registration's knobs
    (None: ``grindcell register``'s defaults, resolved in the worker process)."""

    frame: ScanFrame
    prior_standoff: float | None
    prior_rotvec_deg: str | None
    inlier_distance: float | None
    model_spacing: float | None


@dataclass(frozen=True)
class StoredInputs:
    """What the gateway holds for the request: the blade model's bytes and media type (and its id),
    the calibration document and its id (None for a scan no robot held in {S})."""

    model_id: str
    mesh: bytes
    mesh_media: str
    calibration: tuple[CalibrationResultDocument, str] | None


def form_schema(clouds: str, joints: str, required: tuple[str, ...]) -> dict[str, Any]:
    """The OpenAPI schema of the form: the ``cloud`` parts and the ``joints`` part, described."""
    return {
        "type": "object",
        "required": list(required),
        "properties": {
            CLOUD_PART: {
                "type": "array",
                "maxItems": MAX_VIEWS,
                "items": {"type": "string", "format": "binary"},
                "description": clouds,
            },
            JOINTS_PART: {"type": "string", "format": "binary", "description": joints},
        },
    }


def _refuse(detail: str, field: str | None = None) -> ProblemError:
    extra: dict[str, Any] = {} if field is None else {"field": field}
    return ProblemError(f"invalid-{_KIND}", 422, detail, **extra)


def safe_file_name(name: str | None, part: str) -> str:
    """The last component of an uploaded file name, reduced to ``[A-Za-z0-9._-]`` (its suffix
    names the format); refused (422) without one."""
    base = re.sub(r"[^A-Za-z0-9._-]", "_", (name or "").replace("\\", "/").rsplit("/", 1)[-1])[:128]
    if not base.strip("._"):
        raise _refuse(f"{part}: a file part needs a file name (its suffix names the format)", part)
    return base


def form_files(body: bytes, content_type: str) -> tuple[list[tuple[str, bytes]], tuple[str, bytes] | None]:
    """The ``cloud`` parts (file name, bytes) in order and the ``joints`` part of a
    ``multipart/form-data`` body; 422 naming the part that is missing, repeated or unknown."""
    head = b"Content-Type: " + content_type.encode("latin-1") + b"\r\nMIME-Version: 1.0\r\n\r\n"
    message = email.parser.BytesParser(policy=email.policy.HTTP).parsebytes(head + body)
    if not message.is_multipart():
        raise _refuse("the body is not multipart/form-data with a boundary")
    clouds: list[tuple[str, bytes]] = []
    joints: tuple[str, bytes] | None = None
    seen: set[str] = set()
    for part in message.iter_parts():
        name = part.get_param("name", header="content-disposition")
        payload = part.get_payload(decode=True)
        if not isinstance(name, str) or not isinstance(payload, bytes):
            raise _refuse("a form part without a name (Content-Disposition: form-data; name=…)")
        if name not in (CLOUD_PART, JOINTS_PART):
            raise _refuse(
                f"{name}: unknown form part; give {CLOUD_PART} (one per view) and {JOINTS_PART}", name
            )
        file_name = safe_file_name(part.get_filename(), name)
        if file_name in seen:
            raise _refuse(f"{name}: the file name {file_name!r} is given twice", name)
        seen.add(file_name)
        if name == JOINTS_PART:
            if joints is not None:
                raise _refuse(f"{JOINTS_PART}: one sidecar of joint readings, not several", JOINTS_PART)
            joints = (file_name, payload)
        else:
            clouds.append((file_name, payload))
    if not clouds:
        raise _refuse(f"{CLOUD_PART}: no cloud files; give one {CLOUD_PART} part per view", CLOUD_PART)
    if len(clouds) > MAX_VIEWS:
        raise _refuse(f"{CLOUD_PART}: {len(clouds)} cloud files; at most {MAX_VIEWS} views", CLOUD_PART)
    return clouds, joints


@contextlib.contextmanager
def _saved(
    clouds: list[tuple[str, bytes]], joints: tuple[str, bytes] | None
) -> Iterator[tuple[list[Path], Path | None]]:
    """The parts saved under their file names in a temporary directory, refusals naming them:
    a :class:`DocumentError` on a part (422 ``cloud <file>: …`` or ``joints <file>: …``) or a
    ValueError naming a field."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "parts"
        folder.mkdir()
        paths = [folder / name for name, _ in clouds]
        for path, (_, data) in zip(paths, clouds, strict=True):
            path.write_bytes(data)
        joints_path = None if joints is None else folder / joints[0]
        if joints is not None and joints_path is not None:
            joints_path.write_bytes(joints[1])
        try:
            yield paths, joints_path
        except DocumentError as exc:
            part = JOINTS_PART if exc.path == joints_path else CLOUD_PART
            raise _refuse(f"{part} {exc.path.name}: {exc.problem}", part) from None
        except ValueError as exc:
            raise _refuse(str(exc), str(exc).split(":", 1)[0]) from None


def scan_upload(body: bytes, content_type: str) -> tuple[bytes, dict[str, Any]]:
    """An uploaded scan of cloud files in {S} with their ``joints`` sidecar as the ``.npz`` blade
    scan (:func:`services.io.blade_files.write_blade_scan`) to store, and its summary; 422 naming
    the part's file or the field it cannot read (in a worker process)."""
    from services.gateway.uploads import scan_summary
    from services.io.blade_files import BladeScanFile, write_blade_scan
    from services.workflows.blade_scan_files import scan_files

    clouds, joints = form_files(body, content_type)
    with _saved(clouds, joints) as (paths, joints_path):
        scan = scan_files(paths, joints_path, "scanner-robot", _rest_names())
        out = paths[0].parent.parent / "scan.npz"
        write_blade_scan(out, scan.points_S, scan.pose_index, scan.q)
        content = out.read_bytes()
    summary = scan_summary(BladeScanFile(scan.points_S, scan.pose_index, scan.q))
    return content, {**summary, "files": [name for name, _ in clouds]}


def register_scan_files(
    body: bytes, content_type: str, stored: StoredInputs, options: ScanFileOptions
) -> Summarized:
    """Read the uploaded scan and register it (in a worker process; module level: pickled by
    name): ``("ok", (document JSON data, accepted))`` or ``("refused", (kind, status, detail, extra))``."""
    try:
        return "ok", _register(body, content_type, stored, options)
    except ProblemError as exc:
        return "refused", (exc.kind, exc.status, exc.detail, exc.extra)
    except MemoryError:
        return "refused", (
            f"invalid-{_KIND}",
            413,
            "the scan needs more memory to register than there is",
            {},
        )


def _register(
    body: bytes, content_type: str, stored: StoredInputs, options: ScanFileOptions
) -> tuple[dict[str, Any], bool]:
    from services.io import document_data, result_content_sha256, result_from_document
    from services.workflows.blade import INLIER_DISTANCE, registration_model, registration_settings
    from services.workflows.blade_scan_files import (
        MODEL_SPACING,
        nominal_prior,
        read_scan_files,
        registration_document,
    )

    clouds, joints = form_files(body, content_type)
    mesh = load_mesh(stored.mesh, stored.mesh_media)
    cell, calibration = None, None
    if stored.calibration is not None:
        doc, label = stored.calibration
        cell, calibration = result_from_document(doc)[0].model, (label, result_content_sha256(doc))
    with _saved(clouds, joints) as (paths, joints_path):
        prior = None
        if options.prior_standoff is not None:
            prior = nominal_prior(options.prior_standoff, options.prior_rotvec_deg, _rest_names())
        robot = "the robot of calibration " + (calibration[0] if calibration else "(none)")
        scan = read_scan_files(paths, joints_path, options.frame, cell, robot=robot, names=_rest_names())
        scan = dataclasses.replace(scan, archive=", ".join(name for name, _ in clouds))
        model = registration_model(mesh, options.model_spacing or MODEL_SPACING)
        document = registration_document(
            model,
            cell,
            scan,
            model_name=f"blade-model {stored.model_id}",
            calibration=calibration,
            T_E_W_prior=prior,
            settings=registration_settings(options.inlier_distance or INLIER_DISTANCE),
            about=joints_path or paths[0],
        )
    return document_data(document), document.registration.accepted
