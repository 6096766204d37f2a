"""The skinned body in a real browser: every character is a three.js SkinnedMesh with a bone
per stream joint; during a strike the skin follows the bones (checked against forward
kinematics computed here from the frames the page drew) and never sinks into the floor;
the side silhouette is one region; walls and the supervisor's preview draw the same body."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import Page
from scipy import ndimage

from sparring.server.motion import kinematics
from sparring.server.motion.skeleton import Skeleton
from tests.web.conftest import Running, body_mask, hold, screenshot, wait_drawn, wait_until

SKINNED = """() => {
    const found = [];
    window.sparring.scene.traverse((o) => { if (o.isSkinnedMesh) found.push(o); });
    return found.map((m) => ({
        bones: m.skeleton.bones.map((b) => b.name), vertices: m.geometry.attributes.position.count,
    }));
}"""


def _post(server: Running, path: str, body: dict[str, Any]) -> dict[str, Any]:
    req = urllib.request.Request(
        server.base + path,
        data=json.dumps(body).encode(),
        method="POST",
        headers={"Authorization": f"Bearer {server.token}", "Content-Type": "application/json"},
    )
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            answer: dict[str, Any] = json.loads(r.read())
    except urllib.error.HTTPError as err:  # 409: refused, with the reason
        answer = json.loads(err.read())
    return answer


def _order(server: Running, order: str) -> int:
    """Order until accepted (a step or strike still running is refused); the order id."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        answer = _post(server, "/api/orders", {"order": order})
        if answer["accepted"]:
            return int(answer["order_id"])
        time.sleep(0.3)
    raise AssertionError(f"{order} was never accepted")


def test_every_character_is_a_skinned_mesh_with_a_bone_per_joint(
    open_page: Any, server: Running
) -> None:
    page = open_page("/?view=side")
    wait_drawn(page)
    names = [c["name"] for c in server.get("/api/characters")]
    try:
        for name in names:
            assert _post(server, "/api/character", {"name": name})["accepted"]
            page.wait_for_function(
                f"""window.sparring.fighters[0]?.character === '{name}'
                    && window.sparring.fighters[0].kind === 'skin'""",
                timeout=30_000,
            )
            joints = _skeleton(page)[0].names
            meshes = page.evaluate(SKINNED)
            assert len(meshes) == 1, f"{name}: {len(meshes)} skinned meshes"
            assert tuple(meshes[0]["bones"]) == joints, name
            assert meshes[0]["vertices"] > 5000
    finally:
        _post(server, "/api/character", {"name": "master"})
    assert not page.errors


def _skeleton(page: Page) -> tuple[Skeleton, dict[str, str]]:
    entry = page.evaluate(
        "(() => { const f = window.sparring.fighters[0]; "
        "return window.sparring.viewer.connection.skeletonFor(f.id, f.generation).skeleton; })()"
    )
    s = Skeleton(tuple(entry["joints"]), np.array(entry["parents"]), np.array(entry["offsets_m"]))
    return s, entry["strike_joints"]


def _frames(page: Page, start_s: float, end_s: float) -> list[dict[str, Any]]:
    return page.evaluate(
        """([a, b]) => window.sparring.viewer.history.frames
            .filter((f) => f.server_time_s >= a && f.server_time_s <= b)
            .map((f) => ({ frame_id: f.frame_id, t_s: f.server_time_s,
                           root: Array.from(f.fighters[0].root_position_m),
                           rotations: Array.from(f.fighters[0].local_rotations) }))""",
        [start_s, end_s],
    )


def _strike_joint_m(skeleton: Skeleton, frame: dict[str, Any], joint: str) -> np.ndarray:
    """Where the stream puts the strike joint: forward kinematics of the frame, in numpy."""
    lpos = skeleton.offsets_m.copy()
    lpos[0] = frame["root"]
    lrot = np.reshape(frame["rotations"], (-1, 4))
    return kinematics.forward(skeleton, lrot, lpos)[1][skeleton.names.index(joint)]


