"""Registration: simulate a clamped blade, scan it, recover the clamping; refuse what must be refused."""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel
from libcal.blade import Blade, aviation_blade, box_mesh
from libcal.frames import invert, make_transform, rotvec_to_matrix, transform_points
from libcal.path import blade_scan_poses, nominal_blade_clamping
from libcal.registration import (
    RegistrationModel,
    RegistrationSettings,
    prepare_model,
    principal_axes_candidates,
    register_points,
    register_scan,
    scan_to_flange,
)
from libcal.simulation import BladeScanner, clamp_fixture, random_clamping, scan_blade

#: Stated tolerance: RMS over the blade's vertices between recovered and true placement, on a coarse
#: mesh with ~25k points of σ_z = 0.02 mm. The bench's 1M-point figure is far below it.
TOLERANCE_MM = 0.015


def _rms(blade: Blade, T_a: np.ndarray, T_b: np.ndarray) -> float:
    v = blade.mesh.vertices
    return float(np.sqrt(np.mean(np.sum((transform_points(T_a, v) - transform_points(T_b, v)) ** 2, axis=1))))


@pytest.mark.parametrize("seed", [11, 12])
def test_clamping_error_is_recovered_without_a_prior(
    paper: tuple[CellModel, CellModel],
    blade: Blade,
    blade_model: RegistrationModel,
    scan_poses: np.ndarray,
    seed: int,
    small_scanner: BladeScanner,
) -> None:
    true, _ = paper
    rng = np.random.default_rng(seed)
    T_true = random_clamping(nominal_blade_clamping(), rng, max_offset=3.0, max_angle_deg=3.0)
    assert _rms(blade, T_true, nominal_blade_clamping()) > 1.0  # the error to recover is real
    scan = scan_blade(
        true, scan_poses, blade.mesh, T_true, rng, scanner=small_scanner, fixture_E=clamp_fixture(blade.spec)
    )
    res = register_scan(blade_model, true, scan.points_S, scan.pose_index, scan.q)
    assert res.accepted, res.message
    assert _rms(blade, res.T_E_W, T_true) < TOLERANCE_MM
    assert 0.7 < res.fitness < 0.95  # the fixture's points are clutter, not inliers
    assert res.inlier_rmse == pytest.approx(0.018, rel=0.3)  # σ_z along rays at an angle
    assert res.covariance.shape == (6, 6) and np.allclose(res.covariance, res.covariance.T)
    assert np.all(np.linalg.eigvalsh(res.covariance) > 0)
    assert set(res.timings) == {"map", "coarse", "medium", "fine", "quality", "total"}


def test_prior_start_recovers_the_clamping(
    paper: tuple[CellModel, CellModel],
    blade: Blade,
    blade_model: RegistrationModel,
    scan_poses: np.ndarray,
    small_scanner: BladeScanner,
) -> None:
    true, _ = paper
    rng = np.random.default_rng(21)
    T_true = random_clamping(nominal_blade_clamping(), rng)
    scan = scan_blade(true, scan_poses, blade.mesh, T_true, rng, scanner=small_scanner)
    res = register_scan(
        blade_model, true, scan.points_S, scan.pose_index, scan.q, T_E_W_prior=nominal_blade_clamping()
    )
    # The prior is one hypothesis among the searched ones; all are scored after their fine fit.
    assert res.accepted and res.candidate_scores[0] > 0.9
    assert np.all(np.diff(res.candidate_scores) <= 0)
    assert _rms(blade, res.T_E_W, T_true) < TOLERANCE_MM


def test_scan_of_the_wrong_blade_is_refused(
    paper: tuple[CellModel, CellModel], blade_model: RegistrationModel, small_scanner: BladeScanner
) -> None:
    true, nominal = paper
    wrong = aviation_blade(n_span=30, n_chord=20)
    q = blade_scan_poses(nominal, wrong, nominal_blade_clamping())
    scan = scan_blade(
        true, q, wrong.mesh, nominal_blade_clamping(), np.random.default_rng(5), scanner=small_scanner
    )
    res = register_scan(blade_model, true, scan.points_S, scan.pose_index, scan.q)
    assert not res.accepted
    assert "fitness" in res.message


def test_symmetric_part_is_refused_as_ambiguous(
    paper: tuple[CellModel, CellModel], scan_poses: np.ndarray, small_scanner: BladeScanner
) -> None:
    true, _ = paper
    box = box_mesh([-150, -60, 0], [150, 60, 300])
    scan = scan_blade(
        true, scan_poses, box, nominal_blade_clamping(), np.random.default_rng(6), scanner=small_scanner
    )
    model = prepare_model(box, np.random.default_rng(1), spacing=2.0)
    res = register_scan(model, true, scan.points_S, scan.pose_index, scan.q)
    assert not res.accepted
    assert "ambiguous" in res.message


def test_too_little_overlap_is_refused(
    paper: tuple[CellModel, CellModel],
    blade: Blade,
    blade_model: RegistrationModel,
    scan_poses: np.ndarray,
    small_scanner: BladeScanner,
) -> None:
    true, _ = paper
    T_true = nominal_blade_clamping()
    scan = scan_blade(
        true, scan_poses[:1], blade.mesh, T_true, np.random.default_rng(8), scanner=small_scanner
    )
    P = scan_to_flange(true, scan.points_S, scan.pose_index, scan.q)
    patch = P[np.abs(P[:, 2] - 400.0) < 40.0]  # a 80 mm band of one side
    res = register_points(blade_model, patch, T_E_W_prior=T_true)
    assert not res.accepted
    assert "overlap" in res.message


