"""GET /api/characters/NAME/body.glb on a real server: every character's body, as glTF bound
to the skeleton the stream's hello describes; an unknown name is a counted 404."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
import websockets

from sparring.bench.live import Live, running
from tests.output.test_gltf import read_glb


@pytest.fixture(scope="module")
def live() -> Iterator[Live]:
    with running() as server:
        yield server


async def _hello(port: int) -> dict[str, object]:
    async with websockets.connect(f"ws://127.0.0.1:{port}/ws/stream") as ws:
        hello: dict[str, object] = json.loads(await ws.recv())
        return hello


def test_the_body_is_bound_to_the_streams_skeleton(live: Live) -> None:
    hello = asyncio.run(_hello(live.http_port))
    fighter = hello["fighters"][0]  # type: ignore[index]
    r = httpx.get(
        f"http://127.0.0.1:{live.http_port}/api/characters/{fighter['character']}/body.glb"
    )
    assert r.status_code == 200 and r.headers["content-type"] == "model/gltf-binary"
    doc, _ = read_glb(r.content)
    skeleton = fighter["skeleton"]
    n = len(skeleton["joints"])
    assert [node["name"] for node in doc["nodes"][:n]] == skeleton["joints"]
    offsets = np.array([node["translation"] for node in doc["nodes"][:n]])
    np.testing.assert_allclose(offsets, skeleton["offsets_m"], atol=1e-9)
    again = httpx.get(
        f"http://127.0.0.1:{live.http_port}/api/characters/{fighter['character']}/body.glb"
    )
    assert again.content == r.content  # built once, served the same


def test_every_character_has_a_body(live: Live) -> None:
    base = f"http://127.0.0.1:{live.http_port}"
    names = [c["name"] for c in httpx.get(base + "/api/characters").json()]
    gis = set()
    for name in names:
        r = httpx.get(f"{base}/api/characters/{name}/body.glb", timeout=30)
        assert r.status_code == 200, name
        gis.add(read_glb(r.content)[0]["meshes"][0]["extras"]["gi"])
    assert len(gis) == len(names)  # each its own gi


def test_an_unknown_character_is_a_counted_404(live: Live) -> None:
    base = f"http://127.0.0.1:{live.http_port}"
    before = httpx.get(base + "/api/health").json()["rejected"].get("http", {})
    r = httpx.get(base + "/api/characters/nobody/body.glb")
    assert r.status_code == 404 and "unknown character 'nobody'" in r.json()["detail"]
    after = httpx.get(base + "/api/health").json()["rejected"]["http"]
    assert after.get("not-found", 0) == before.get("not-found", 0) + 1


def test_the_coarse_level_of_detail_is_the_same_body_with_fewer_vertices(live: Live) -> None:
    """?lod=1 is for renderers that skin on the CPU: same bones, same gi, less than half the
    vertices; a level that does not exist is a 422 naming it."""
    base = f"http://127.0.0.1:{live.http_port}/api/characters/master/body.glb"
    fine, coarse = (read_glb(httpx.get(f"{base}?lod={k}", timeout=30).content)[0] for k in (0, 1))
    assert fine["skins"][0]["joints"] == coarse["skins"][0]["joints"]
    assert fine["meshes"][0]["extras"]["gi"] == coarse["meshes"][0]["extras"]["gi"]
    count = [d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]["count"]
             for d in (fine, coarse)]  # fmt: skip
    assert 2000 < count[1] < 0.5 * count[0]
    bad = httpx.get(f"{base}?lod=2")
    assert bad.status_code == 422 and "lod" in bad.text
