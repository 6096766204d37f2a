"""`sparring bench latency`: a real server on loopback, measured from the outside.

- head -> frame: OSC head samples at 120 Hz, each with a unique x (its sequence number
  times ``_TAG_M``); a WebSocket client notes when the first frame carrying each sample
  arrives. Both ends read the same monotonic clock.
- order -> strike: a POST /api/orders, then the first frame whose fighter is striking, as
  the client sees it (its HTTP round trip included); and on the server's own clock, from
  the order being applied to the tick that starts the strike (the event's ``latency_ms``).
- tick jitter: the server's own tick lateness with ``clients`` viewers connected.

The head stays in the striking band, so no step delays a strike; the paper's figures
(3 ms order to search, 0.28 s search, 40 ms hand-off: about 320 ms) are printed beside.
"""

from __future__ import annotations

import asyncio
import json
import time
from typing import Any

import httpx
import numpy as np
import websockets
from pythonosc.udp_client import SimpleUDPClient

from sparring.bench import stats
from sparring.bench.live import Remote, subprocess_server
from sparring.protocol import frame as wire

_TAG_M = 1e-5  # x offset per head sample: 1200 samples move the head 1.2 cm
_HEAD = np.array([0.0, 1.6, 0.0])
_AUTH = {"Authorization": "Bearer test-token"}
PAPER_ORDER_TO_STRIKE_MS = 323.0


async def viewer(
    port: int,
    sink: list[tuple[float, wire.Frame]] | None,
    stop: asyncio.Event,
    starts_ms: list[float] | None = None,
    events: list[dict[str, Any]] | None = None,
) -> None:
    """A stream viewer until ``stop``: decoded frames into ``sink`` with their arrival time,
    each strike's server-side ``latency_ms`` into ``starts_ms``, every JSON message into
    ``events`` (any may be None)."""
    async with websockets.connect(f"ws://127.0.0.1:{port}/ws/stream", compression=None) as ws:
        while not stop.is_set():
            try:
                data = await asyncio.wait_for(ws.recv(), timeout=0.2)
            except TimeoutError:
                continue
            if sink is not None and isinstance(data, bytes):
                sink.append((time.monotonic(), wire.decode_frame(data)))
            elif isinstance(data, str):
                event = json.loads(data)
                if events is not None:
                    events.append(event)
                if starts_ms is not None and event.get("kind") == "strike_started":
                    starts_ms.append(float(event["latency_ms"]))


async def _send_heads(live: Remote, sent: dict[int, float], seconds: float, rate_hz: float) -> None:
    osc = SimpleUDPClient("127.0.0.1", live.osc_port)
    start = time.monotonic()
    for seq in range(int(seconds * rate_hz)):
        delay = start + seq / rate_hz - time.monotonic()
        if delay > 0:
            await asyncio.sleep(delay)
        x = _HEAD[0] + seq * _TAG_M
        sent[seq] = time.monotonic()
        osc.send_message("/tracker/head/pose", [x, _HEAD[1], _HEAD[2], 0.0, 0.0, 0.0, 1.0])


async def _orders(live: Remote, seconds: float) -> list[tuple[float, str]]:
    times: list[tuple[float, str]] = []
    orders = ("punch-left", "punch-right", "kick-left", "kick-right")
    async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{live.http_port}") as http:
        await _settled(http)
        end = time.monotonic() + seconds - 2.0
        k = 0
        while time.monotonic() < end:
            t = time.monotonic()
            r = await http.post("/api/orders", json={"order": orders[k % 4]}, headers=_AUTH)
            if r.status_code == 202:
                times.append((t, orders[k % 4]))
                k += 1
            await asyncio.sleep(2.0)  # a strike and its retraction take under 2 s
    return times


