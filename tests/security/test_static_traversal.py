"""Static files cannot escape their folders: raw request targets, plain and (double-)encoded."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from sparring.bench.live import Live, running
from tests.security.rawhttp import get, status

# Files outside the two static folders, and something each would show if it were served.
SECRETS = {
    "pyproject.toml": b"[project]",
    "server/app.py": b"def run(",
    "clients/web/package.json": b'"dependencies"',
    "etc/passwd": b"root:",
}
UP = ["..", "%2e%2e", "%2E%2E", ".%2e", "%252e%252e", "%c0%ae%c0%ae", "..%00"]
SEP = ["/", "%2f", "%2F", "%252f", "\\", "%5c"]


def _targets() -> list[str]:
    out = []
    for mount, depth in (("/static", 3), ("/vendor/three", 4)):
        for up in UP:
            for sep in SEP:
                for rel in ("pyproject.toml", "server/app.py", "clients/web/package.json"):
                    climb = sep.join([up] * (depth if "clients" not in rel else depth - 3 + 1))
                    out.append(f"{mount}/{climb}{sep}{rel.replace('/', sep)}")
        out += [
            f"{mount}//etc/passwd",
            f"{mount}/%2fetc%2fpasswd",
            f"{mount}/{'../' * 12}etc/passwd",
            f"{mount}/{'%2e%2e%2f' * 12}etc/passwd",
            f"{mount}/..",
            f"{mount}/%2e%2e",
        ]
    return out


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running() as server:
        yield server


def test_the_static_folders_serve_their_own_files(live: Live) -> None:
    assert status(get(live.http_port, "/static/stream.js")) == 200
    assert b'"name": "three"' in get(live.http_port, "/vendor/three/package.json")


@pytest.mark.parametrize("target", _targets())
def test_traversal_attempts_answer_404_and_no_file(live: Live, target: str) -> None:
    response = get(live.http_port, target)
    assert status(response) == 404, (target, response[:200])
    for marker in SECRETS.values():
        assert marker not in response
