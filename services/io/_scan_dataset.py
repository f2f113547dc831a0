"""Datasets of raw scans: observations that reference point-cloud files instead of centres.

A dataset is either all centres or all clouds. When every observation has a ``cloud``, the clouds
are the measurement: the centres are fitted from them, and a ``centre_S`` given beside a cloud is
not used. A dataset in which some observations have clouds and others only centres is refused:
fitted and given centres are different measurements with different errors, and the raw-scan
figures (the paper's metrics, the direct approach) need every pose's points.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import JsonValue

from libcal import CellModel, FloatArray, RobotModel
from schemas.calibration import CalibrationDataset
from services.io._cell import cell_from_pose, robot_from_spec
from services.io._dataset import check_plausible, dataset_document
from services.io._documents import read_document, save_document
from services.io._errors import DocumentError
from services.io.pointclouds import read_cloud, write_cloud


@dataclass(frozen=True, eq=False)
class ScanData:
    """A dataset of raw scans as libcal objects and arrays.

    Attributes
    ----------
    robot : the nominal robot model the controller uses.
    q : (N, n) joint readings, rad.
    ids : N observation names.
    cloud_files : N cloud paths as the dataset gives them (relative to its directory).
    clouds : N clouds (M_j, 3) in {S}, mm; (0, 3) where the file could not be used.
    unreadable : observation index → why its file could not be used (the reader's problem).
    sphere_diameter : criterion sphere, mm.
    T_B_E : (N, 4, 4) the controller's nominal flange poses in {B}, or None.
    prior : a guess of the cell, or None.
    metadata : free-form, JSON values.
    """

    robot: RobotModel
    q: FloatArray
    ids: tuple[str, ...]
    cloud_files: tuple[str, ...]
    clouds: tuple[FloatArray, ...]
    unreadable: Mapping[int, str] = field(default_factory=dict)
    sphere_diameter: float = 60.0
    T_B_E: FloatArray | None = None
    prior: CellModel | None = None
    metadata: Mapping[str, JsonValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.q)
        if not len(self.ids) == len(self.cloud_files) == len(self.clouds) == n:
            raise ValueError(
                f"ids, cloud_files, clouds: {len(self.ids)}, {len(self.cloud_files)} and "
                f"{len(self.clouds)} entries for {n} poses"
            )


def has_clouds(doc: CalibrationDataset) -> bool:
    """Whether the dataset's observations reference clouds (all of them) or not (none).

    Raises
    ------
    ValueError
        Naming the first observation that breaks the rule, when some have clouds and some not.
    """
    with_cloud = [o.cloud is not None for o in doc.observations]
    if all(with_cloud) or not any(with_cloud):
        return with_cloud[0]
    first, other = with_cloud.index(True), with_cloud.index(False)
    raise ValueError(
        f"observations[{other}].cloud: missing, while observations[{first}] references a cloud; "
        "give a cloud for every observation (the centres are fitted from them) or for none"
    )


def scans_from_dataset(doc: CalibrationDataset, directory: Path) -> ScanData:
    """The scans of a validated all-cloud dataset, clouds read relative to ``directory``.

    A cloud file that is there but cannot be used (corrupt, empty, NaN, …) is recorded in
    ``unreadable`` and left empty: the calibration goes on without that scan.

    Raises
    ------
    DocumentError
        A referenced cloud file does not exist (the dataset and its clouds do not belong
        together).
    """
    obs = doc.observations
    clouds: list[FloatArray] = []
    unreadable: dict[int, str] = {}
    for i, o in enumerate(obs):
        path = directory / str(o.cloud)
        if not path.is_file():
            raise DocumentError(path, f"no such file (observations[{i}].cloud of the dataset)")
        try:
            clouds.append(read_cloud(path))
        except DocumentError as exc:
            unreadable[i] = exc.problem
            clouds.append(np.empty((0, 3)))
    robot = robot_from_spec(doc.robot)
    q = np.array([o.q for o in obs])
    check_plausible(robot, q, None, [repr(o.id) for o in obs])
    return ScanData(
        robot=robot,
        q=q,
        ids=tuple(o.id for o in obs),
        cloud_files=tuple(str(o.cloud) for o in obs),
        clouds=tuple(clouds),
        unreadable=unreadable,
        sphere_diameter=doc.sphere_diameter,
        T_B_E=np.array([o.T_B_E for o in obs]) if all(o.T_B_E is not None for o in obs) else None,
        prior=None if doc.prior is None else cell_from_pose(robot, doc.prior),
        metadata=dict(doc.metadata),
    )


def load_scan_dataset(path: Path) -> tuple[ScanData, str]:
    """Read the all-cloud dataset file ``path`` and its clouds; and its canonical SHA-256.

    Raises
    ------
    DocumentError
        A bad dataset file, a dataset of centres or of both, or a missing cloud file.
    """
    doc, digest = read_document(path, CalibrationDataset)
    try:
        clouds = has_clouds(doc)
    except ValueError as exc:
        raise DocumentError(path, str(exc)) from exc
    if not clouds:
        raise DocumentError(path, "observations: no cloud files; this is a dataset of centres")
    return scans_from_dataset(doc, path.parent), digest


def clouds_folder(dataset: Path) -> str:
    """Name of the folder beside ``dataset`` that holds its clouds: ``run.json`` → ``run.clouds``."""
    return f"{dataset.stem}.clouds"


def scans_to_dataset(data: ScanData) -> CalibrationDataset:
    """The dataset document of ``data``: each observation's ``q``, ``T_B_E`` and ``cloud``."""
    observations: list[dict[str, Any]] = []
    for i, name in enumerate(data.ids):
        entry: dict[str, Any] = {"id": name, "q": data.q[i].tolist(), "cloud": data.cloud_files[i]}
        if data.T_B_E is not None:
            entry["T_B_E"] = data.T_B_E[i].tolist()
        observations.append(entry)
    return dataset_document(data.robot, data.sphere_diameter, observations, data.metadata, data.prior)


def save_scan_dataset(path: Path, data: ScanData) -> str:
    """Write every cloud (relative to ``path``'s directory), then the dataset file ``path``.

    Each file is written atomically; returns the dataset's canonical SHA-256.
    """
    for rel, cloud in zip(data.cloud_files, data.clouds, strict=True):
        write_cloud(path.parent / rel, cloud)
    return save_document(path, scans_to_dataset(data))