async def _settled(http: httpx.AsyncClient, timeout_s: float = 20.0) -> None:
    """Wait until strike planning is warm and the fighter stands in guard, in range."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        f = (await http.get("/api/state")).json()["fighters"][0]
        ready = (await http.get("/api/health")).json()["planner_ready"]
        if (
            ready
            and f["state"] == "guard"
            and f["distance_m"] is not None
            and f["distance_m"] < 1.0
        ):
            return
        await asyncio.sleep(0.1)


def _head_latencies(frames: list[tuple[float, wire.Frame]], sent: dict[int, float]) -> np.ndarray:
    seen: set[int] = set()
    out = []
    for t, f in frames:
        if not f.head_valid:
            continue
        seq = round((float(f.head_position_m[0]) - _HEAD[0]) / _TAG_M)
        if seq in sent and seq not in seen:
            seen.add(seq)
            out.append(t - sent[seq])
    return np.array(out)


def _strike_latencies(
    frames: list[tuple[float, wire.Frame]], orders: list[tuple[float, str]]
) -> np.ndarray:
    out = []
    for t_order, _ in orders:
        first = next(
            (
                t
                for t, f in frames
                if t > t_order and f.fighters[0].state == wire.FighterState.STRIKING
            ),
            None,
        )
        if first is not None:
            out.append(first - t_order)
    return np.array(out)


async def _measure(live: Remote, seconds: float, clients: int) -> dict[str, Any]:
    frames: list[tuple[float, wire.Frame]] = []
    sent: dict[int, float] = {}
    stop = asyncio.Event()
    starts: list[float] = []
    viewers = [
        asyncio.create_task(
            viewer(live.http_port, frames if i == 0 else None, stop, starts if i == 0 else None)
        )
        for i in range(clients)
    ]
    await asyncio.sleep(0.5)
    t0 = time.monotonic()
    heads = asyncio.create_task(_send_heads(live, sent, seconds + 6.0, 120.0))
    orders = await _orders(live, seconds)
    await heads
    async with httpx.AsyncClient() as http:
        window = min(60.0, time.monotonic() - t0)
        health = (
            await http.get(
                f"http://127.0.0.1:{live.http_port}/api/health", params={"window_s": window}
            )
        ).json()
    stop.set()
    await asyncio.gather(*viewers)
    intervals = np.diff([t for t, _ in frames]) if len(frames) > 1 else np.zeros(0)
    return {
        "head": _head_latencies(frames, sent),
        "strike": _strike_latencies(frames, orders),
        "strike_server": np.array(starts) / 1e3,
        "health": health,
        "intervals": intervals,
        "orders": len(orders),
        "frames": len(frames),
    }


def run(seconds: float = 30.0, clients: int = 10, rate_hz: float = 60.0) -> dict[str, Any]:
    """Measure; returns the report (milliseconds, medians and p99, ratios to the baseline)."""
    base = stats.baseline_s()
    with subprocess_server("--no-replay", "--rate-hz", str(rate_hz)) as live:
        got = asyncio.run(_measure(live, seconds, clients))
    tick_ms = 1e3 / rate_hz
    report: dict[str, Any] = {
        "machine": stats.machine(),
        "rate_hz": rate_hz,
        "clients": clients,
        "seconds": seconds,
        "baseline": stats.summary(base, "us"),
        "orders": got["orders"],
        "frames_received": got["frames"],
    }
    h = got["health"]
    report["tick_lateness"] = {
        "p50_ms": h["tick_late_p50_ms"],
        "p99_ms": h["tick_late_p99_ms"],
        "runs": h["ticks"],
        "target_p99_ms": 2.0,
        "meets_target": h["tick_late_p99_ms"] <= 2.0,
        "source": "the server's own tick deadlines, over the measuring window",
    }
    jitter = np.abs(got["intervals"] - 1.0 / rate_hz)
    for key, samples, target in (
        ("head_to_frame", got["head"], tick_ms + 2.0),
        ("order_to_strike", got["strike"], tick_ms + 5.0),
        ("order_to_strike_server", got["strike_server"], tick_ms + 5.0),
        ("frame_interval_jitter", jitter, None),
    ):
        if samples.size == 0:
            report[key] = {"runs": 0}
            continue
        entry: dict[str, Any] = dict(stats.summary(samples, "ms"))
        entry["target_p99_ms"] = target
        entry["meets_target"] = None if target is None else entry["p99_ms"] <= target
        entry["ratio_to_baseline"] = stats.ratio_to_baseline(samples, base)
        report[key] = entry
    report["paper_order_to_strike_ms"] = PAPER_ORDER_TO_STRIKE_MS
    return report


def table(report: dict[str, Any]) -> str:
    rows = [f"{'measure':22s} {'p50 ms':>8s} {'p99 ms':>8s} {'target':>8s} {'runs':>6s}  paper"]
    paper = {"order_to_strike": f"{PAPER_ORDER_TO_STRIKE_MS:.0f} ms", "tick_lateness": "25-30 Hz"}
    for key in (
        "head_to_frame",
        "order_to_strike",
        "order_to_strike_server",
        "tick_lateness",
        "frame_interval_jitter",
    ):
        e = report[key]
        if not e.get("runs"):
            rows.append(f"{key:22s} {'-':>8s}")
            continue
        target = "-" if e["target_p99_ms"] is None else f"{e['target_p99_ms']:.2f}"
        rows.append(
            f"{key:22s} {e['p50_ms']:8.2f} {e['p99_ms']:8.2f} {target:>8s} "
            f"{e['runs']:6d}  {paper.get(key, '')}"
        )
    return "\n".join(rows)


def main(as_json: bool, seconds: float, clients: int) -> int:
    report = run(seconds=seconds, clients=clients)
    print(json.dumps(report, indent=2) if as_json else table(report))
    return 0
