"""Result documents and the Hayati tilt: β written by name, older documents without it still read."""

from __future__ import annotations

import numpy as np

from libcal import CellModel
from libcal.identification import Observations, calibrate_identified
from libcal.planning import uniform_joint_poses
from libcal.simulation import paper_cell
from libcal.verification import compare_calibrations
from schemas import CalibrationResultDocument
from services.io import result_from_document, result_to_document
from services.io._result import TILT_NOT_IN_DOCUMENT


def _tilted_result(fix: tuple[str, ...] = ()) -> tuple[CalibrationResultDocument, tuple[str, ...]]:
    true, nominal = paper_cell()
    beta = np.zeros(6)
    beta[2] = np.deg2rad(0.03)
    true = CellModel(true.robot.with_tilts(beta), true.T_S_B, true.c_E)
    q = uniform_joint_poses(nominal.robot, 60, np.random.default_rng(3))
    res = calibrate_identified(Observations(q, true.predict_centres(q)), nominal, fix=fix)
    ids = tuple(f"p{i}" for i in range(len(q)))
    return result_to_document(res, ids, "0" * 64), ids


def test_the_result_document_carries_the_estimated_tilt() -> None:
    doc, _ = _tilted_result()
    params = {p.name: p for p in doc.parameters}
    assert "beta2" in doc.identified and abs(params["beta2"].delta - np.deg2rad(0.03)) < 1e-8
    assert doc.calibrated.robot.rows[2].beta_rad == params["beta2"].delta
    back, _ = result_from_document(doc)
    assert back.model.robot.beta[2] == doc.calibrated.robot.rows[2].beta_rad


def test_a_document_from_before_the_tilts_reads_with_beta_held_at_zero() -> None:
    doc, _ = _tilted_result(fix=("beta2",))  # a modified-DH fit, then written as before β existed
    data = doc.model_dump(mode="json")
    data["parameters"] = [p for p in data["parameters"] if p["name"] != "beta2"]
    data["fixed"] = [f for f in data["fixed"] if f["name"] != "beta2"]
    for robot in (data["prior"]["robot"], data["calibrated"]["robot"]):
        for row in robot["rows"]:
            row.pop("beta_rad", None)
    old = CalibrationResultDocument.model_validate(data)
    result, _ = result_from_document(old)
    assert result.parameter_names == tuple(result.prior.parameter_names())
    k = result.parameter_names.index("beta2")
    assert result.delta[k] == 0.0 and np.isnan(result.std[k])
    assert {f.name: f.reason for f in result.fixed}["beta2"] == TILT_NOT_IN_DOCUMENT
    # two such results compare parameter by parameter (the vectors follow the model's set)
    cmp = compare_calibrations(result, result, np.zeros((3, 6)))
    assert len(cmp.delta) == len(result.parameter_names)
