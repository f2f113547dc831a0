"""Schemathesis against the OpenAPI document: no 5xx and no schema violations.

By default a smoke of a few cases per operation runs with the suite (seconds). The full run is
opt-in: ``GRINDCELL_SCHEMATHESIS=1 python -m pytest tests/gateway/test_schemathesis.py`` (about
two and a half minutes on two cores); ``GRINDCELL_SCHEMATHESIS_EXAMPLES`` sets the generated
cases per operation (default 500 when opted in, :data:`SMOKE_EXAMPLES` otherwise). At the end the
module prints how many cases each operation was sent: valid ones, invalid ones with the admin
key, and ones whose key itself is missing or malformed (those must get a 401).

Every case goes in-process to one app instance (schemathesis's ASGI transport; one lifespan,
one database for the module) and the bus is the in-process fake with no solver, so jobs stay
queued, nothing drives a robot and no reply is waited for. A case costs 1–40 ms, most of it
schemathesis generating the data.
"""

from __future__ import annotations

import os
import tempfile
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from fake_bus import FakeBus
from fastapi.testclient import TestClient
from gateway_helpers import ADMIN_KEY, settings_for
from hypothesis import HealthCheck, settings
from schemathesis import GenerationMode, checks
from schemathesis.schemas import BaseSchema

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
#: Generated cases per operation of the smoke in the default suite.
SMOKE_EXAMPLES = 5
FULL = os.environ.get("GRINDCELL_SCHEMATHESIS") == "1"
EXAMPLES = int(os.environ.get("GRINDCELL_SCHEMATHESIS_EXAMPLES", "500" if FULL else str(SMOKE_EXAMPLES)))
#: Cases sent, by operation and whether they carried the admin key (reported at the end).
COUNTS: Counter[tuple[str, str, bool]] = Counter()

_TMP = Path(tempfile.mkdtemp(prefix="gw-st-"))
APP = create_app(settings_for(_TMP), lambda _: FakeBus(_TMP / "runs", alive=["robot_adapter"]))


def _schema(mode: GenerationMode) -> BaseSchema:
    """The app's OpenAPI, generating ``mode`` cases only. /readyz is left out: it answers 503 by
    design here (no solver on the fake bus). The schema is read from the app without its lifespan;
    the lifespan (database, engines) runs in the module fixture."""
    loaded = schemathesis.openapi.from_asgi("/openapi.json", APP).exclude(path="/readyz")
    loaded.config.generation.update(modes=[mode])
    return loaded


#: Schema-valid requests (each with the admin key), and requests that violate the schema somewhere
#: (a parameter, the body, or the key itself): generated apart, so each gets its own case count.
positive = _schema(GenerationMode.POSITIVE)
negative = _schema(GenerationMode.NEGATIVE)


@schemathesis.serializer(
    "model/stl", "model/obj", "application/vnd.grindcell.ply", "application/vnd.grindcell.blade-scan+npz"
)
def _binary(ctx: object, value: object) -> bytes:
    """Generated bodies of the binary upload types, as bytes."""
    return value if isinstance(value, bytes) else str(value).encode()


class _AdminKey:
    """The admin key on every case, set on the case itself so that the checks see it. Schemathesis
    leaves it off the cases whose point is a missing or malformed key (those must get a 401); a key
    passed to ``call`` instead would put it back and make such a case look wrongly accepted."""

    def get(self, case: schemathesis.Case, ctx: object) -> str:
        return ADMIN_KEY

    def set(self, case: schemathesis.Case, data: str, ctx: object) -> None:
        case.headers["X-API-Key"] = data


def _report(counts: Counter[tuple[str, str, bool]]) -> list[str]:
    """One line per operation: valid cases, and invalid ones with the admin key and without a valid key."""
    ops = sorted({op for op, _, _ in counts})
    valid = {op: counts[op, "positive", True] + counts[op, "positive", False] for op in ops}
    lines = [
        f"  {valid[op]:5d} valid {counts[op, 'negative', True]:5d} invalid {counts[op, 'negative', False]:5d}"
        f" invalid key  {op}"
        for op in ops
    ]
    head = f"schemathesis: {sum(counts.values())} cases over {len(ops)} operations"
    if ops:
        head += f" (valid cases per operation: min {min(valid.values())}, max {max(valid.values())})"
    return [head, *lines]


@pytest.fixture(scope="module", autouse=True)
def _lifespan(request: pytest.FixtureRequest) -> Iterator[None]:
    """Run the app's lifespan around the module; say how many cases each operation was sent."""
    with TestClient(APP):
        yield
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None and capture is not None and COUNTS:
        with capture.global_and_fixture_disabled():
            for line in _report(COUNTS):
                reporter.write_line(line)


def _conforms(case: schemathesis.Case, kind: str) -> None:
    response = case.call_and_validate(checks=CHECKS)
    keyed = case.headers.get("X-API-Key") == ADMIN_KEY
    COUNTS[case.operation.label, kind, keyed] += 1
    assert response.status_code != 401 or not keyed, "the admin key did not reach the gateway"


@positive.parametrize()
@positive.auth.apply(_AdminKey)
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_valid_requests_conform(case: schemathesis.Case) -> None:
    """Every response to a valid request is documented, matches its schema, and is never a 5xx."""
    _conforms(case, "positive")


@negative.parametrize()
@negative.auth.apply(_AdminKey)
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_invalid_requests_are_refused(case: schemathesis.Case) -> None:
    """Every schema-violating request gets a documented 4xx problem, never a 2xx or a 5xx."""
    _conforms(case, "negative")
