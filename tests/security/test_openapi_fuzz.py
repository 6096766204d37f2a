"""schemathesis against the served OpenAPI of a real server: no 5xx, answers as documented.

Each operation gets a bounded number of generated requests, valid (positive) and invalid
(negative), with the token so the supervised routes are exercised past the 401; the whole
file stays well under a minute. schemathesis's pytest plugin does not load under pytest 9,
so its strategies are driven by hypothesis directly.
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.config import SchemathesisConfig

from sparring.bench.live import Live, running

AUTH = {"Authorization": "Bearer test-token"}
EXAMPLES = 40
# Generated bodies, valid or not, may be larger than the fixture's 4 KiB limit: 413 is how
# the API documents that refusal, and schemathesis's default status lists omit it.
INVALID = [400, 401, 403, 404, 405, 406, 409, 413, 415, 422, 428, 429]
VALID = ["2xx", "3xx", 401, 403, 404, 409, 413, 429]
CONFIG = SchemathesisConfig.from_dict(
    {
        "checks": {
            "negative_data_rejection": {"expected-statuses": INVALID},
            "positive_data_acceptance": {"expected-statuses": VALID},
        }
    }
)


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running(max_body_bytes=4096) as server:
        yield server


def _operations(live: Live) -> list[schemathesis.APIOperation]:
    schema = schemathesis.openapi.from_url(
        f"http://127.0.0.1:{live.http_port}/openapi.json", config=CONFIG
    )
    return [result.ok() for result in schema.get_all_operations()]


def test_the_schema_lists_the_api(live: Live) -> None:
    labels = {op.label for op in _operations(live)}
    assert {"POST /api/orders", "POST /api/character", "GET /api/health"} <= labels


@pytest.mark.parametrize("mode", list(schemathesis.GenerationMode))
def test_every_generated_request_is_answered_as_documented(
    live: Live, mode: schemathesis.GenerationMode
) -> None:
    for op in _operations(live):
        if mode is schemathesis.GenerationMode.NEGATIVE and not (len(op.body) or len(op.query)):
            continue  # nothing to make invalid

        @settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
        @given(case=op.as_strategy(generation_mode=mode))
        def check(case: schemathesis.Case) -> None:
            case.call_and_validate(headers=AUTH)

        check()
    health = httpx.get(f"http://127.0.0.1:{live.http_port}/api/health").json()
    assert health["status"] == "ok" and health["rejected_total"] > 0
