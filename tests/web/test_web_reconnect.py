"""The viewer and the panel say when the server is gone, and come back by themselves."""

from __future__ import annotations

import json
import socket
import subprocess
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager

from playwright.sync_api import Browser, Page

from tests.server import serve_process

from .conftest import OUT, REPO, wait_until

TOKEN = "reconnect-token"


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def _serve(port: int) -> Iterator[subprocess.Popen[bytes]]:
    cmd = [
        *serve_process.command(), "--http-port", str(port), "--osc-port", "0",
        "--dtrack-port", "0", "--token", TOKEN, "--replay",
    ]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env=serve_process.environment(),
    )  # fmt: skip
    try:
        yield proc
    finally:
        proc.terminate()
        proc.wait(10)


def test_viewer_and_panel_report_a_lost_server_and_reconnect(browser: Browser) -> None:
    port = _free_tcp_port()
    base = f"http://127.0.0.1:{port}"
    ctx = browser.new_context(viewport={"width": 640, "height": 360})
    try:
        with _serve(port):
            viewer = ctx.new_page()
            wait_until(lambda: _try_goto(viewer, base + "/"), 30, "the viewer page")
            panel = ctx.new_page()
            panel.goto(f"{base}/supervisor?token={TOKEN}")
            viewer.wait_for_function(
                "() => window.sparring && window.sparring.rendered.count > 5", timeout=30000
            )
            assert viewer.locator("#status").is_hidden()
            assert _keeps_up(viewer, base)
            panel.wait_for_function(
                "() => document.getElementById('link').className === 'connected'", timeout=30000
            )
        # The server is gone: both pages say so.
        viewer.wait_for_function(
            "() => !document.getElementById('status').hidden"
            " && document.getElementById('status').textContent.startsWith('Disconnected')",
            timeout=15000,
        )
        panel.wait_for_function(
            "() => document.getElementById('link').textContent.includes('SERVER LOST')",
            timeout=15000,
        )
        viewer.screenshot(path=str(OUT / "viewer-disconnected.png"))
        with _serve(port):
            # Drawing the new server's frames: the drawn id keeps up with the server's own count
            # (twice, a second apart, which a viewer stuck on the old stream cannot do).
            for _ in range(2):
                wait_until(lambda: _keeps_up(viewer, base), 40, "the viewer on the new stream")
                viewer.wait_for_timeout(1000)
            panel.wait_for_function(
                "() => document.getElementById('link').className === 'connected'", timeout=40000
            )
    finally:
        ctx.close()


def _try_goto(page: object, url: str) -> bool:
    try:
        page.goto(url)  # type: ignore[attr-defined]
    except Exception:  # the server is still starting
        return False
    return True


def _keeps_up(page: Page, base: str) -> bool:
    """The page shows no banner and draws a frame within a second of the server's newest."""
    try:
        with urllib.request.urlopen(base + "/api/state", timeout=5) as r:
            newest = json.loads(r.read())["frame_id"]
    except OSError:  # the new server is still starting
        return False
    drawn = page.evaluate("window.sparring.rendered.frame_id")
    hidden = page.evaluate("document.getElementById('status').hidden")
    return bool(hidden) and drawn is not None and 0 <= newest - drawn <= 60
