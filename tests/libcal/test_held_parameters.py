"""Held parameter groups: the identifiable set is chosen among the free columns, reasons recomputed."""

import numpy as np
import pytest

from libcal import CellModel
from libcal.cell import POSE_PARAMETER_NAMES, SPHERE_PARAMETER_NAMES
from libcal.identification import Observations, calibrate_identified
from libcal.planning import physical_poses
from libcal.simulation import measure_centres, repeatability_sigma
from libcal.verification import prediction_crb_rms, prediction_figures

BASE = list(POSE_PARAMETER_NAMES)
SPHERE = list(SPHERE_PARAMETER_NAMES)
SIGMA_C, RP = 0.015, 0.11


def known(true: CellModel, nominal: CellModel, *, base: bool, sphere: bool) -> CellModel:
    """The nominal robot with the truth's T_S_B and/or c_E (the held groups are known)."""
    return CellModel(
        nominal.robot, true.T_S_B if base else nominal.T_S_B, true.c_E if sphere else nominal.c_E
    )


@pytest.mark.parametrize(
    ("base", "sphere", "n_identified", "still_fixed"),
    [
        (True, False, 25, {"d3", "d6", "theta6"}),
        (False, True, 26, {"a0", "alpha0", "d1", "theta1", "d3"}),
        (True, True, 24, {"d3"}),
    ],
)
def test_held_groups_free_the_parameters_they_duplicated(
    paper, paper_poses, base: bool, sphere: bool, n_identified: int, still_fixed: set[str]
) -> None:
    true, nominal = paper
    q, held = paper_poses[:80], paper_poses[80:]
    fix = BASE * base + SPHERE * sphere
    res = calibrate_identified(
        Observations(q, true.predict_centres(q)), known(true, nominal, base=base, sphere=sphere), fix=fix
    )
    assert len(res.identified) == n_identified == res.rank
    reasons = {f.name: f.reason for f in res.fixed}
    assert {nm for nm, why in reasons.items() if "on request" not in why} == still_fixed
    assert all(reasons[nm] == "held at the prior on request" for nm in fix)
    if base:  # the stale reason is gone: nothing duplicates a T_S_B that is not estimated
        assert not any("T_S_B" in why for why in reasons.values())
    assert prediction_figures(res.model, held, true.predict_centres(held)).max < 1e-8


@pytest.mark.slow
def test_t_s_b_held_reaches_its_own_bound(paper, volume) -> None:
    true, nominal = paper
    prior = known(true, nominal, base=True, sphere=False)
    sigma = float(np.hypot(SIGMA_C, repeatability_sigma(RP)))
    est = [nm for nm in true.parameter_names() if nm not in BASE]
    sq, bound = [], []
    for seed in range(12):
        rng = np.random.default_rng(600 + seed)
        q = physical_poses(nominal, volume, 80, rng)
        held = physical_poses(nominal, volume, 150, rng)
        c = measure_centres(true, q, rng, centre_sigma=SIGMA_C, repeatability=RP)
        res = calibrate_identified(Observations(q, c), prior, fix=BASE, initial="prior")
        assert len(res.identified) == 25  # 24 of modified DH and the tilt β2
        sq.append(prediction_figures(res.model, held, true.predict_centres(held)).rms ** 2)
        bound.append(prediction_crb_rms(true, q, sigma, held, estimated=est) ** 2)
    assert np.sqrt(np.mean(sq) / np.mean(bound)) <= 1.05


def test_estimating_a_base_row_parameter_needs_t_s_b_held(paper, paper_poses) -> None:
    true, nominal = paper
    obs = Observations(paper_poses[:80], true.predict_centres(paper_poses[:80]))
    with pytest.raises(ValueError, match=r"cannot identify \['a0'\].*a0: duplicates the scanner-to-base"):
        calibrate_identified(obs, nominal, estimate=["a0"])
    res = calibrate_identified(
        obs, known(true, nominal, base=True, sphere=False), fix=BASE, estimate=["a0", "d1"]
    )
    assert {"a0", "d1"} <= set(res.identified)
    reasons = {f.name: f.reason for f in res.fixed}
    assert reasons["a1"] == "held at the prior on request (not in estimate)"


def test_held_joint_parameters_leave_the_rest_identified(paper, paper_poses) -> None:
    true, nominal = paper
    q, held = paper_poses[:80], paper_poses[80:]
    # d2 held: its parallel partner d3 now carries the common offset and is identified instead.
    res = calibrate_identified(Observations(q, true.predict_centres(q)), nominal, fix=["d2"])
    assert "d3" in res.identified and "d2" not in res.identified
    assert len(res.identified) == 27
    reasons = {f.name: f.reason for f in res.fixed}
    assert reasons["d2"] == "held at the prior on request" and "d3" not in reasons
    assert prediction_figures(res.model, held, true.predict_centres(held)).max < 1e-8
