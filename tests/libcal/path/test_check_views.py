"""Check views: postures next to the path, clampings refined from their scans, one per waypoint.

Simulate → perturb → recover: a calibration from noisy sphere centres leaves the path a tenth of a
millimetre off with one merged registration; check views bring it back to a few hundredths.
"""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel, MeasurementVolume
from libcal.blade import Blade, GrindingPath, nuclear_blade, raster_path
from libcal.frames import invert, make_transform, rot_z
from libcal.identification import Observations, calibrate_identified
from libcal.kinematics import forward_kinematics
from libcal.path import (
    T_T_P_CONTACT,
    CheckViews,
    blade_scan_poses,
    default_belt_frame,
    flange_targets,
    nominal_blade_clamping,
    plan_check_views,
    plan_joint_path,
    tool_in_base,
    waypoint_clampings,
)
from libcal.planning import physical_poses
from libcal.registration import (
    RegistrationModel,
    local_prior_sigma,
    prepare_model,
    register_locally,
    register_scan,
)
from libcal.simulation import (
    BladeScan,
    BladeScanner,
    belt_occluder,
    clamp_fixture,
    measure_centres,
    random_clamping,
    scan_blade,
)

SCANNER = BladeScanner(n_x=200, n_y=120)


@pytest.fixture(scope="module")
def blade() -> Blade:
    return nuclear_blade(n_span=60, n_chord=40)


@pytest.fixture(scope="module")
def reg_model(blade: Blade) -> RegistrationModel:
    return prepare_model(blade.mesh, np.random.default_rng(1), spacing=1.5)


@pytest.fixture(scope="module")
def path(blade: Blade) -> GrindingPath:
    return raster_path(blade.spec, strips_per_side=2, spacing=20.0)


@pytest.fixture(scope="module")
def noisy_model(paper: tuple[CellModel, CellModel]) -> CellModel:
    """Identified from 60 physical poses with the seed's noise (σ 0.015 mm, RP 0.11 mm)."""
    true, nominal = paper
    rng = np.random.default_rng(7)
    q = physical_poses(nominal, MeasurementVolume(), 60, rng)
    c = measure_centres(true, q, rng, centre_sigma=0.015, repeatability=0.11)
    return calibrate_identified(Observations(q, c), nominal).model


def _run(
    true: CellModel,
    model: CellModel,
    nominal: CellModel,
    path: GrindingPath,
    T_E_W: np.ndarray,
    T_true: np.ndarray,
) -> np.ndarray:
    """True contact points (N, 3) mm in {T} of the path planned on ``model`` (intended: the origin)."""
    T_T_S = default_belt_frame()
    plan = plan_joint_path(model.robot, path, T_E_W, tool_in_base(T_T_S, model), nominal=nominal.robot)
    assert plan.feasible
    T_T_P = T_T_S @ true.T_S_B @ forward_kinematics(true.robot, plan.q) @ T_true @ path.T_W_P
    return np.asarray(T_T_P[:, :3, 3] - T_T_P_CONTACT[:3, 3])


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


@pytest.mark.slow
def test_check_views_cancel_the_calibration_error_at_the_path(
    paper: tuple[CellModel, CellModel],
    noisy_model: CellModel,
    blade: Blade,
    reg_model: RegistrationModel,
    path: GrindingPath,
) -> None:
    true, nominal = paper
    rng = np.random.default_rng(11)
    T_true = random_clamping(nominal_blade_clamping(), rng)
    q_scan = blade_scan_poses(nominal, blade, nominal_blade_clamping())
    scan = scan_blade(
        true, q_scan, blade.mesh, T_true, rng, scanner=SCANNER, fixture_E=clamp_fixture(blade.spec)
    )
    merged = register_scan(reg_model, noisy_model, scan.points_S, scan.pose_index, scan.q)
    assert merged.accepted, merged.message
    T_T_B = tool_in_base(default_belt_frame(), noisy_model)
    views = plan_check_views(noisy_model.robot, path, merged.T_E_W, T_T_B, per_strip=2, nominal=nominal.robot)
    assert len(views) == 8 and np.all(np.diff(views.waypoint) > 0)
    check = scan_blade(
        true, views.q, blade.mesh, T_true, rng, scanner=SCANNER, fixture_E=clamp_fixture(blade.spec),
        occluders_S=belt_occluder(default_belt_frame()),
    )  # fmt: skip
    assert np.any(check.source == 3)  # the belt is in the check views
    sigma = local_prior_sigma(merged.view_spread)
    local = register_locally(
        reg_model, noisy_model, check.points_S, check.pose_index, check.q, merged.T_E_W, prior_sigma=sigma
    )
    assert local.accepted.all(), local.messages
    # The model's error moves the clamping between postures by tenths of a millimetre, no more.
    assert 0.02 < np.median(local.shift) < 0.5
    clampings = waypoint_clampings(path, views, local.T_E_W, local.accepted)
    e_merged = _rms(_run(true, noisy_model, nominal, path, merged.T_E_W, T_true))
    e_local = _rms(_run(true, noisy_model, nominal, path, clampings, T_true))
    assert e_merged > 0.06  # this calibration's error at the path, with one clamping
    assert e_local < 0.4 * e_merged
    # One seed: 0.0525 mm with the 27-parameter model (β2 estimated, at ~2 % more variance than the
    # 26 of modified DH on this untilted truth). The ≤ 0.05 mm goal is bench/blade.py's, over seeds.
    assert e_local < 0.055


