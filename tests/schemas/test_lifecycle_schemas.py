"""The lifecycle documents: schema ids, defaults in step with libcal, backwards compatibility."""

from __future__ import annotations

import json
from dataclasses import asdict

import pytest
from pydantic import ValidationError

from libcal import MeasurementVolume
from libcal.verification import AcceptanceThresholds as LibThresholds
from schemas import AcceptanceThresholds, AcceptanceThresholdsFile, CalibrationResultDocument, VolumeSpec
from schemas.export import rendered_schemas

NEW_DOCUMENTS = (
    "acceptance-thresholds",
    "activation",
    "calibration-comparison",
    "pose-plan",
    "recheck-report",
)


@pytest.mark.parametrize("name", NEW_DOCUMENTS)
def test_new_documents_require_their_schema_id(name: str) -> None:
    schema = json.loads(rendered_schemas()[f"{name}.json"])
    assert schema["required"][0] == "schema_id"
    assert schema["properties"]["schema_id"]["const"] == f"grindcell.{name}/1"


def test_defaults_are_libcals() -> None:
    assert AcceptanceThresholds().model_dump() == LibThresholds().as_dict()
    assert VolumeSpec().model_dump() == asdict(MeasurementVolume())


def test_thresholds_file_keeps_defaults_and_disables_with_null() -> None:
    f = AcceptanceThresholdsFile.model_validate({"holdout_rms_max": None, "paper_e_max": 0.1})
    assert f.holdout_rms_max is None and f.paper_e_max == 0.1 and f.residual_rms_max == 0.08
    with pytest.raises(ValidationError, match="greater than 0"):
        AcceptanceThresholdsFile.model_validate({"holdout_rms_max": 0})


def test_result_without_the_new_fields_is_still_valid() -> None:
    """A result written before acceptance/holdout/cell_id/version existed still validates."""
    schema = json.loads(rendered_schemas()["calibration-result.json"])
    for field in ("acceptance", "holdout", "cell_id", "version"):
        assert field in schema["properties"] and field not in schema["required"]
        assert CalibrationResultDocument.model_fields[field].default is None
