"""CAVE walls: each wall page draws its own head-coupled view, and two walls map the same
wall-clock instant to the same server frame (so they show the same frame id together)."""

from __future__ import annotations

import itertools
from typing import Any

from playwright.sync_api import Page

from tests.web.conftest import hold, screenshot, wait_drawn, wait_until


def _disagreement_s(a: Page, b: Page) -> float:
    offsets = [p.evaluate("window.sparring.clockOffset_s()") for p in (a, b)]
    return abs(offsets[0] - offsets[1])


def test_two_walls_draw_the_same_frame_ids(open_page: Any) -> None:
    walls = {name: open_page(f"/?wall={name}&debug=1", 480, 400) for name in ("front", "slanted")}
    for page in walls.values():
        wait_drawn(page, 30)
    a, b = walls["front"], walls["slanted"]
    # Each wall maps its clock to the server's on its own (the fastest arrival it saw). Once
    # the two estimates agree within half a tick, an instant between two frames, further from
    # both than that disagreement, must show the same frame on both walls. (Software WebGL on
    # a loaded machine draws a few frames a second, which blurs the estimates by a few ms.)
    wait_until(lambda: _disagreement_s(a, b) < 0.008, 20, "the two walls' clocks to agree")
    slack = _disagreement_s(a, b) + 0.001
    times_a = dict(a.evaluate("window.sparring.frameTimes()"))
    times_b = dict(b.evaluate("window.sparring.frameTimes()"))
    common = sorted(set(times_a) & set(times_b))
    assert len(common) > 30, "the two walls should hold the same recent frames"
    assert all(times_a[k] == times_b[k] for k in common)
    pairs = [(k, n) for k, n in itertools.pairwise(common) if n == k + 1]
    pairs = [(k, n) for k, n in pairs if times_a[n] - times_a[k] > 2 * slack][-25:]
    assert len(pairs) >= 10
    mids = [(times_a[k] + times_a[n]) / 2 for k, n in pairs]
    instants, ids_a = a.evaluate(
        """(ts) => { const at = ts.map((t) => window.sparring.localTimeOf(t));
                     return [at, at.map((t) => window.sparring.frameIdAt(t))]; }""",
        mids,
    )
    ids_b = b.evaluate("(ts) => ts.map((t) => window.sparring.frameIdAt(t))", instants)
    assert ids_a == [k for k, _ in pairs]
    assert ids_b == ids_a
    for name, page in walls.items():  # each shows the id of the frame it drew, in a corner
        hold(page)
        drawn = page.evaluate("window.sparring.rendered")
        assert page.text_content("#frame-id") == f"frame {drawn['frame_id']}"
        pixels = screenshot(page, f"wall-{name}")
        assert pixels.std() > 10, f"wall {name} drew a blank image"
