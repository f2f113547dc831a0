"""Calibration datasets: the document ↔ libcal's robot model and :class:`Observations`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import JsonValue

from libcal import CellModel, FloatArray, RobotModel
from libcal.identification import Observations, plausibility_findings
from schemas.calibration import CalibrationDataset
from services.io._cell import cell_from_pose, pose_fields, robot_from_spec
from services.io._documents import read_document
from services.io._errors import about_file


@dataclass(frozen=True, eq=False)
class CalibrationData:
    """A dataset as libcal objects.

    Attributes
    ----------
    robot : the nominal robot model the controller uses.
    observations : joint readings (N, n) rad, centres in {S} (N, 3) mm, covariances, pairs.
    ids : N observation names, in order.
    sphere_diameter : criterion sphere, mm.
    T_B_E : (N, 4, 4) the controller's nominal flange poses in {B}, or None.
    prior : a guess of the cell (the robot above, ``T_S_B``, ``c_E``), or None.
    metadata : free-form, JSON values.
    """

    robot: RobotModel
    observations: Observations
    ids: tuple[str, ...]
    sphere_diameter: float = 60.0
    T_B_E: FloatArray | None = None
    prior: CellModel | None = None
    metadata: Mapping[str, JsonValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.ids) != self.observations.n:
            raise ValueError(f"ids: {len(self.ids)} names for {self.observations.n} observations")


#: How to fix each implausible finding (:func:`libcal.identification.plausibility_findings`) in a
#: dataset document, whose readings are in rad and centres in mm.
DOCUMENT_FIXES: Mapping[str, str] = {
    "degrees-as-radians": "q is in rad: convert the readings (× π/180), or import the CSV with "
    "grindcell dataset import --angle-unit deg (or a _deg header suffix such as q1_deg)",
    "out-of-limits": "is this the robot the readings belong to, with the controller's joint limits, "
    "and are its directions and zero offsets the controller's?",
    "metres-as-mm": "centre_S is in mm: multiply by 1000, or import the CSV with "
    "grindcell dataset import --length-unit m (or an _m header suffix such as x_m)",
}


def check_plausible(
    robot: RobotModel,
    q: FloatArray,
    centres_S: FloatArray | None,
    labels: Sequence[str],
    fixes: Mapping[str, str] = DOCUMENT_FIXES,
) -> None:
    """Refuse readings and centres that cannot be what they claim — the one check every entry
    of data calls (dataset files, CSV import, REST upload, the solver's bus job).

    Parameters
    ----------
    robot : the nominal robot; q : (N, n) readings, rad; centres_S : (N, 3) mm in {S}, or None
    (not judged); labels : N observation labels as printed (``repr`` of the ids, a file line
    added where there is one); fixes : the fix to print per finding kind.

    Raises
    ------
    ValueError
        Every finding, each naming the observation and joint, then its fix.
    """
    findings = plausibility_findings(robot, q, centres_S, labels)
    if findings:
        raise ValueError("; ".join(f"{f.message} — fix: {fixes[f.kind]}" for f in findings))


def default_ids(prefix: str, n: int) -> tuple[str, ...]:
    """``n`` observation names ``<prefix>000``, ``<prefix>001``, …."""
    return tuple(f"{prefix}{i:03d}" for i in range(n))


def dataset_to_data(doc: CalibrationDataset) -> CalibrationData:
    """The libcal objects of a validated dataset.

    Raises
    ------
    ValueError
        An observation without a measured centre (this version takes centres, not point clouds),
        or implausible readings or centres (:func:`check_plausible`).
    """
    obs = doc.observations
    for i, o in enumerate(obs):
        if o.centre_S is None:
            raise ValueError(
                f"observations[{i}].centre_S: missing; centres are not yet fitted from point "
                f"clouds here (cloud {o.cloud!r}): fit the sphere and give centre_S"
            )
    index = {o.id: i for i, o in enumerate(obs)}
    pairs = None
    if doc.pairs is not None:
        pairs = np.array([[index[a], index[b]] for a, b in doc.pairs], dtype=np.int64)
    cov = None if obs[0].centre_cov is None else np.array([o.centre_cov for o in obs])
    robot = robot_from_spec(doc.robot)
    q = np.array([o.q for o in obs])
    centres = np.array([o.centre_S for o in obs])
    ids = tuple(o.id for o in obs)
    check_plausible(robot, q, centres, [repr(i) for i in ids])
    return CalibrationData(
        robot=robot,
        observations=Observations(q, centres, cov, pairs),
        ids=ids,
        sphere_diameter=doc.sphere_diameter,
        T_B_E=np.array([o.T_B_E for o in obs]) if all(o.T_B_E is not None for o in obs) else None,
        prior=None if doc.prior is None else cell_from_pose(robot, doc.prior),
        metadata=dict(doc.metadata),
    )


def dataset_document(
    robot: RobotModel,
    sphere_diameter: float,
    observations: list[dict[str, Any]],
    metadata: Mapping[str, Any],
    prior: CellModel | None,
    pairs: list[list[str]] | None = None,
) -> CalibrationDataset:
    """A validated dataset document from its parts (observations already as plain mappings)."""
    document: dict[str, Any] = {
        "robot": robot.to_dict(),
        "sphere_diameter": sphere_diameter,
        "observations": observations,
        "metadata": dict(metadata),
    }
    if pairs is not None:
        document["pairs"] = pairs
    if prior is not None:
        document["prior"] = pose_fields(prior)
    return CalibrationDataset.model_validate(document)


def data_to_dataset(data: CalibrationData) -> CalibrationDataset:
    """The dataset document of ``data`` (pairs by observation id)."""
    obs = data.observations
    observations: list[dict[str, Any]] = []
    for i in range(obs.n):
        entry: dict[str, Any] = {"id": data.ids[i], "q": obs.q[i].tolist()}
        if data.T_B_E is not None:
            entry["T_B_E"] = data.T_B_E[i].tolist()
        entry["centre_S"] = obs.centres_S[i].tolist()
        if obs.centre_cov is not None:
            entry["centre_cov"] = obs.centre_cov[i].tolist()
        observations.append(entry)
    pairs = None if obs.pairs is None else [[data.ids[int(a)], data.ids[int(b)]] for a, b in obs.pairs]
    return dataset_document(data.robot, data.sphere_diameter, observations, data.metadata, data.prior, pairs)


def load_dataset(path: Path) -> tuple[CalibrationData, str]:
    """Read the dataset file ``path``: its libcal objects and its canonical SHA-256.

    Raises
    ------
    DocumentError
        Naming the file, the field path and the problem.
    """
    doc, digest = read_document(path, CalibrationDataset)
    with about_file(path):
        return dataset_to_data(doc), digest
