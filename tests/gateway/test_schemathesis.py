"""Schemathesis against the OpenAPI document: no 5xx and no schema violations (opt-in, slow).

Run with ``GRINDCELL_SCHEMATHESIS=1 python -m pytest tests/gateway/test_schemathesis.py``;
``GRINDCELL_SCHEMATHESIS_EXAMPLES`` sets the cases per operation (default 500). The bus is the
in-process fake with no solver, so jobs stay queued and nothing drives a robot.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from conftest import ADMIN_KEY, settings_for
from fake_bus import FakeBus
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis import checks

from services.gateway.app import create_app

#: No 5xx, and every status, content type, header and body as documented. Not included:
#: ``positive_data_acceptance`` (cross-field rules such as "poses or plan, not both" are not
#: expressible in JSON Schema, so a schema-valid body may rightly get a 422).
CHECKS = [
    checks.not_a_server_error,
    checks.status_code_conformance,
    checks.content_type_conformance,
    checks.response_headers_conformance,
    checks.response_schema_conformance,
    checks.allow_header_conformance,
    checks.negative_data_rejection,
]
ENABLED = os.environ.get("GRINDCELL_SCHEMATHESIS") == "1"
EXAMPLES = int(os.environ.get("GRINDCELL_SCHEMATHESIS_EXAMPLES", "500"))
pytestmark = pytest.mark.skipif(not ENABLED, reason="opt-in: set GRINDCELL_SCHEMATHESIS=1 (minutes)")


def _app() -> Iterator[object]:
    tmp = Path(tempfile.mkdtemp(prefix="gw-st-"))
    app = create_app(settings_for(tmp), lambda _: FakeBus(tmp / "runs", alive=["robot_adapter"]))
    with TestClient(app):  # runs the lifespan: database, engines
        yield app


@schemathesis.serializer("model/stl", "model/obj", "application/vnd.grindcell.ply")
def _binary(ctx: object, value: object) -> bytes:
    """Generated bodies of the binary upload types, as bytes."""
    return value if isinstance(value, bytes) else str(value).encode()


_running = _app()
schema = None
if ENABLED:
    # /readyz answers 503 by design here (no solver on the fake bus).
    schema = schemathesis.openapi.from_asgi("/openapi.json", next(_running)).exclude(path="/readyz")


@pytest.fixture(scope="module", autouse=True)
def _stop_app() -> Iterator[None]:
    """Leave the app's lifespan at the end (its portal thread would keep the process alive)."""
    yield
    _running.close()


if schema is not None:

    @schema.parametrize()
    @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
    def test_api_conforms(case: schemathesis.Case) -> None:
        """Every response is documented, matches its schema, and is never a 5xx."""
        case.call_and_validate(headers={"X-API-Key": ADMIN_KEY}, checks=CHECKS)
