"""Calibrate → scan → register → plan → run on the true robot: the contact points land where intended.

The gauge of a sphere-based calibration ({E} is fixed only up to a turn and shift along z6, {B}
up to the base offsets) cancels between registration and path, because both use the same model;
this is the test of that, end to end, against the simulated truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel, MeasurementVolume
from libcal.blade import nuclear_blade, raster_path
from libcal.identification import Observations, calibrate_identified, linear_initial_model
from libcal.kinematics import forward_kinematics
from libcal.path import (
    T_T_P_CONTACT,
    blade_scan_poses,
    default_belt_frame,
    nominal_blade_clamping,
    plan_joint_path,
    tool_in_base,
)
from libcal.planning import physical_poses
from libcal.registration import prepare_model, register_scan
from libcal.simulation import BladeScanner, clamp_fixture, measure_centres, random_clamping, scan_blade


def _contact_errors(
    true: CellModel, model: CellModel, nominal: CellModel, seed: int
) -> tuple[np.ndarray, bool, bool]:
    """(N, 3) mm true contact points in {T} of the path planned on ``model`` (intended: 0), and
    whether the registration and the path were accepted."""
    rng = np.random.default_rng(seed)
    blade = nuclear_blade(n_span=60, n_chord=40)
    reg_model = prepare_model(blade.mesh, np.random.default_rng(1), spacing=1.5)
    T_true = random_clamping(nominal_blade_clamping(), rng)
    q_scan = blade_scan_poses(nominal, blade, nominal_blade_clamping())
    scan = scan_blade(
        true, q_scan, blade.mesh, T_true, rng, scanner=BladeScanner(n_x=200, n_y=120),
        fixture_E=clamp_fixture(blade.spec),
    )  # fmt: skip
    reg = register_scan(reg_model, model, scan.points_S, scan.pose_index, scan.q)
    path = raster_path(blade.spec, strips_per_side=2, spacing=40.0)
    T_T_S = default_belt_frame()
    plan = plan_joint_path(model.robot, path, reg.T_E_W, tool_in_base(T_T_S, model), nominal=nominal.robot)
    T_T_P = T_T_S @ true.T_S_B @ forward_kinematics(true.robot, plan.q) @ T_true @ path.T_W_P
    return np.asarray(T_T_P[:, :3, 3] - T_T_P_CONTACT[:3, 3]), reg.accepted, plan.feasible


@pytest.fixture(scope="module")
def observations(paper: tuple[CellModel, CellModel]) -> Observations:
    true, nominal = paper
    rng = np.random.default_rng(21)
    q = physical_poses(nominal, MeasurementVolume(), 60, rng)
    return Observations(q, measure_centres(true, q, rng, centre_sigma=0.0, repeatability=0.0))


@pytest.mark.slow
def test_identified_calibration_puts_the_path_on_the_belt(
    paper: tuple[CellModel, CellModel], observations: Observations
) -> None:
    true, nominal = paper
    model = calibrate_identified(observations, nominal).model
    e, registered, feasible = _contact_errors(true, model, nominal, seed=3)
    assert registered and feasible
    # Ideal calibration data: what is left is the registration's σ_z-driven micrometres.
    assert np.sqrt(np.mean(np.sum(e**2, axis=1))) < 0.01


@pytest.mark.slow
def test_the_hand_eye_only_model_misses_the_belt_by_millimetres(
    paper: tuple[CellModel, CellModel], observations: Observations
) -> None:
    true, nominal = paper
    model = linear_initial_model(nominal, observations)
    e, registered, _ = _contact_errors(true, model, nominal, seed=3)
    assert not registered  # the views disagree by millimetres: refused, not trusted
    assert np.sqrt(np.mean(np.sum(e**2, axis=1))) > 1.0
