"""The named parameter set (issue 13, build item 3): names, groups, units, pack / unpack, in the
order the Jacobian's columns and the solver's steps use."""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel, ParameterSet, load_robot
from libcal.frames import twist_to_transform
from libcal.kinematics import sphere_centre_jacobian
from libcal.planning import uniform_joint_poses


@pytest.fixture(scope="module")
def ur10() -> CellModel:
    return CellModel(load_robot("ur10"), np.eye(4), np.array([1.0, 2.0, 150.0]))


def test_names_groups_and_units_of_a_robot_with_tilts(ur10: CellModel) -> None:
    params = ur10.parameters
    assert len(params) == 24 + 2 + 6 + 3
    assert params.names[:6] == ("a0", "a1", "a2", "a3", "a4", "a5")
    assert params.names[24:] == (
        "beta2",
        "beta3",
        "dBx",
        "dBy",
        "dBz",
        "deltaBx",
        "deltaBy",
        "deltaBz",
        "cEx",
        "cEy",
        "cEz",
    )
    assert params.group("dh") == slice(0, 26) and params.group("base") == slice(26, 32)
    assert params.group("sphere") == slice(32, 35)
    units = dict(zip(params.names, params.units, strict=True))
    assert [units[nm] for nm in ("a1", "alpha1", "d2", "theta2", "beta2", "dBx", "deltaBz", "cEz")] == [
        "mm",
        "rad",
        "mm",
        "rad",
        "rad",
        "mm",
        "rad",
        "mm",
    ]
    assert params.group_of()["beta3"] == "dh" and params.group_of()["cEx"] == "sphere"
    # the Jacobian has one column per name, in this order
    q = uniform_joint_poses(ur10.robot, 3, np.random.default_rng(0))
    assert sphere_centre_jacobian(ur10.robot, q, ur10.T_S_B, ur10.c_E)[1].shape[2] == len(params)


def test_pack_and_unpack_are_inverse_and_drive_the_update(ur10: CellModel) -> None:
    params = ur10.parameters
    step = params.pack({"beta3": 1e-4, "dBy": 0.5, "deltaBx": 1e-3, "cEz": -0.2, "d2": 0.3})
    parts = params.unpack(step)
    assert parts["dh"][params.index("beta3")] == 1e-4 and parts["dh"][params.index("d2")] == 0.3
    np.testing.assert_array_equal(parts["base"], [0, 0.5, 0, 1e-3, 0, 0])
    np.testing.assert_array_equal(parts["sphere"], [0, 0, -0.2])
    moved = ur10.updated(step)
    assert moved.robot.beta[3] == 1e-4 and moved.robot.d[1] == ur10.robot.d[1] + 0.3
    np.testing.assert_allclose(moved.T_S_B, ur10.T_S_B @ twist_to_transform(parts["base"]), atol=1e-15)
    np.testing.assert_allclose(moved.c_E, ur10.c_E + np.array([0.0, 0.0, -0.2]))


def test_unknown_names_groups_and_lengths_are_refused(ur10: CellModel) -> None:
    params = ur10.parameters
    with pytest.raises(ValueError, match=r"parameter 'beta1': unknown; valid: \['a0'"):
        params.pack({"beta1": 1.0})  # rows 1–2 of the UR10 are not parallel: no tilt there
    with pytest.raises(ValueError, match=r"group: unknown 'tool'"):
        params.group("tool")
    with pytest.raises(ValueError, match="vector"):
        params.unpack(np.zeros(33))
    assert ParameterSet.of_robot(load_robot("abb-irb6650s")).names[24] == "beta2"
