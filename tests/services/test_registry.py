"""The one registry of robots and methods: the CLI's choices, the schema's enum and the
dispatch all come from it, and a robot file is all a new built-in robot needs."""

from __future__ import annotations

import json
import typing
from pathlib import Path

import pytest

from libcal.robots import available_robots, load_robot
from schemas.calibration import CalibrationMethod
from services.cli.main import calibrate_command
from services.io import CalibrationData
from services.workflows import calibrate
from services.workflows.registry import DEFAULT_METHOD, DEFAULT_ROBOT, METHODS, method_info, robot_names

SCHEMAS = Path(__file__).resolve().parents[2] / "schemas" / "jsonschema"


def test_the_result_schema_and_the_cli_offer_exactly_the_registered_methods() -> None:
    enum = json.loads((SCHEMAS / "calibration-result.json").read_text())["properties"]["method"]["enum"]
    hints = typing.get_type_hints(calibrate_command, include_extras=True)
    declared = typing.get_args(typing.get_args(hints["method"])[0])  # Annotated[Literal[...], Option]
    assert list(METHODS) == enum == list(declared) == ["identified", "paper", "reference-6"]
    assert typing.get_type_hints(calibrate_command)["method"] == typing.get_args(hints["method"])[0]
    assert calibrate_command.__defaults__ is not None and DEFAULT_METHOD in calibrate_command.__defaults__


@pytest.mark.parametrize("name", METHODS)
def test_every_method_has_an_estimator_and_a_summary(name: str) -> None:
    info = method_info(typing.cast(CalibrationMethod, name))
    assert info.name == name and info.summary
    assert (info.one_step is None) == (name == "identified")


def test_an_unregistered_method_is_refused_naming_the_choices() -> None:
    with pytest.raises(ValueError, match=r"^method: unknown 'kalman'; choose one of \['identified', "):
        calibrate(typing.cast(CalibrationData, None), typing.cast(CalibrationMethod, "kalman"))


def test_the_default_robot_is_a_shipped_robot_file() -> None:
    assert DEFAULT_ROBOT in robot_names() == available_robots()
    assert load_robot(DEFAULT_ROBOT).n_joints == 6