def test_scan_to_flange_inverts_the_cell_model(paper: tuple[CellModel, CellModel]) -> None:
    true, _ = paper
    rng = np.random.default_rng(2)
    q = rng.uniform(-0.5, 0.5, (3, 6))
    p_E = rng.normal(size=(30, 3)) * 100
    idx = np.repeat(np.arange(3), 10)
    p_S = transform_points(true.T_S_E(q)[idx], p_E)
    assert np.allclose(scan_to_flange(true, p_S, idx, q), p_E, atol=1e-9)
    with pytest.raises(ValueError, match=r"pose_index: entries must lie in \[0, 2\]"):
        scan_to_flange(true, p_S, idx + 1, q)
    with pytest.raises(ValueError, match=r"points_S: expected shape \(N, 3\)"):
        scan_to_flange(true, p_S[:, :2], idx, q)


def test_principal_axes_candidates_contain_the_truth(blade_model: RegistrationModel) -> None:
    rng = np.random.default_rng(4)
    T_W_E = make_transform(rotvec_to_matrix(np.array([0.3, -0.2, 1.0])), np.array([10.0, -40.0, 250.0]))
    pts_E = transform_points(invert(T_W_E), blade_model.points)
    cands = principal_axes_candidates(blade_model, pts_E + rng.normal(0, 0.02, pts_E.shape))
    err = [np.abs(c - T_W_E).max() for c in cands]
    assert min(err) < 1e-2
    assert all(abs(np.linalg.det(c[:3, :3]) - 1) < 1e-9 for c in cands)


def test_settings_and_inputs_are_checked(blade_model: RegistrationModel) -> None:
    with pytest.raises(ValueError, match="ambiguity_ratio"):
        RegistrationSettings(ambiguity_ratio=0.0)
    with pytest.raises(ValueError, match="points_E: need at least 100 points"):
        register_points(blade_model, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="T_E_W_prior: rotation block"):
        register_points(blade_model, np.zeros((200, 3)), T_E_W_prior=2 * np.eye(4))


@pytest.mark.slow
def test_pitched_views_pin_the_span_against_calibration_error(
    paper: tuple[CellModel, CellModel],
    blade: Blade,
    blade_model: RegistrationModel,
    small_scanner: BladeScanner,
) -> None:
    # Joint offsets 0.05 mrad wrong make the views disagree by about a tenth of a millimetre. Views
    # square to the sides leave the twisted blade nearly free to screw along its span, and the
    # registration slides by millimetres; views that also see the tip cap and the root block's top
    # face (the default pitch) hold it several times closer.
    true, nominal = paper
    n = true.robot.n_joints
    errors: dict[float, list[float]] = {0.0: [], 30.0: []}
    for pitch_deg, errs in errors.items():
        q = blade_scan_poses(nominal, blade, nominal_blade_clamping(), pitch_deg=pitch_deg)
        for seed in range(4):
            delta = np.zeros(4 * n)
            delta[3 * n :] = np.random.default_rng(seed).normal(0.0, 5e-5, n)
            wrong = CellModel(true.robot.with_errors(delta), true.T_S_B, true.c_E)
            rng = np.random.default_rng(10 + seed)
            T_true = random_clamping(nominal_blade_clamping(), rng)
            scan = scan_blade(
                true, q, blade.mesh, T_true, rng, scanner=small_scanner, fixture_E=clamp_fixture(blade.spec)
            )
            res = register_scan(blade_model, wrong, scan.points_S, scan.pose_index, scan.q)
            errs.append(_rms(blade, res.T_E_W, T_true))
    square, pitched = np.median(errors[0.0]), np.median(errors[30.0])
    assert square > 1.0
    assert pitched < 0.25 * square


@pytest.mark.slow
def test_a_view_off_the_others_shows_in_the_view_offsets(
    paper: tuple[CellModel, CellModel],
    blade: Blade,
    blade_model: RegistrationModel,
    scan_poses: np.ndarray,
    small_scanner: BladeScanner,
) -> None:
    true, _ = paper
    rng = np.random.default_rng(31)
    T_true = random_clamping(nominal_blade_clamping(), rng)
    scan = scan_blade(true, scan_poses, blade.mesh, T_true, rng, scanner=small_scanner)
    good = register_scan(blade_model, true, scan.points_S, scan.pose_index, scan.q)
    assert good.view_offsets.shape == (len(scan_poses),)
    assert good.view_spread < 0.005  # consistent views: microns apart
    # View 1 measured 0.25 mm too far along the ray, as a calibration error at that pose would.
    points = scan.points_S.copy()
    one = scan.pose_index == 1
    points[one] += 0.25 * points[one] / np.linalg.norm(points[one], axis=1, keepdims=True)
    bad = register_scan(blade_model, true, points, scan.pose_index, scan.q)
    assert bad.view_spread > 0.1
    offsets = np.abs(bad.view_offsets - np.median(bad.view_offsets))
    assert int(np.argmax(offsets)) == 1
