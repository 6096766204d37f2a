"""The supervisor panel drives the fighter: the left-kick key starts a strike the viewer shows
as a different pose, and the character picker changes the rendered body's height."""

from __future__ import annotations

import json
import time
import urllib.request
from typing import Any

import numpy as np
from playwright.sync_api import Page

from sparring.server.behaviour.fighter import CHARACTER_FADE_S
from tests.web.conftest import Running, body_mask, hold, screenshot, wait_drawn, wait_until

HEIGHTS_M = {"kid": 1.451, "giant": 2.012}  # server/data/characters/*.json


def _panel(open_page: Any, server: Running) -> Page:
    panel: Page = open_page(f"/supervisor?token={server.token}", 1200, 800)
    panel.wait_for_function(
        "window.panel && window.panel.linkState === 'connected' && window.panel.authed"
    )
    return panel


def _order_until_accepted(panel: Page, key: str, order: str) -> None:
    """Press the key; a refusal (a step or strike still running) shows its reason: press again."""
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        seen = panel.evaluate("window.panel.messages.length")
        panel.keyboard.press(key)
        panel.wait_for_function(
            f"""window.panel.messages.slice({seen}).some(m => m.text.startsWith('{order} accepted')
                || m.text.startsWith('{order} refused'))"""
        )
        said = panel.evaluate(f"window.panel.messages.slice({seen}).map(m => m.text)")
        if any(t.startswith(f"{order} accepted") for t in said):
            return
        assert any("refused: " in t and len(t.split("refused: ")[1]) > 3 for t in said), said
        time.sleep(0.3)
    raise AssertionError(f"{order} was never accepted")


def _feet(viewer: Page) -> tuple[float, float]:
    j = viewer.evaluate("window.sparring.fighters[0].joints_m")
    return j["LeftToeTip"][1], j["RightToeTip"][1]


def test_left_kick_key_starts_a_strike_seen_as_another_pose(
    open_page: Any, server: Running
) -> None:
    viewer = open_page("/?view=side")
    panel = _panel(open_page, server)
    wait_drawn(viewer)
    hold(viewer)
    before = body_mask(screenshot(viewer, "kick-before"))
    guard_feet = _feet(viewer)
    viewer.evaluate("window.sparring.resume()")

    def frozen_with_the_foot_up() -> tuple[float, float] | None:
        # Software rendering draws a few frames a second: freeze one, then look at it.
        hold(viewer)
        left, right = _feet(viewer)
        if left > guard_feet[0] + 0.2 and left > right + 0.2:
            return left, right
        viewer.evaluate("window.sparring.resume()")
        return None

    # A loaded software renderer can draw no frame in the kick's half second with the foot
    # up: then the next kick is watched (the pose looked for is the same).
    # Counted over the session: the page's event list keeps only the last 100.
    started = "window.sparring.count('strike_started')"
    ended = "window.sparring.count('strike_ended')"
    for attempt in range(3):
        seen = viewer.evaluate(started)
        _order_until_accepted(panel, "a", "kick-left")
        viewer.wait_for_function(f"{started} > {seen}", timeout=10_000)
        ends = viewer.evaluate(ended)

        def up_or_over(ends: int = ends) -> object:
            return frozen_with_the_foot_up() or (viewer.evaluate(f"{ended} > {ends}") and "over")

        if wait_until(up_or_over, 10, "the kick's end") != "over":
            break
        assert attempt < 2, "no drawn frame showed the left foot up in three kicks"
    during = body_mask(screenshot(viewer, "kick-left-during"))
    overlap = (before & during).sum() / max((before | during).sum(), 1)
    assert overlap < 0.75, f"the kicking body looks too much like the guard ({overlap:.2f} overlap)"
    viewer.evaluate("window.sparring.resume()")
    panel.wait_for_function(
        """[...document.querySelectorAll('#strikes tr')]
             .some(r => /kick-left/.test(r.textContent) && /(hit|dodged)/.test(r.textContent))""",
        timeout=10_000,
    )
    screenshot(panel, "supervisor-after-kick")


def _height_px(viewer: Page) -> int:
    fighter = viewer.evaluate("window.sparring.fighters[0]")
    mask = body_mask(screenshot(viewer, f"character-{fighter['character']}"), fighter["look"]["gi"])
    rows = np.flatnonzero(mask.any(axis=1))
    return int(rows[-1] - rows[0])


def _switch(panel: Page, viewer: Page, name: str) -> float:
    """Switch to ``name``; hold the viewer on a frame of the new body drawn after the pose's
    cross-fade from the old one (server time, from the change's event), not after a delay:
    a software renderer draws a few frames a second."""
    before_s = viewer.evaluate("window.sparring.rendered.server_time_s")  # drawn: behind the server
    panel.select_option("#character-pick", name)
    panel.click("#character-apply")
    changed = f"""window.sparring.events.findLast((e) => e.kind === 'character_changed'
        && e.character === '{name}' && e.t_s > {before_s})"""
    viewer.wait_for_function(changed, timeout=10_000)
    settled_s = viewer.evaluate(f"({changed}).t_s") + CHARACTER_FADE_S
    drawn_after = f"""() => window.sparring.fighters[0]?.character === '{name}'
        && window.sparring.fighters[0].kind === 'skin'
        && window.sparring.rendered.server_time_s > {settled_s}"""
    viewer.wait_for_function(drawn_after, timeout=20_000)
    hold(viewer)
    assert viewer.evaluate(drawn_after), "the held frame is the new body, past the fade"
    f = viewer.evaluate("window.sparring.fighters[0]")
    return float(f["max_m"][1] - f["min_m"][1])


def test_switching_the_character_changes_the_rendered_height(
    open_page: Any, server: Running
) -> None:
    viewer = open_page("/?view=side")  # orthographic: pixel heights are proportional to metres
    panel = _panel(open_page, server)
    wait_drawn(viewer)
    try:
        kid_m = _switch(panel, viewer, "kid")
        kid_px = _height_px(viewer)
        viewer.evaluate("window.sparring.resume()")
        giant_m = _switch(panel, viewer, "giant")
        giant_px = _height_px(viewer)
    finally:
        body = json.dumps({"name": "master"}).encode()
        req = urllib.request.Request(
            server.base + "/api/character",
            data=body,
            method="POST",
            headers={"Authorization": f"Bearer {server.token}", "Content-Type": "application/json"},
        )
        urllib.request.urlopen(req, timeout=5).close()
    expected = HEIGHTS_M["giant"] / HEIGHTS_M["kid"]
    assert abs(giant_m / kid_m - expected) < 0.1 * expected, (kid_m, giant_m)
    assert abs(giant_px / kid_px - expected) < 0.12 * expected, (kid_px, giant_px)


def test_the_autonomous_box_turns_autonomy_on_and_off(open_page: Any, server: Running) -> None:
    panel = _panel(open_page, server)
    box = panel.locator("#autonomous")
    assert not box.is_checked() and server.get("/api/state")["autonomous"] is False
    box.check()
    wait_until(
        lambda: server.get("/api/state")["autonomous"] is True, 5.0, "autonomy never turned on"
    )
    panel.wait_for_function("window.panel.messages.some(m => m.text === 'autonomous on accepted')")
    box.uncheck()
    wait_until(
        lambda: server.get("/api/state")["autonomous"] is False, 5.0, "autonomy never paused"
    )
