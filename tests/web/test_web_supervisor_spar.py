"""The panel's Sparring section, live: a real server with no simulated user, the synthetic
attacker (``sparring-replay --synthetic attacker``, its head the user's) punching at the
fighter's head over OSC at 6 m/s, and the supervisor page open. The section shows the
strikes seen coming and the defences with their reaction times as they happen, the
outcome of each defence as its events say, the fighter's own strike counted, a bar per
defence on the reaction plot, and counts that are the server's own (``/api/state``, so a
reloaded page shows them again)."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import pytest
from playwright.sync_api import Browser, Page

from sparring.bench.live import terminate
from tests.server import serve_process
from tests.web.conftest import OUT, Running, pages, screenshot, serving
from tests.web.test_web_supervisor import _order_until_accepted

MATCH_S = 0.5  # clients/web/src/defences.js
PANEL_COUNTS = """() => {
    const out = {};
    document.querySelectorAll('#spar-counts [data-count]').forEach((s) => {
        (out[s.dataset.fighter] ??= {})[s.dataset.count] = s.textContent;
    });
    return out;
}"""
DEFENCE_ROWS = """() => [...document.querySelectorAll('#defences tr')]
    .map((r) => [...r.cells].map((c) => c.textContent))"""
# Each plotted defence's bar: the colour in its middle (plot.js's drawBars layout) and the
# outcome, the colour that outcome's bar should have, and its height in pixels.
PLOT_BARS = """async () => {
    const { niceCeiling, toPixels } = await import('/static/plot.js');
    const { COLOURS, PLOTTED } = await import('/static/spar-panel.js');
    const canvas = document.getElementById('reaction-plot');
    const rows = window.panel.spar.log.rows.filter((d) => d.reaction_ms != null).slice(-PLOTTED);
    const top = niceCeiling(Math.max(...rows.map((d) => d.reaction_ms), 0));
    const ys = toPixels(rows.map((d) => d.reaction_ms), top, canvas.height, 18);
    const w = canvas.width / Math.max(rows.length, 10);
    const g = canvas.getContext('2d');
    const hex = (px) => '#' + [...px.slice(0, 3)]
        .map((v) => v.toString(16).padStart(2, '0')).join('');
    return rows.map((d, i) => {
        const y = Math.round((ys[i] + canvas.height - 18) / 2);
        const seen = hex(g.getImageData(Math.round((i + 0.5) * w), y, 1, 1).data);
        return [d.outcome, seen, COLOURS[d.outcome ?? 'pending'], canvas.height - 18 - ys[i]];
    });
}"""


@pytest.fixture(scope="module")
def quiet_server() -> Iterator[Running]:
    """A server of its own: no simulated user, so the attacker is the only one tracked."""
    with serving("server-spar.log", "--no-replay") as running:
        yield running


def _attacker(server: Running) -> subprocess.Popen[bytes]:
    cmd = [
        sys.executable, "-m", "sparring.clients.tracker_replay.cli", "--synthetic", "attacker",
        "--server-http", server.base, "--port", str(server.osc_port), "--punch-speed-m-s", "6",
    ]  # fmt: skip
    with (OUT / "attacker-spar.log").open("w") as log:
        return subprocess.Popen(cmd, stdout=log, stderr=log, env=serve_process.environment())


def _flat(spar: dict[str, Any], prefix: str = "") -> dict[str, int]:
    """``{"hits_taken": {"head": 1}}`` -> ``{"hits_taken.head": 1}``, as the panel names them."""
    out: dict[str, int] = {}
    for k, v in spar.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def _outcomes(events: list[dict[str, Any]]) -> list[str]:
    """Each defence's outcome from the events, newest first: the next block or hit of its
    fighter and limb within MATCH_S of its start (each blow settles one defence), or clear."""
    defences: list[dict[str, Any]] = []
    for e in events:
        if e["kind"] == "defence_started":
            defences.append({**e, "outcome": None})
        elif e["kind"] in ("strike_blocked", "fighter_hit"):
            d = next(
                (d for d in defences
                 if d["outcome"] is None and d["fighter"] == e["fighter"]
                 and d["limb"] == e["limb"] and 0 <= e["t_s"] - d["t_s"] <= MATCH_S),
                None,
            )  # fmt: skip
            if d is not None:
                d["outcome"] = "blocked" if e["kind"] == "strike_blocked" else "hit"
    return [d["outcome"] or "clear" for d in defences][::-1]


def _settled_counts(panel: Page, server: Running) -> tuple[dict[str, Any], dict[str, Any]]:
    """/api/state's spar twice, unchanged between, and the panel's counts from a state sent
    after the first read."""
    for _ in range(20):
        before = server.get("/api/state")
        panel.wait_for_function(
            f"window.panel.state.server_time_s > {before['server_time_s']}", timeout=5000
        )
        shown = panel.evaluate(PANEL_COUNTS)
        after = server.get("/api/state")
        if [f["spar"] for f in before["fighters"]] == [f["spar"] for f in after["fighters"]]:
            return after, shown
        time.sleep(0.2)
    raise AssertionError("the server's counts never stood still")


def test_the_sparring_section_shows_blows_and_defences_live(
    browser: Browser, quiet_server: Running
) -> None:
    server = quiet_server
    with pages(browser, server.base) as open_page:
        panel: Page = open_page(f"/supervisor?token={server.token}", 1280, 1400)
        panel.wait_for_function("window.panel && window.panel.authed")
        attacker = _attacker(server)
        try:
            panel.wait_for_function(
                """() => Number(document.querySelector(
                        '#spar-counts [data-fighter="0"][data-count="incoming"]')?.textContent) > 0
                    && [...document.querySelectorAll('#defences tr')]
                        .some((r) => /^\\d+ ms$/.test(r.cells[4].textContent))""",
                timeout=15_000,
            )
            _order_until_accepted(panel, "e", "punch-right")
            panel.wait_for_function(
                "window.panel.events.some((e) => e.kind === 'contact')", timeout=20_000
            )
        finally:
            terminate(attacker)
        assert attacker.returncode in (0, -15), f"see {OUT / 'attacker-spar.log'}"
        # The attacker gone, nothing more happens: every defence's window closes.
        panel.wait_for_function(
            """[...document.querySelectorAll('#defences tr')]
                .every((r) => r.cells[5].textContent !== '…')""",
            timeout=5000,
        )
        state, shown = _settled_counts(panel, server)
        spar = state["fighters"][0]["spar"]
        assert {k: int(v) for k, v in shown["0"].items()} == _flat(spar)
        assert spar["incoming"] > 0 and spar["defences"]["started"] > 0

        events = panel.evaluate("window.panel.events")
        contacts = [e for e in events if e["kind"] == "contact"]
        assert spar["hits_given"] == sum(e["hit"] for e in contacts) and contacts
        assert spar["misses_given"] == sum(not e["hit"] for e in contacts)
        rows = panel.evaluate(DEFENCE_ROWS)
        started = [e for e in events if e["kind"] == "defence_started"][::-1]
        assert 0 < len(rows) == min(len(started), 10)
        for row, e in zip(rows, started, strict=False):
            assert row[2] == e["limb"] and row[3] == e["clip"]
            assert row[4] == f"{e['reaction_s'] * 1000:.0f} ms"
        assert [r[5] for r in rows] == _outcomes(events)[: len(rows)]
        skipped = [e for e in events if e["kind"] == "defence_skipped"]
        if skipped:
            reason = panel.text_content('#spar-counts .reason[data-fighter="0"]')
            assert reason is not None and skipped[-1]["reason"] in reason
        panel.wait_for_timeout(300)  # a plot after the last state (it redraws every 250 ms)
        bars = panel.evaluate(PLOT_BARS)
        assert len(bars) == min(len(started), 15)
        assert [b[0] for b in bars] == _outcomes(events)[::-1][-len(bars) :]
        assert all(seen == want and height > 2 for _, seen, want, height in bars), bars
        screenshot(panel, "supervisor-spar")
        assert not panel.errors, panel.errors  # type: ignore[attr-defined]
        # The totals are the server's: a reloaded page shows them again at once (the
        # defences' table starts over, from the events it is sent from then on).
        panel.reload()
        panel.wait_for_function("window.panel && window.panel.authed && window.panel.state")
        assert panel.evaluate(PANEL_COUNTS) == shown
        assert panel.evaluate(DEFENCE_ROWS) == []
