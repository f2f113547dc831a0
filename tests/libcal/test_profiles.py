"""libcal.profiles: SE(3) interpolation, profile assembly and the latency from sweeps —
simulate → perturb → recover, with the motion and the truth built here independently."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from libcal.fitting import fit_sphere
from libcal.frames import invert, make_transform, rot_x
from libcal.profiles import (
    ProfileSet,
    Sweep,
    assemble_profiles,
    estimate_latency,
    interpolate_poses,
    se3_exp,
    se3_log,
    split_passes,
)
from libcal.simulation import LaserScanner, paper_cell, scan_profiles, sweep_motion

TRUE, NOMINAL = paper_cell()
CENTRE_S = np.array([5.0, 0.0, 250.0])
R_S_E = rot_x(np.pi)  # flange z towards the scanner's −z: the stem points away from the scanner
T_B_E_REF = invert(TRUE.T_S_B) @ make_transform(R_S_E, CENTRE_S - R_S_E @ TRUE.c_E)
D_B = TRUE.T_S_B[:3, :3].T @ np.array([0.0, 1.0, 0.0])  # across the laser plane y_S = 0
CLEAN = LaserScanner(sigma_z_near=0, sigma_z_far=0, lateral_sigma_fraction=0, dropout=0, outlier_fraction=0)


def _twist_matrix(xi: np.ndarray) -> np.ndarray:
    v, w = xi[:3], xi[3:]
    return np.array([[0, -w[2], w[1], v[0]], [w[2], 0, -w[0], v[1]], [-w[1], w[0], 0, v[2]], [0, 0, 0, 0]])


def test_interpolation_is_exact_on_a_constant_twist() -> None:
    T0 = make_transform(rot_x(0.4), np.array([900.0, -200.0, 1100.0]))
    xi = np.array([120.0, -40.0, 15.0, 0.3, -0.2, 0.5])  # mm/s, rad/s
    t = np.arange(0.0, 1.0, 0.004)
    stream = np.array([T0 @ expm(_twist_matrix(xi) * ti) for ti in t])
    query = np.random.default_rng(1).uniform(t[0], t[-1], 50)
    truth = np.array([T0 @ expm(_twist_matrix(xi) * ti) for ti in query])
    assert np.abs(interpolate_poses(t, stream, query) - truth).max() < 1e-9
    assert np.allclose(interpolate_poses(t, stream, t), stream, atol=1e-12)


def test_interpolation_refuses_extrapolation_and_unordered_times() -> None:
    stream = np.repeat(np.eye(4)[None], 3, axis=0)
    with pytest.raises(
        ValueError, match=r"query: time 0\.300000 s is outside the pose stream \[0\.000000, 0\.200000\]"
    ):
        interpolate_poses([0.0, 0.1, 0.2], stream, [0.3])
    with pytest.raises(ValueError, match=r"times: must increase strictly, sample 2 at 0\.100000 s"):
        interpolate_poses([0.0, 0.1, 0.1], stream, [0.05])
    with pytest.raises(ValueError, match=r"T: expected shape \(3, 4, 4\), got \(2, 4, 4\)"):
        interpolate_poses([0.0, 0.1, 0.2], stream[:2], [0.05])


def _sweep(latency: float, rng: np.random.Generator, scanner: LaserScanner | None = None) -> Sweep:
    """One period forward and back; the robot's clock is the true clock, the scanner's lags it."""
    period, amplitude = 2.0, 40.0
    t_robot = np.arange(-0.1, period + 0.1, 0.004)
    t_true = np.arange(0.0, period, 0.002)
    flange = sweep_motion(T_B_E_REF, D_B, amplitude, period, t_true)
    centres = (TRUE.T_S_B @ flange)[:, :3, :3] @ TRUE.c_E + (TRUE.T_S_B @ flange)[:, :3, 3]
    stem = -R_S_E @ TRUE.c_E / np.linalg.norm(TRUE.c_E)
    profiles = scan_profiles(centres, stem, t_true - latency, rng, scanner=scanner, pitch_scale=3)
    return Sweep(profiles, t_robot, sweep_motion(T_B_E_REF, D_B, amplitude, period, t_robot), T_B_E_REF)


def test_assembly_at_the_true_latency_puts_every_point_on_the_reference_sphere() -> None:
    sweep = _sweep(0.0123, np.random.default_rng(2), CLEAN)
    cloud = assemble_profiles(
        sweep.profiles, sweep.robot_times, sweep.T_B_E, NOMINAL.T_S_B, T_B_E_REF, 0.0123
    )
    r = np.linalg.norm(cloud - CENTRE_S, axis=1)
    # Noise-free at the true latency: off the sphere only by the chord error of interpolating
    # the 250 Hz stream of an accelerating sweep, a·Δt²/8 with a = A·(2π/P)².
    chord = 40.0 * (2 * np.pi / 2.0) ** 2 * 0.004**2 / 8
    on_sphere = np.abs(r - 30.0) < 1.01 * chord
    assert on_sphere.mean() > 0.8  # the rest: the stem and the chuck
    fit = fit_sphere(cloud, np.random.default_rng(0))
    assert np.abs(fit.centre - CENTRE_S).max() < 1e-6


@pytest.mark.parametrize("latency", [0.0, 0.0137, 0.040])
def test_latency_recovered_from_a_sweep_forward_and_back(latency: float) -> None:
    rng = np.random.default_rng(3)
    est = estimate_latency([_sweep(latency, rng)], NOMINAL.T_S_B, rng)
    assert abs(est.latency - latency) < 0.5e-3
    assert est.converged and est.std < 1e-4
    assert est.gap_rms < 0.01 <= est.gap_initial_rms or latency == 0.0
    assert 150.0 < est.sensitivity < 300.0  # twice the ~107 mm/s across the plane


def test_split_passes_by_the_motion_direction() -> None:
    sweep = _sweep(0.0, np.random.default_rng(4), CLEAN)
    fwd, bwd = split_passes(sweep.profiles, sweep.robot_times, sweep.T_B_E, NOMINAL.T_S_B)
    assert np.all(fwd.times < 1.0) and np.all(bwd.times > 1.0)  # out to +A first, then back
    assert len(fwd.points) > 1000 and len(bwd.points) > 1000


def test_a_sweep_one_way_is_refused() -> None:
    sweep = _sweep(0.0, np.random.default_rng(5), CLEAN)
    half = sweep.profiles.subset(sweep.profiles.times < 1.0)
    one_way = Sweep(half, sweep.robot_times, sweep.T_B_E, T_B_E_REF)
    with pytest.raises(ValueError, match="the backward pass has 0 points"):
        estimate_latency([one_way], NOMINAL.T_S_B, np.random.default_rng(0))


def test_profile_set_checks_its_indices() -> None:
    with pytest.raises(ValueError, match=r"profile: indices must lie in \[0, 2\), got \[0, 2\]"):
        ProfileSet(np.array([0.0, 1.0]), np.zeros((2, 2)), np.array([0, 2]))
    with pytest.raises(ValueError, match=r"points: expected shape \(N, 2\), got \(2, 3\)"):
        ProfileSet(np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([0, 1]))


_TWIST = st.lists(st.floats(-500.0, 500.0), min_size=3, max_size=3).flatmap(
    lambda v: st.lists(st.floats(-1.8, 1.8), min_size=3, max_size=3).map(lambda w: np.array([*v, *w]))
)


@settings(max_examples=200, deadline=None)
@given(_TWIST)
def test_se3_log_inverts_exp_below_pi(xi: np.ndarray) -> None:
    T = expm(_twist_matrix(xi))  # independent exponential
    assert np.allclose(se3_exp(xi), T, atol=1e-9)
    assert np.allclose(se3_exp(se3_log(T)), T, atol=1e-9)


def test_split_passes_needs_two_profiles() -> None:
    one = ProfileSet(np.array([0.0]), np.zeros((3, 2)), np.zeros(3, dtype=np.int64))
    stream = np.repeat(np.eye(4)[None], 2, axis=0)
    with pytest.raises(ValueError, match="profiles: a sweep needs at least 2 profiles, got 1"):
        split_passes(one, [0.0, 1.0], stream, np.eye(4))


def test_a_wrong_prior_rotation_does_not_bias_the_latency() -> None:
    # Both passes cover the same positions, so a prior T_S_B rotated by 2° maps them alike: the
    # gap, and so the latency, does not see it (the cloud is then sheared about the reference).
    rng = np.random.default_rng(9)
    tilted = make_transform(rot_x(np.deg2rad(2.0)), np.zeros(3)) @ NOMINAL.T_S_B
    est = estimate_latency([_sweep(0.025, rng)], tilted, rng)
    assert abs(est.latency - 0.025) < 0.5e-3 and est.converged
