import numpy as np
import pytest

from libcal.frames import make_transform
from libcal.identification import Observations, calibrate_identified
from libcal.planning import (
    Box,
    in_collision,
    physical_poses,
    plan_poses,
    predicted_holdout_rms,
    seed_cell_obstacles,
    select_design,
    travel_order,
)
from libcal.simulation import measure_centres, repeatability_sigma
from libcal.verification import prediction_figures


@pytest.fixture(scope="module")
def plan(paper, volume):
    _, nominal = paper
    return plan_poses(
        nominal,
        volume,
        30,
        np.random.default_rng(1),
        obstacles=seed_cell_obstacles(nominal),
        n_candidates=500,
    )


def test_plan_is_reachable_visible_and_collision_free(paper, volume, plan) -> None:
    _, nominal = paper
    assert plan.q.shape == (30, 6)
    assert nominal.robot.within_limits(plan.q).all()
    assert volume.contains(nominal.predict_centres(plan.q), margin=29.9).all()
    assert not in_collision(nominal, plan.q, seed_cell_obstacles(nominal)).any()
    assert len(plan.identified) == 27  # modified DH and the tilt β2


@pytest.mark.slow
def test_planned_poses_beat_random_ones_and_the_prediction_holds(paper, volume, plan) -> None:
    true, nominal = paper
    sigma = float(np.hypot(0.015, repeatability_sigma(0.11)))
    sq_plan, sq_rand = [], []
    for seed in range(8):
        rng = np.random.default_rng(200 + seed)
        held = physical_poses(nominal, volume, 150, rng)
        truth = true.predict_centres(held)
        for q, sink in ((plan.q, sq_plan), (physical_poses(nominal, volume, 30, rng), sq_rand)):
            c = measure_centres(true, q, rng, centre_sigma=0.015, repeatability=0.11)
            res = calibrate_identified(Observations(q, c), nominal)
            sink.append(prediction_figures(res.model, held, truth).rms ** 2)
    planned, random = np.sqrt(np.mean(sq_plan)), np.sqrt(np.mean(sq_rand))
    assert planned < 0.92 * random
    predicted = plan.predicted_rms * sigma / plan.sigma
    assert abs(predicted / planned - 1) < 0.25


def test_design_picks_the_informative_rows() -> None:
    # Candidates 0 and 1 are informative in different directions, 2 and 3 only repeat 0 weakly.
    Jc = np.zeros((4, 3, 2))
    Jc[0, 0, 0], Jc[1, 0, 1], Jc[2, 0, 0], Jc[3, 1, 0] = 1.0, 1.0, 0.1, 0.1
    for crit in ("d", "i"):
        assert set(select_design(Jc, 2, np.eye(2), crit).tolist()) == {0, 1}


def test_travel_order_is_a_short_permutation() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, size=(25, 6))
    order = travel_order(q)
    assert sorted(order.tolist()) == list(range(25))
    tour = np.abs(np.diff(q[order], axis=0)).max(axis=1).sum()
    naive = np.abs(np.diff(q, axis=0)).max(axis=1).sum()
    assert tour < 0.7 * naive


def test_collision_model_flags_a_box_on_the_arm(paper, volume) -> None:
    _, nominal = paper
    q = physical_poses(nominal, volume, 5, np.random.default_rng(2))
    from libcal.kinematics import link_frames

    elbow = link_frames(nominal.robot, q[:1])[0, 3, :3, 3]
    box = Box("probe", make_transform(np.eye(3), elbow), np.array([10.0, 10.0, 10.0]))
    assert in_collision(nominal, q[:1], [box])[0]
    with pytest.raises(ValueError, match="half_extents"):
        Box("bad", np.eye(4), np.array([1.0, -1.0, 1.0]))


def test_too_few_planned_poses_is_refused(paper, volume) -> None:
    with pytest.raises(ValueError, match="n_poses"):
        plan_poses(paper[1], volume, 8, np.random.default_rng(3), n_candidates=100)


def test_predicted_rms_matches_the_bound_formula(paper, volume, plan) -> None:
    from libcal.verification import prediction_crb_rms

    _, nominal = paper
    cols = np.array([nominal.parameter_names().index(n) for n in plan.identified])
    held = physical_poses(nominal, volume, 50, np.random.default_rng(4))
    a = predicted_holdout_rms(nominal, plan.q, held, 0.03, cols)
    b = prediction_crb_rms(nominal, plan.q, 0.03, held)
    assert a == pytest.approx(b, rel=1e-6)


@pytest.mark.slow
def test_planning_for_a_workspace_informs_it_better(paper, volume) -> None:
    _, nominal = paper
    # A workspace away from the scanner: the seed's poses with the forearm swung 0.4 rad out.
    far = physical_poses(nominal, volume, 20, np.random.default_rng(5))
    far[:, 0] += 0.4
    generic = plan_poses(nominal, volume, 30, np.random.default_rng(6), n_candidates=400)
    focused = plan_poses(nominal, volume, 30, np.random.default_rng(6), n_candidates=400, q_workspace=far)
    cols = np.array([nominal.parameter_names().index(n) for n in generic.identified])
    at_far = predicted_holdout_rms(nominal, generic.q, far, generic.sigma, cols)
    assert focused.predicted_rms < at_far


@pytest.mark.slow
def test_planning_for_points_far_out_on_the_flange_informs_them_better(paper, volume) -> None:
    _, nominal = paper
    # A tool point 900 mm out along z_E weighs the flange's orientation far more than the sphere.
    far = physical_poses(nominal, volume, 20, np.random.default_rng(5))
    tip = np.broadcast_to([0.0, 0.0, 900.0], (len(far), 3))
    sphere = plan_poses(nominal, volume, 30, np.random.default_rng(6), n_candidates=400, q_workspace=far)
    pointed = plan_poses(
        nominal,
        volume,
        30,
        np.random.default_rng(6),
        n_candidates=400,
        q_workspace=far,
        workspace_points_E=tip,
    )
    cols = np.array([nominal.parameter_names().index(n) for n in sphere.identified])
    at_tip = predicted_holdout_rms(nominal, sphere.q, far, sphere.sigma, cols, tip)
    assert pointed.predicted_rms < at_tip
    assert pointed.predicted_rms > predicted_holdout_rms(nominal, pointed.q, far, sphere.sigma, cols)
