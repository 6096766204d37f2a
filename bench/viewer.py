"""`sparring bench viewer`: the viewer's frame rate in a real browser, per body.

A server with the simulated user on loopback, Debian's Chromium driven by Playwright, a page
per body, timed in turns: the capsule mannequin (the baseline, measured in the same run),
the skinned body as the viewer's default draws it (``quality=auto``: on a software
rasteriser, the coarse mesh with contact shadows only) and the fine mesh casting the
light's shadow too (``quality=high``, a GPU's default). Each page is timed over
``windows`` windows of ``window_s``: the interval between the viewer's drawn frames
(``requestAnimationFrame`` into its draw), as median and p99, and frames per second per
window. Headless Chromium draws with
SwiftShader on the CPU, so these figures are the floor a lab machine without a GPU gets,
not a GPU's; the report says which renderer drew them.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from sparring.bench import stats
from sparring.bench.live import subprocess_server, wait_warm

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update"]  # fmt: skip
BODIES = {"capsules": "?body=capsules", "skin": "?body=skin", "skin_high": "?quality=high"}
INTERVALS_JS = """async (ms) => {
    const times = [], start = performance.now();
    const first = window.sparring.rendered.count;
    await new Promise((done) => {
        const tick = () => {
            times.push(performance.now());
            if (performance.now() - start < ms) requestAnimationFrame(tick); else done();
        };
        requestAnimationFrame(tick);
    });
    return { times, drawn: window.sparring.rendered.count - first };
}"""


@dataclass(frozen=True)
class Settings:
    windows: int = 5
    window_s: float = 4.0
    width: int = 960
    height: int = 540


def _window(page: Any, window_s: float) -> dict[str, Any]:
    """One timed window: the drawn frames' intervals (s) and frames per second."""
    got = page.evaluate(INTERVALS_JS, window_s * 1e3)
    t = np.asarray(got["times"]) / 1e3
    return {"intervals": np.diff(t), "fps": got["drawn"] / (t[-1] - t[0]) if t.size > 1 else 0.0}


def _figures(windows: list[dict[str, Any]]) -> dict[str, Any]:
    intervals = np.concatenate([w["intervals"] for w in windows])
    fps = [float(w["fps"]) for w in windows]
    return {
        "frame_interval": stats.summary(intervals, "ms"),
        "fps_per_window": [round(f, 2) for f in fps],
        "fps_median": float(np.median(fps)),
    }


def _open(browser: Any, base: str, query: str, s: Settings) -> Any:
    page = browser.new_context(viewport={"width": s.width, "height": s.height}).new_page()
    page.goto(base + "/" + query)
    page.wait_for_function(
        """() => window.sparring && window.sparring.fighters.length > 0
            && window.sparring.fighters.every((f) => f.kind === window.sparring.viewer.options.body)
            && window.sparring.rendered.count > 5""",
        timeout=90_000,
    )
    return page


def run(s: Settings | None = None) -> dict[str, Any]:
    """The figures per body, the renderer, and each body's fps as a ratio to the capsules'."""
    from playwright.sync_api import sync_playwright

    s = s or Settings()
    chromium = shutil.which("chromium")
    if chromium is None:
        raise RuntimeError("Debian's chromium must be on PATH (apt-get install chromium)")
    out: dict[str, Any] = {"settings": asdict(s), "bodies": {}}
    with subprocess_server("--replay") as live, sync_playwright() as pw:
        base = f"http://127.0.0.1:{live.http_port}"
        wait_warm(live.http_port)
        browser = pw.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        pages = {name: _open(browser, base, query, s) for name, query in BODIES.items()}
        for page in pages.values():
            page.evaluate("window.sparring.pause()")  # one page draws at a time
        out["renderer"] = pages["skin"].evaluate("window.sparring.renderer.name")
        runs: dict[str, list[dict[str, Any]]] = {name: [] for name in BODIES}
        for _ in range(s.windows):  # in turns, so a slow spell of the machine hits all
            for name, page in pages.items():
                page.evaluate("window.sparring.resume()")
                time.sleep(0.5)
                runs[name].append(_window(page, s.window_s))
                page.evaluate("window.sparring.pause()")
        for name, page in pages.items():
            out["bodies"][name] = {
                "quality": page.evaluate("window.sparring.renderer.quality"),
                **_figures(runs[name]),
            }
        browser.close()
    base_fps = out["bodies"]["capsules"]["fps_median"]
    for figures in out["bodies"].values():
        figures["ratio_fps_to_capsules"] = figures["fps_median"] / base_fps if base_fps else None
    return out


def table(r: dict[str, Any]) -> str:
    lines = [f"renderer {r['renderer']}"]
    for name, f in r["bodies"].items():
        iv = f["frame_interval"]
        lines.append(
            f"{name:<10} quality {f['quality']:<4} {f['fps_median']:5.2f} fps "
            f"(x{f['ratio_fps_to_capsules']:.2f} the capsules'), frame interval "
            f"p50 {iv['p50_ms']:.1f} ms p99 {iv['p99_ms']:.1f} ms"
        )
    return "\n".join(lines)


def main(as_json: bool, s: Settings) -> int:
    r = run(s)
    print(json.dumps(r, indent=2) if as_json else table(r))
    return 0
