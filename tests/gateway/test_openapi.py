"""The OpenAPI document: every operation has a stable id, errors are problem+json, bodies have examples."""

from __future__ import annotations

from gateway_helpers import Gateway

METHODS = ("get", "post", "put", "patch", "delete")


def test_operations_have_ids_and_problem_responses(gateway: Gateway) -> None:
    spec = gateway.client.get("/openapi.json").json()
    ops = [(path, m, op) for path, item in spec["paths"].items() for m, op in item.items() if m in METHODS]
    ids = [op["operationId"] for _, _, op in ops]
    assert len(ids) == len(set(ids)) and all(i[0].islower() and "_" not in i for i in ids)
    assert {
        "createCalibrationJob",
        "getCalibrationJob",
        "listCalibrationJobs",
        "cancelCalibrationJob",
        "activateCalibration",
        "getCalibrationReport",
        "uploadBladeModel",
        "uploadBladeScan",
        "getBladeScan",
        "getRobotState",
    } <= set(ids)
    assert "Problem" in spec["components"]["schemas"]
    for path, _, op in ops:
        if path.startswith("/v1/"):
            assert (
                "401" in op["responses"] and "application/problem+json" in op["responses"]["401"]["content"]
            )
    create = spec["paths"]["/v1/calibration-jobs"]["post"]
    assert set(create["responses"]["202"]["headers"]) == {"Location", "Retry-After"}
    body = spec["components"]["schemas"]["CalibrationJobCreate"]
    assert body["examples"][0]["job_order"] and body["additionalProperties"] is False
    assert spec["components"]["securitySchemes"]["APIKeyHeader"]["name"] == "X-API-Key"
