"""The headset as the tracker, end to end: the real viewer page in Chromium, opened with a
tracker token, driven by a scripted pose source through the page's own xr-tracker.js (no
headset here), sends to a real server with no other tracker. After one click on "Calibrate
floor" the server's head follows the scripted walk, turned and shifted by the calibration
(computed here independently with scipy), within 2 cm; the head's gaze comes back on the
stream; the hands reach the server; the calibration survives a reload; a wrong token is
refused."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from playwright.sync_api import Browser, Page
from scipy.spatial.transform import Rotation

from tests.web.conftest import Running, pages, serving, wait_until

XR_TOKEN = "xr-web-test-token"
START = np.array([0.0, 0.0, 1.0])  # the room's start point on the floor (xr-tracker.js)
TOL_M = 0.02

# The headset's pose when "Calibrate floor" is clicked, in its local-floor space: off its
# origin, turned 50 degrees and nodding a little (the yaw is all the calibration keeps).
CAL_P = [0.7, 1.72, -0.4]
CAL_Q = Rotation.from_euler("YX", [0.87, 0.12]).as_quat()
# Then it walks, in the same XR space: forward, aside, crouching, back (metres).
WALK = [[0.9, 1.70, -0.9], [0.3, 1.50, -0.8], [0.2, 1.74, -0.2], [0.8, 1.71, -0.3]]
WALK_YAW = [0.5, 1.4, -0.3, 0.87]  # each place's heading (about Y), radians

# The scripted pose source (an XRFrame's shape, walking at 0.8 m/s, fed to the page's tracker).
SCRIPT = (Path(__file__).with_name("xr_pose_source.js")).read_text(encoding="utf-8")


def calibration(p: list[float], q: NDArray[np.float64]) -> tuple[Rotation, NDArray[np.float64]]:
    """The rigid transform putting XR pose (p, q) at START looking along -Z (written again
    here from its definition in protocol/README.md, not from the page's code)."""
    gaze = Rotation.from_quat(q).apply([0.0, 0.0, -1.0])  # an XR pose looks along its -Z
    turn = Rotation.from_euler("y", math.pi - math.atan2(gaze[0], gaze[2]))
    shift = START - turn.apply([p[0], 0.0, p[2]])
    shift[1] = 0.0
    return turn, shift


TURN, SHIFT = calibration(CAL_P, CAL_Q)


def world(p_xr: Any) -> NDArray[np.float64]:
    return np.asarray(TURN.apply(np.asarray(p_xr, dtype=np.float64)) + SHIFT)


def yaw_quat(yaw_rad: float) -> list[float]:
    return list(Rotation.from_euler("y", yaw_rad).as_quat())


@pytest.fixture(scope="module")
def xr_server() -> Iterator[Running]:
    with serving("server-xr.log", "--no-replay", "--tracker-token", XR_TOKEN) as running:
        wait_until(lambda: running.get("/api/health")["ticks"] > 0, 30, "the server ticking")
        yield running


@pytest.fixture
def open_xr_page(browser: Browser, xr_server: Running) -> Iterator[Callable[..., Page]]:
    with pages(browser, xr_server.base) as opener:
        yield opener


def _xr_source(server: Running) -> dict[str, Any]:
    (source,) = [s for s in server.get("/api/health")["inputs"] if s["name"] == "xr"]
    return source  # type: ignore[no-any-return]


def _head_near(server: Running, want: NDArray[np.float64]) -> bool:
    head = server.get("/api/state")["head_m"]
    return head is not None and float(np.linalg.norm(np.subtract(head, want))) < TOL_M


def _calibrated_page(open_xr_page: Callable[..., Page], server: Running) -> Page:
    page = open_xr_page(f"/?tracker_token={XR_TOKEN}&body=capsules", 1000, 200)  # light to draw
    page.wait_for_function("window.sparring && window.sparring.xrTracker !== null")
    page.evaluate("localStorage.clear()")
    page.evaluate("window.sparring.xrTracker.forget()")
    page.evaluate(SCRIPT, [CAL_P, list(CAL_Q)])
    page.wait_for_function("window.sparring.xrTracker.link.state === 'sending'")
    page.wait_for_timeout(300)
    assert page.evaluate("window.sparring.xrTracker.sent") == 0  # nothing before calibration
    page.click("#calibrate")
    assert page.evaluate("window.sparring.xrTracker.calibration") is not None
    wait_until(lambda: _head_near(server, world(CAL_P)), 10, "the head at the start point")
    return page


def _walk_to(page: Page, server: Running, goal: list[float], yaw: float) -> list[Any]:
    """Walk the scripted head to ``goal``; the server's head_m seen on the way."""
    page.evaluate("([g, q]) => window.scripted.go(g, q)", [goal, yaw_quat(yaw)])
    seen = []
    end = time.monotonic() + 20
    while not page.evaluate("window.scripted.arrived"):
        assert time.monotonic() < end, "the scripted head did not arrive"
        seen.append(server.get("/api/state")["head_m"])
    wait_until(lambda: _head_near(server, world(goal)), 10, f"the head at {goal}")
    return seen


def _gaze_shown(page: Page) -> NDArray[np.float64]:
    """The head's gaze (its +Z) as the stream gives it back to the page."""
    q = page.evaluate("window.sparring.rendered.head_rotation")
    return np.asarray(Rotation.from_quat(q).apply([0.0, 0.0, 1.0]))


def _gaze_within(page: Page, want: NDArray[np.float64], deg: float) -> bool:
    return float(_gaze_shown(page) @ want) > math.cos(math.radians(deg))


def test_the_token_leaves_the_address_bar_and_calibrating_puts_the_head_at_the_start(
    open_xr_page: Callable[..., Page], xr_server: Running
) -> None:
    page = _calibrated_page(open_xr_page, xr_server)
    address: str = page.evaluate("location.href")
    assert XR_TOKEN not in address and "tracker_token" not in address
    assert page.evaluate("sessionStorage.getItem('sparring-tracker-token')") == XR_TOKEN
    head = xr_server.get("/api/state")["head_m"]
    assert abs(head[1] - CAL_P[1]) < 1e-3  # the calibration keeps heights
    assert np.hypot(head[0] - START[0], head[2] - START[2]) < TOL_M
    page.wait_for_function("window.sparring.rendered.head_valid")
    gaze = _gaze_shown(page)
    assert gaze[2] < -0.95, f"at the start the user faces -Z, towards the fighter: {gaze}"
    assert "floor calibrated" in page.locator("#tracker-status").inner_text()
    assert not page.errors


def test_the_server_head_follows_the_scripted_walk_within_2_cm(
    open_xr_page: Callable[..., Page], xr_server: Running
) -> None:
    page = _calibrated_page(open_xr_page, xr_server)
    seen: list[Any] = []
    for goal, yaw in zip(WALK, WALK_YAW, strict=True):
        seen += _walk_to(page, xr_server, goal, yaw)
        want = TURN.apply(Rotation.from_euler("y", yaw).apply([0.0, 0.0, -1.0]))
        wait_until(partial(_gaze_within, page, want, 2.0), 10, "the gaze to turn as the headset's")
    # Every head the server had on the way lies on the walked path, as calibrated.
    path = world(page.evaluate("window.scripted.walked"))
    moving = [h for h in seen if h is not None]
    assert len(moving) > 20, "too few states read while walking"
    off = [float(np.min(np.linalg.norm(path - np.asarray(h), axis=1))) for h in moving]
    assert max(off) < TOL_M, f"the server's head left the walked path by {max(off):.3f} m"
    assert not page.errors


def test_the_hands_reach_the_server_and_nothing_is_refused(
    open_xr_page: Callable[..., Page], xr_server: Running
) -> None:
    page = _calibrated_page(open_xr_page, xr_server)
    _walk_to(page, xr_server, WALK[0], WALK_YAW[0])
    last = page.evaluate("window.sparring.xrTracker.lastMessage")
    assert [b["name"] for b in last["bodies"]] == ["head", "hand_left", "hand_right"]
    sent = page.evaluate("window.sparring.xrTracker.link.counts.sent")
    assert sent >= 2 and page.evaluate("window.sparring.xrTracker.link.counts.dropped") == 0
    source = wait_until(lambda: (s := _xr_source(xr_server))["packets"] >= sent and s, 10, "all")
    assert source["connected"] and source["rejected"] == 0
    assert "xr" not in xr_server.get("/api/health")["rejected"]
    bodies = xr_server.get("/api/state").get("bodies")
    if bodies is not None:  # per-body tracking in /api/state (being added beside this)
        for name, side in (("hand_left", -1), ("hand_right", 1)):
            offset = Rotation.from_euler("y", WALK_YAW[0]).apply([side * 0.35, 0.0, 0.0])
            want = world(np.add(WALK[0], offset) - [0.0, 0.45, 0.0])
            assert np.linalg.norm(np.subtract(bodies[name]["pos_m"], want)) < TOL_M


def test_the_calibration_survives_a_reload_and_a_wrong_token_is_refused(
    open_xr_page: Callable[..., Page], xr_server: Running
) -> None:
    page = _calibrated_page(open_xr_page, xr_server)
    cal = page.evaluate("window.sparring.xrTracker.calibration")
    page.reload()  # the token is in sessionStorage, the calibration in localStorage
    page.wait_for_function("window.sparring && window.sparring.xrTracker !== null")
    assert page.evaluate("window.sparring.xrTracker.calibration") == cal
    before = xr_server.get("/api/health")["rejected"].get("xr", {}).get("unauthorized", 0)
    wrong = open_xr_page("/?tracker_token=not-the-token&body=capsules", 1000, 200)
    wrong.wait_for_function("window.sparring && window.sparring.xrTracker !== null")
    wrong.evaluate("window.sparring.xrTracker.startSending()")
    wrong.wait_for_function("window.sparring.xrTracker.link.state === 'refused'")
    assert "refused" in wrong.locator("#tracker-status").inner_text()
    rejected = xr_server.get("/api/health")["rejected"]["xr"]["unauthorized"]
    assert rejected == before + 1