def _recorded_strike(
    page: Page, server: Running, order: str
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The strike's events by kind and every frame the page kept from its start to its end
    (held, so nothing moves). A page reconnecting mid-strike (a slow client can be dropped)
    keeps only part of it: then the strike is ordered again."""
    for _ in range(3):
        order_id = _order(server, order)
        events = page.wait_for_function(
            f"""(() => {{ const e = window.sparring.events.filter((e) => e.order_id === {order_id});
                        return e.some((x) => x.kind === 'strike_ended') && e; }})()""",
            timeout=20_000,
        ).json_value()
        hold(page)
        by_kind = {e["kind"]: e for e in events}
        frames = _frames(page, by_kind["strike_started"]["t_s"], by_kind["strike_ended"]["t_s"])
        if len(frames) > 20 and frames[0]["t_s"] - by_kind["strike_started"]["t_s"] < 0.05:
            return by_kind, frames
        page.evaluate("window.sparring.resume()")
    raise AssertionError(f"the page never kept a whole {order}")


@pytest.mark.parametrize("order", ["kick-left", "punch-right"])
def test_the_skin_follows_the_strike_and_stays_above_the_floor(
    open_page: Any, server: Running, order: str
) -> None:
    page = open_page("/?view=side")
    wait_drawn(page)
    by_kind, frames = _recorded_strike(page, server, order)
    skeleton, strike_joints = _skeleton(page)
    kind, side = order.split("-")
    joint = strike_joints[("foot_" if kind == "kick" else "fist_") + side]
    contact = min(frames, key=lambda f: abs(f["t_s"] - by_kind["contact"]["t_s"]))
    assert page.evaluate("(id) => window.sparring.poseFrame(id)", contact["frame_id"])
    idx = page.evaluate(f"window.sparring.strikeVertices(0)['{joint}']")
    skinned = np.array(page.evaluate("([i]) => window.sparring.skinnedVertices(0, i)", [idx]))
    at = _strike_joint_m(skeleton, contact, joint)
    far = np.linalg.norm(skinned - at, axis=1).max()
    assert len(idx) >= 3 and far < 0.03, f"{joint}'s vertices up to {far * 100:.1f} cm from it"
    lowest = page.evaluate(
        """(ids) => ids.map((id) => {
            window.sparring.poseFrame(id);
            return window.sparring.lowestVertex_m(0);
        })""",
        [f["frame_id"] for f in frames],
    )
    assert min(lowest) > -0.01, f"the skin went {-min(lowest) * 100:.1f} cm under the floor"
    page.evaluate("window.sparring.resume()")


def _silhouette(page: Page, name: str) -> np.ndarray:
    """The fighter alone, flat white on black, drawn once more and captured."""
    page.evaluate(
        """() => {
            const scene = window.sparring.scene;
            const bodies = [...window.sparring.viewer.bodies.values()];
            const fighters = new Set(bodies.map((b) => b.group));
            scene.children.filter((o) => !fighters.has(o)).forEach((o) => scene.remove(o));
            scene.traverse((o) => { if (o.name === 'contact shadow') o.visible = false; });
            scene.background = new scene.background.constructor(0x000000);
            scene.overrideMaterial = window.sparring.flatWhite();
            document.querySelectorAll('.hud').forEach((e) => { e.style.display = 'none'; });
        }"""
    )
    page.evaluate("window.sparring.resume()")
    hold(page)
    return screenshot(page, name).mean(axis=-1) > 128


def test_the_side_silhouette_is_one_connected_region(open_page: Any) -> None:
    page = open_page("/?view=side")
    wait_drawn(page)
    mask = _silhouette(page, "skin-silhouette-side")
    labels, count = ndimage.label(mask, structure=np.ones((3, 3)))
    sizes = np.bincount(labels.ravel())[1:]
    assert mask.sum() > 3000, "the silhouette is too small to judge"
    assert count == 1, f"{count} separate regions of {sorted(sizes)[::-1][:5]} px"


CASTS = """() => { const m = [];
    window.sparring.scene.traverse((o) => { if (o.isSkinnedMesh) m.push(o.castShadow); });
    return m; }"""


@pytest.mark.parametrize(("query", "lod"), [("", 1), ("?quality=high", 0)])
def test_a_software_renderer_draws_the_coarse_skin_with_contact_shadows_only(
    open_page: Any, query: str, lod: int
) -> None:
    """Headless Chromium rasterises on the CPU (SwiftShader): there the viewer loads the
    coarse body and it casts no light shadow (the fine one, skinned twice a frame for its
    shadow, drew at 0.63 of the capsules' rate), unless asked; the contact shadows stay."""
    page = open_page("/" + query)
    wait_drawn(page)
    info = page.evaluate("window.sparring.renderer")
    assert info["software"] and "SwiftShader" in info["name"], info
    assert (info["quality"], info["lod"]) == (("low", 1) if lod else ("high", 0))
    assert page.evaluate(CASTS) == [lod == 0]
    loaded = page.evaluate(
        """performance.getEntriesByType('resource').map((r) => r.name)
            .filter((n) => /body.glb/.test(n))"""
    )
    assert loaded and all(n.endswith(f"?lod={lod}") for n in loaded), loaded
    discs = """() => { let n = 0; window.sparring.scene.traverse((o) => {
        if (o.name === 'contact shadow' && o.visible) n++; }); return n; }"""
    assert page.evaluate(discs) == 2


def test_capsules_stay_as_a_debug_option(open_page: Any) -> None:
    page = open_page("/?body=capsules")
    wait_drawn(page)
    assert page.evaluate("window.sparring.fighters[0].kind") == "capsules"
    assert page.evaluate(SKINNED) == []


def test_a_wall_and_the_supervisors_preview_draw_the_skinned_body(
    open_page: Any, server: Running
) -> None:
    wall = open_page("/?wall=front", 480, 400)
    wait_drawn(wall)
    assert len(wall.evaluate(SKINNED)) == 1
    panel = open_page(f"/supervisor?token={server.token}", 1200, 800)
    panel.wait_for_function(
        """window.preview && window.preview.fighters.length > 0
           && window.preview.fighters[0].kind === 'skin' && window.preview.rendered.count > 3""",
        timeout=30_000,
    )
    meshes = panel.evaluate(SKINNED.replace("window.sparring.scene", "window.preview.scene"))
    assert len(meshes) == 1 and len(meshes[0]["bones"]) > 20
    drawn = "window.preview.rendered.frame_id"
    wait_until(lambda: panel.evaluate(drawn) is not None, 10, "a frame")
    box = panel.locator("#preview").bounding_box()
    assert box is not None
    shot = screenshot(panel, "supervisor-preview")
    x, y, w, h = (round(v) for v in (box["x"], box["y"], box["width"], box["height"]))
    assert body_mask(shot[y : y + h, x : x + w]).sum() > 50, "no gi in the preview"
    assert not panel.errors
