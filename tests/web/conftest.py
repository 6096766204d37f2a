"""A real server (with its simulated user sending OSC) and Debian's headless Chromium.

The server runs as ``sparring serve`` in a subprocess on free ports, with two walls: the
default front wall and a slanted one (nothing axis-aligned), and a known supervisor token.
The browser is the system chromium found on PATH, never one Playwright downloads.
Screenshots go to test-output/web/ for a person to look at.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from playwright.sync_api import Browser, Page, sync_playwright

from sparring.bench.live import terminate
from tests.server import serve_process

REPO = Path(__file__).resolve().parents[2]
OUT = REPO / "test-output" / "web"
TOKEN = "web-test-token"
# 3 m x 2.2 m, turned 30 degrees about Y and leaning back 10 degrees: a general screen.
SLANTED: dict[str, Any] = {
    "name": "slanted",
    "lower_left_m": [-1.299038, 0.1, -0.75],
    "lower_right_m": [1.299038, 0.1, -2.25],
    "upper_left_m": [-1.490051, 2.266577, -1.080844],
}
FRONT: dict[str, Any] = {
    "name": "front",
    "lower_left_m": [-1.5, 0.0, -1.5],
    "lower_right_m": [1.5, 0.0, -1.5],
    "upper_left_m": [-1.5, 2.5, -1.5],
}
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _toml_walls(walls: list[dict[str, Any]]) -> str:
    out = []
    for w in walls:
        out.append("[[walls]]")
        out.append(f'name = "{w["name"]}"')
        for key in ("lower_left_m", "lower_right_m", "upper_left_m"):
            out.append(f"{key} = {json.dumps(w[key])}")
    return "\n".join(out) + "\n"


@dataclass(frozen=True)
class Running:
    base: str
    token: str
    walls: dict[str, dict[str, Any]]
    osc_port: int  # where the server reads OSC poses (UDP, loopback)

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(self.base + path, timeout=5) as r:
            return json.loads(r.read())


@contextmanager
def serving(log_name: str, *args: str) -> Iterator[Running]:
    """``sparring serve`` on free ports, with the two walls and the known supervisor token, and
    ``args``; this checkout's code (the venv's editable install may point at another tree)."""
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "sparring.toml"
        cfg.write_text(_toml_walls([FRONT, SLANTED]), encoding="utf-8")
        osc_port = _free_udp_port()
        cmd = [
            *serve_process.command(), "--config", str(cfg), "--http-port", "0",
            "--osc-port", str(osc_port), "--dtrack-port", "0", "--token", TOKEN, *args,
        ]  # fmt: skip
        with (OUT / log_name).open("w") as log:
            proc = subprocess.Popen(
                cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=log, text=True,
                env=serve_process.environment(),
            )  # fmt: skip
            try:
                walls = {w["name"]: w for w in (FRONT, SLANTED)}
                yield Running(_wait_for_url(proc), TOKEN, walls, osc_port)
            finally:
                terminate(proc)


@pytest.fixture(scope="session")
def server() -> Iterator[Running]:
    with serving("server.log", "--replay") as running:
        wait_until(lambda: running.get("/api/state")["tracking"] == "ok", 15, "head tracking ok")
        yield running


def _wait_for_url(proc: subprocess.Popen[str]) -> str:
    found: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:  # keep draining so the pipe never fills
            m = re.search(r"viewer:\s+(http://\S+?)/\s*$", line)
            if m and not found:
                found.append(m.group(1))

    threading.Thread(target=read, daemon=True).start()
    wait_until(lambda: bool(found) or proc.poll() is not None, 30, "the server's URL")
    assert found, f"sparring serve exited with {proc.returncode}; see {OUT / 'server.log'}"
    return found[0]


def wait_until(cond: Callable[[], Any], timeout_s: float, what: str) -> Any:
    deadline = time.monotonic() + timeout_s
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="session")
def browser() -> Iterator[Browser]:
    chromium = shutil.which("chromium")
    assert chromium, "Debian's chromium must be on PATH (apt-get install chromium)"
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@contextmanager
def pages(browser: Browser, base: str) -> Iterator[Callable[..., Page]]:
    """Open pages of the server at ``base``, each in a context of its own (closed after)."""
    contexts = []

    def opener(path: str, width: int = 960, height: int = 540) -> Page:
        ctx = browser.new_context(viewport={"width": width, "height": height})
        contexts.append(ctx)
        page = ctx.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(base + path)
        page.errors = errors  # type: ignore[attr-defined]
        return page

    try:
        yield opener
    finally:
        for ctx in contexts:
            ctx.close()


@pytest.fixture
def open_page(browser: Browser, server: Running) -> Iterator[Callable[..., Page]]:
    with pages(browser, server.base) as opener:
        yield opener


def wait_drawn(page: Page, frames: int = 10, timeout_s: float = 20) -> None:
    """Wait until the viewer has drawn `frames` more frames (counted from this call), the last
    with a fighter in it, drawn as the body the page asked for (a skinned body is drawn as
    capsules while its glTF loads)."""
    page.wait_for_function("() => window.sparring !== undefined", timeout=timeout_s * 1000)
    start = page.evaluate("window.sparring.rendered.count")
    page.wait_for_function(
        f"""() => window.sparring.rendered.frame_id !== null
               && window.sparring.fighters.length > 0
               && window.sparring.fighters.every(
                    f => f.kind === window.sparring.viewer.options.body)
               && window.sparring.rendered.count >= {start + frames}""",
        timeout=timeout_s * 1000,
    )


def hold(page: Page) -> None:
    """Freeze the viewer on its next drawn frame (so a screenshot matches its state)."""
    page.evaluate("window.sparring.pause()")


def screenshot(page: Page, name: str) -> np.ndarray:
    """Save test-output/web/NAME.png; its pixels (H, W, 3) uint8, decoded by the browser.

    A software renderer may present a frame after the draw that made it: two animation
    frames go by first, so a held frame is the one on the page.
    """
    page.evaluate("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
    png = page.screenshot(path=str(OUT / f"{name}.png"))
    raw = page.evaluate(
        """async (b64) => {
            const blob = await (await fetch('data:image/png;base64,' + b64)).blob();
            const bmp = await createImageBitmap(blob);
            const c = new OffscreenCanvas(bmp.width, bmp.height);
            const g = c.getContext('2d');
            g.drawImage(bmp, 0, 0);
            const d = g.getImageData(0, 0, bmp.width, bmp.height).data;
            let s = '';
            for (let i = 0; i < d.length; i += 0x8000) {
                s += String.fromCharCode.apply(null, d.subarray(i, i + 0x8000));
            }
            return [bmp.width, bmp.height, btoa(s)];
        }""",
        base64.b64encode(png).decode(),
    )
    w, h, data = raw
    return np.frombuffer(base64.b64decode(data), dtype=np.uint8).reshape(h, w, 4)[..., :3]


def body_mask(rgb: np.ndarray, gi: str = "#d4531c") -> np.ndarray:
    """(H, W) bool: pixels of the fighter's gi (its hue within 14 degrees, saturated).

    The default is the master's orange; other characters' gis are in
    ``window.sparring.fighters[i].look.gi``.
    """
    c = rgb.astype(np.float64) / 255
    mx, mn = c.max(axis=-1), c.min(axis=-1)
    sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1e-9), 0)
    off = (_hue(c) - _hue(_rgb(gi)) + 180) % 360 - 180
    return (sat > 0.55) & (mx > 0.2) & (np.abs(off) < 14)


def _hue(c: np.ndarray) -> np.ndarray:
    r, g, b = c[..., 0], c[..., 1], c[..., 2]
    return np.degrees(np.arctan2(np.sqrt(3) * (g - b), 2 * r - g - b)) % 360


def _rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[i : i + 2], 16) / 255 for i in (1, 3, 5)])