def _check_scan_on_the_true_cell(
    paper: tuple[CellModel, CellModel], blade: Blade, path: GrindingPath, seed: int
) -> tuple[np.ndarray, BladeScan]:
    """A random true clamping and its scan at one check view per strip, planned on the true cell."""
    true, nominal = paper
    rng = np.random.default_rng(seed)
    T_true = random_clamping(nominal_blade_clamping(), rng)
    T_T_B = tool_in_base(default_belt_frame(), true)
    views = plan_check_views(true.robot, path, T_true, T_T_B, per_strip=1, nominal=nominal.robot)
    return T_true, scan_blade(true, views.q, blade.mesh, T_true, rng, scanner=SCANNER)


def test_with_the_true_cell_the_views_agree_with_the_merged_registration(
    paper: tuple[CellModel, CellModel], blade: Blade, reg_model: RegistrationModel, path: GrindingPath
) -> None:
    T_true, check = _check_scan_on_the_true_cell(paper, blade, path, seed=12)
    # A loose prior (0.1 mm): even so, nothing moves where there is nothing to correct.
    local = register_locally(
        reg_model, paper[0], check.points_S, check.pose_index, check.q, T_true, prior_sigma=0.1
    )
    assert local.accepted.all()
    assert np.max(local.shift) < 0.01  # mm: noise only (a coarse mesh, few rays), nothing to correct
    assert np.all(local.fitness > 0.9) and np.all(local.inlier_rmse < 0.03)


def test_a_view_without_the_blade_keeps_the_merged_clamping(
    paper: tuple[CellModel, CellModel], blade: Blade, reg_model: RegistrationModel, path: GrindingPath
) -> None:
    T_true, check = _check_scan_on_the_true_cell(paper, blade, path, seed=13)
    points = check.points_S.copy()
    points[check.pose_index == 1] += 500.0  # view 1 sees nothing of the blade
    local = register_locally(reg_model, paper[0], points, check.pose_index, check.q, T_true, prior_sigma=0.1)
    assert not local.accepted[1] and local.accepted[[0, 2, 3]].all()
    assert "global clamping kept" in local.messages[1]
    np.testing.assert_array_equal(local.T_E_W[1], T_true)


@pytest.mark.parametrize(("key", "value"), [("prior_sigma", 0.0), ("max_points", 50)])
def test_register_locally_rejects_bad_settings(
    paper: tuple[CellModel, CellModel], reg_model: RegistrationModel, key: str, value: float
) -> None:
    true, _ = paper
    with pytest.raises(ValueError, match=key):
        register_locally(
            reg_model,
            true,
            np.zeros((10, 3)),
            np.zeros(10, int),
            np.zeros((1, 6)),
            np.eye(4),
            **{"prior_sigma": 0.1, key: value},  # type: ignore[arg-type]
        )


def test_check_views_sit_at_waypoint_postures_backed_off_the_belt(
    paper: tuple[CellModel, CellModel], path: GrindingPath
) -> None:
    true, nominal = paper
    T_E_W = nominal_blade_clamping()
    T_T_B = tool_in_base(default_belt_frame(), true)
    views = plan_check_views(true.robot, path, T_E_W, T_T_B, per_strip=3, retract=40.0, nominal=nominal.robot)
    assert len(views) == 12 and views.retract == 40.0
    assert [int(s) for s in np.bincount(path.strip[views.waypoint])] == [3, 3, 3, 3]
    T_T_P = T_T_B @ forward_kinematics(true.robot, views.q) @ T_E_W @ path.T_W_P[views.waypoint]
    np.testing.assert_allclose(T_T_P[:, :3, 3], np.broadcast_to([0.0, 0.0, 40.0], (12, 3)), atol=1e-6)
    # The same arm configuration as the path itself: within a tenth of a radian of its joints.
    q_path = plan_joint_path(true.robot, path, T_E_W, T_T_B, nominal=nominal.robot).q[views.waypoint]
    assert np.abs(views.q - q_path).max() < 0.1


