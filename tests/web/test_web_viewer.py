"""The viewer in a real browser: the fighter is drawn as a body, follows the replayed head, and
the head-coupled camera is Kooima's off-axis projection (reference computed here with numpy)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray
from playwright.sync_api import Page
from scipy.spatial.transform import Rotation

from tests.web.conftest import Running, body_mask, hold, screenshot, wait_drawn


def _box_pixels(page: Page, lo: list[float], hi: list[float]) -> tuple[int, int, int, int]:
    corners = [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    px = np.array([page.evaluate("(p) => window.sparring.project(p)", c) for c in corners])
    x0, y0 = np.floor(px.min(axis=0)).astype(int)
    x1, y1 = np.ceil(px.max(axis=0)).astype(int)
    return x0, y0, x1, y1


def test_viewer_draws_the_fighter_as_a_body_where_it_stands(open_page: Any) -> None:
    # The mannequin this bound was set for (the skinned body's fill of its joints' box
    # varies with the pose, down to 0.148 against 0.15: tests/web/test_web_skin.py
    # checks the skin against the skeleton itself).
    page = open_page("/?body=capsules")
    wait_drawn(page)
    hold(page)
    fighter = page.evaluate("window.sparring.fighters")[0]
    x0, y0, x1, y1 = _box_pixels(page, fighter["min_m"], fighter["max_m"])
    mask = body_mask(screenshot(page, "viewer-orbit"))
    h, w = mask.shape
    inside = np.zeros_like(mask)
    inside[max(y0 - 6, 0) : min(y1 + 6, h), max(x0 - 6, 0) : min(x1 + 6, w)] = True
    box_area = (x1 - x0) * (y1 - y0)
    assert box_area > 2000, f"the fighter's box is only {box_area} px: too far to check"
    assert mask[inside].sum() > 0.15 * box_area, "too little of the body's colour where it stands"
    assert mask[~inside].sum() < 30, "the body's colour appears away from the fighter"
    assert not page.errors


def _forward(joints: dict[str, list[float]]) -> NDArray[np.float64]:
    """The fighter's horizontal facing from its hips (+X is its left, so forward = left x up)."""
    left = np.subtract(joints["LeftUpLeg"], joints["RightUpLeg"])
    f = np.cross(left, [0.0, 1.0, 0.0])
    f[1] = 0
    return f / np.linalg.norm(f)


def test_fighter_follows_the_replayed_head(open_page: Any) -> None:
    page = open_page("/?view=side")
    wait_drawn(page)
    roots, heads, facing, yaws = [], [], [], []
    for _ in range(24):  # a median over two dozen draws: a slow renderer samples unevenly
        state = page.evaluate("({f: window.sparring.fighters[0], r: window.sparring.rendered})")
        roots.append(state["f"]["root_m"])
        heads.append(state["r"]["head_position_m"])
        to_head = np.subtract(heads[-1], roots[-1])
        to_head[1] = 0
        forward = _forward(state["f"]["joints_m"])
        facing.append(float(forward @ (to_head / np.linalg.norm(to_head))))
        yaws.append(np.arctan2(forward[0], forward[2]))
        time.sleep(0.3)
    screenshot(page, "viewer-side")
    roots_a, heads_a = np.array(roots), np.array(heads)
    assert np.ptp(heads_a[:, [0, 2]], axis=0).max() > 0.1, "the replayed head did not move"
    # It follows by stepping or by turning where it stands (the guard turns in place).
    stepped = np.ptp(roots_a[:, [0, 2]], axis=0).max()
    turned = np.degrees(np.ptp(np.unwrap(yaws)))
    assert stepped > 0.05 or turned > 10.0, f"the fighter neither stepped nor turned: {turned}"
    assert np.median(facing) > 0.7, f"the fighter does not face the head: {facing}"


def kooima(
    screen: dict[str, list[float]], eye: NDArray[np.float64], near: float, far: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Projection and view matrices (row-major) of Kooima's generalised perspective projection."""
    pa, pb, pc = (np.array(screen[k]) for k in ("lower_left_m", "lower_right_m", "upper_left_m"))
    vr = (pb - pa) / np.linalg.norm(pb - pa)
    vu = (pc - pa) / np.linalg.norm(pc - pa)
    vn = np.cross(vr, vu)
    vn /= np.linalg.norm(vn)
    va, vb, vc = pa - eye, pb - eye, pc - eye
    d = -va @ vn
    left, right = vr @ va * near / d, vr @ vb * near / d
    bottom, top = vu @ va * near / d, vu @ vc * near / d
    proj = np.array(
        [
            [2 * near / (right - left), 0, (right + left) / (right - left), 0],
            [0, 2 * near / (top - bottom), (top + bottom) / (top - bottom), 0],
            [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0, 0, -1, 0],
        ]
    )
    rot = np.eye(4)
    rot[:3, :3] = np.stack([vr, vu, vn])
    move = np.eye(4)
    move[:3, 3] = -eye
    return proj, rot @ move


def _check_camera(camera: dict[str, Any], screen: dict[str, Any], eye: NDArray[np.float64]) -> None:
    proj, view = kooima(screen, eye, camera["near"], camera["far"])
    np.testing.assert_allclose(camera["position"], eye, atol=1e-6)
    np.testing.assert_allclose(np.reshape(camera["projection"], (4, 4)).T, proj, atol=1e-6)
    np.testing.assert_allclose(np.reshape(camera["view"], (4, 4)).T, view, atol=1e-6)


def test_head_coupled_projection_matches_a_python_reference_for_a_fixed_eye(
    open_page: Any, server: Running
) -> None:
    page = open_page("/?wall=slanted&eye=0.3,1.6,0.4&ipd_m=0.07&debug=1")
    wait_drawn(page)
    hold(page)
    cams = page.evaluate("window.sparring.cameras()")
    screenshot(page, "wall-slanted-fixed-eye")
    wall = server.walls["slanted"]
    eye = np.array([0.3, 1.6, 0.4])
    vr = np.subtract(wall["lower_right_m"], wall["lower_left_m"]) / 3.0
    _check_camera(cams["mono"], wall, eye)
    _check_camera(cams["left"], wall, eye - 0.035 * vr)  # an untracked eye faces the screen
    _check_camera(cams["right"], wall, eye + 0.035 * vr)
    canvas = page.evaluate(
        "[...document.querySelectorAll('canvas')].map(c => [c.clientWidth, c.clientHeight])"
    )
    assert abs(canvas[0][0] / canvas[0][1] - 3.0 / 2.2) < 0.01, "the wall's view must not stretch"


def test_head_coupled_projection_follows_the_tracked_head(open_page: Any, server: Running) -> None:
    page = open_page("/?view=head&screen=front&stereo=anaglyph")
    wait_drawn(page)
    hold(page)
    drawn = page.evaluate("window.sparring.rendered")
    cams = page.evaluate("window.sparring.cameras()")
    screenshot(page, "viewer-head-coupled-anaglyph")
    assert drawn["head_valid"]
    head = np.array(drawn["head_position_m"])
    half = Rotation.from_quat(drawn["head_rotation"]).apply([0.032, 0.0, 0.0])  # +X: the left
    wall = server.walls["front"]
    _check_camera(cams["mono"], wall, head)
    _check_camera(cams["left"], wall, head + half)
    _check_camera(cams["right"], wall, head - half)
    state = server.get("/api/state")
    assert np.linalg.norm(np.subtract(state["head_m"], head)) < 0.5  # the replayed head, drawn late
