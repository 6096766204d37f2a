"""CAVE walls: each wall page draws its own head-coupled view, and two walls map the same
wall-clock instant to the same server frame (so they show the same frame id together)."""

from __future__ import annotations

import itertools
from typing import Any

from tests.web.conftest import hold, screenshot, wait_drawn


def test_two_walls_draw_the_same_frame_ids(open_page: Any) -> None:
    walls = {name: open_page(f"/?wall={name}&debug=1") for name in ("front", "slanted")}
    for page in walls.values():
        wait_drawn(page, 30)
    a, b = walls["front"], walls["slanted"]
    times_a = dict(a.evaluate("window.sparring.frameTimes()"))
    times_b = dict(b.evaluate("window.sparring.frameTimes()"))
    common = sorted(set(times_a) & set(times_b))
    assert len(common) > 30, "the two walls should hold the same recent frames"
    assert all(times_a[k] == times_b[k] for k in common)
    # Instants halfway between two frames, in wall-clock seconds as wall A reckons them: wall B
    # must draw the same frame then (its own clock estimate is allowed half a tick of error).
    pairs = [(k, n) for k, n in itertools.pairwise(common) if n == k + 1][-25:]
    assert len(pairs) >= 10
    mids = [(times_a[k] + times_a[n]) / 2 for k, n in pairs]
    instants = a.evaluate("(ts) => ts.map((t) => window.sparring.localTimeOf(t))", mids)
    ask = "(ts) => ts.map((t) => window.sparring.frameIdAt(t))"
    ids_a, ids_b = a.evaluate(ask, instants), b.evaluate(ask, instants)
    assert ids_a == [k for k, _ in pairs]
    assert ids_b == ids_a
    for name, page in walls.items():  # each shows the id of the frame it drew, in a corner
        hold(page)
        drawn = page.evaluate("window.sparring.rendered")
        assert page.text_content("#frame-id") == f"frame {drawn['frame_id']}"
        pixels = screenshot(page, f"wall-{name}")
        assert pixels.std() > 10, f"wall {name} drew a blank image"