@pytest.mark.parametrize(("key", "value"), [("per_strip", 0), ("retract", -1.0)])
def test_plan_check_views_rejects_bad_settings(
    paper: tuple[CellModel, CellModel], path: GrindingPath, key: str, value: float
) -> None:
    true, _ = paper
    with pytest.raises(ValueError, match=key):
        plan_check_views(true.robot, path, nominal_blade_clamping(), np.eye(4), **{key: value})  # type: ignore[arg-type]


def test_a_strip_out_of_reach_is_named(paper: tuple[CellModel, CellModel], path: GrindingPath) -> None:
    true, nominal = paper
    far_belt = make_transform(np.eye(3), np.array([0.0, 0.0, -8000.0])) @ tool_in_base(
        default_belt_frame(), true
    )
    with pytest.raises(ValueError, match="strip 0"):
        plan_check_views(true.robot, path, nominal_blade_clamping(), far_belt, nominal=nominal.robot)


def _shifted(dx: float) -> np.ndarray:
    return make_transform(rot_z(np.array(dx * 1e-3)), np.array([dx, 0.0, 0.0]))


def test_waypoint_clampings_interpolate_within_a_strip_and_hold_at_its_ends(path: GrindingPath) -> None:
    s0 = np.flatnonzero(path.strip == 0)
    s1 = np.flatnonzero(path.strip == 1)
    views = CheckViews(q=np.zeros((3, 6)), waypoint=np.array([s0[2], s0[6], s1[3]]), retract=50.0)
    T = np.stack([_shifted(0.0), _shifted(0.4), _shifted(1.0)])
    out = waypoint_clampings(path, views, T, np.ones(3, bool))
    np.testing.assert_allclose(out[s0[4]], _shifted(0.2), atol=1e-9)  # halfway between the two views
    np.testing.assert_allclose(out[s0[0]], T[0])  # before the first view: held
    np.testing.assert_allclose(out[s0[-1]], T[1])  # after the last: held
    np.testing.assert_allclose(out[s1], np.broadcast_to(T[2], (len(s1), 4, 4)))
    # Strips without a usable view take the nearest usable one along the path.
    out = waypoint_clampings(path, views, T, np.array([True, True, False]))
    np.testing.assert_allclose(out[s1], np.broadcast_to(T[1], (len(s1), 4, 4)))


def test_waypoint_clampings_reject_bad_input(path: GrindingPath) -> None:
    views = CheckViews(q=np.zeros((2, 6)), waypoint=np.array([0, 5]), retract=50.0)
    with pytest.raises(ValueError, match="T_E_W, usable"):
        waypoint_clampings(path, views, np.stack([np.eye(4)] * 3), np.ones(3, bool))
    with pytest.raises(ValueError, match="no check view is usable"):
        waypoint_clampings(path, views, np.stack([np.eye(4)] * 2), np.zeros(2, bool))


def test_flange_targets_take_one_clamping_per_waypoint(path: GrindingPath) -> None:
    T_E_W = nominal_blade_clamping()
    T_T_B = invert(make_transform(np.eye(3), np.array([1500.0, 0.0, 800.0])))
    single = flange_targets(path, T_E_W, T_T_B)
    each = flange_targets(path, np.broadcast_to(T_E_W, (len(path), 4, 4)), T_T_B)
    np.testing.assert_allclose(each, single)
    with pytest.raises(ValueError, match="T_E_W: 3 clampings"):
        flange_targets(path, np.stack([T_E_W] * 3), T_T_B)


def test_the_prior_follows_the_merged_views_spread_within_bounds() -> None:
    assert local_prior_sigma(0.04) == 0.04
    assert local_prior_sigma(0.0) == 0.005  # a perfect calibration still leaves single-view noise
    assert local_prior_sigma(2.0) == 0.3  # views millimetres apart: a calibration to redo, not to follow
    for bad in (-0.1, float("nan")):
        with pytest.raises(ValueError, match="view_spread"):
            local_prior_sigma(bad)
