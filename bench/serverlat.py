"""Raw latency samples from a real server, for the report's CDFs and jitter table.

``sparring.bench.latency`` gives the summaries (p50/p99 against targets); the report also needs
every sample to draw distributions, and the same run repeated with 1, 10 and 20
viewers. Same method as ``sparring.bench.latency``, measured here from the outside on the
public surfaces only (OSC in, WebSocket frames out, ``/api/orders``, ``/api/health``):

- head -> frame: each OSC head sample carries a unique x (sequence number times
  ``TAG_M``); the first frame showing it closes the sample. Same monotonic clock.
- order -> strike: POST /api/orders, then the first frame whose fighter strikes.
- jitter: frame arrival intervals at one viewer minus the tick period, and the
  server's own tick lateness (p50/p99 from ``/api/health``).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Sequence
from typing import Any

import httpx
import numpy as np
from pythonosc.udp_client import SimpleUDPClient

from sparring.bench import stats
from sparring.bench.latency import viewer
from sparring.bench.live import Remote, subprocess_server
from sparring.protocol import frame as wire

TAG_M = 1e-5
HEAD = (0.0, 1.6, 0.0)
AUTH = {"Authorization": "Bearer test-token"}
ORDERS = ("punch-left", "punch-right", "kick-left", "kick-right")
Frames = list[tuple[float, wire.Frame]]


async def _heads(live: Remote, sent: dict[int, float], stop: asyncio.Event) -> None:
    osc = SimpleUDPClient("127.0.0.1", live.osc_port)
    start, seq = time.monotonic(), 0
    while not stop.is_set():
        await asyncio.sleep(max(0.0, start + seq / 120.0 - time.monotonic()))
        sent[seq] = time.monotonic()
        osc.send_message("/tracker/head/pose", [HEAD[0] + seq * TAG_M, HEAD[1], HEAD[2],
                                                0.0, 0.0, 0.0, 1.0])  # fmt: skip
        seq += 1


async def _orders(port: int, seconds: float, every_s: float) -> list[float]:
    times: list[float] = []
    async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{port}") as http:
        end = time.monotonic() + 10.0
        while time.monotonic() < end:  # walked into range, in guard
            f = (await http.get("/api/state")).json()["fighters"][0]
            if f["state"] == "guard" and (f["distance_m"] or 9.0) < 1.0:
                break
            await asyncio.sleep(0.1)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t = time.monotonic()
            r = await http.post("/api/orders", json={"order": ORDERS[len(times) % 4]},
                                headers=AUTH)  # fmt: skip
            if r.status_code == 202:
                times.append(t)
            await asyncio.sleep(every_s)
    return times


def _head_latency(frames: Frames, sent: dict[int, float]) -> list[float]:
    seen: set[int] = set()
    out = []
    for t, f in frames:
        seq = round((float(f.head_position_m[0]) - HEAD[0]) / TAG_M) if f.head_valid else -1
        if seq in sent and seq not in seen:
            seen.add(seq)
            out.append(t - sent[seq])
    return out


def _strike_latency(frames: Frames, orders: list[float]) -> list[float]:
    out = []
    for t0 in orders:
        hit = next((t for t, f in frames if t > t0 and f.fighters
                    and f.fighters[0].state == wire.FighterState.STRIKING), None)  # fmt: skip
        if hit is not None:
            out.append(hit - t0)
    return out


async def _measure(live: Remote, seconds: float, clients: int, every_s: float) -> dict[str, Any]:
    frames: Frames = []
    sent: dict[int, float] = {}
    stop, stop_heads = asyncio.Event(), asyncio.Event()
    views = [asyncio.create_task(viewer(live.http_port, frames if i == 0 else None, stop))
             for i in range(clients)]  # fmt: skip
    heads = asyncio.create_task(_heads(live, sent, stop_heads))
    await asyncio.sleep(0.5)
    t0 = time.monotonic()
    orders = await _orders(live.http_port, seconds, every_s)
    await asyncio.sleep(1.0)
    async with httpx.AsyncClient() as http:
        health = (await http.get(f"http://127.0.0.1:{live.http_port}/api/health",
                                 params={"window_s": time.monotonic() - t0})).json()  # fmt: skip
    stop_heads.set()
    stop.set()
    await asyncio.gather(heads, *views)
    arrivals = [t for t, _ in frames if t >= t0]
    return {
        "head_s": _head_latency(frames, sent),
        "strike_s": _strike_latency(frames, orders),
        "interval_s": np.diff(arrivals).tolist(),
        "health": health,
        "orders": len(orders),
    }


def run(clients: Sequence[int] = (1, 10, 20), seconds: float = 20.0, every_s: float = 1.6,
        rate_hz: float = 60.0) -> dict[str, Any]:  # fmt: skip
    """One fresh server per viewer count; raw samples (ms) and summaries."""
    base = stats.baseline_s()
    out: dict[str, Any] = {"rate_hz": rate_hz, "seconds": seconds,
                           "baseline": stats.summary(base, "us"), "clients": {}}  # fmt: skip
    for n in clients:
        with subprocess_server("--no-replay", "--rate-hz", str(rate_hz)) as live:
            got = asyncio.run(_measure(live, seconds, n, every_s))
        h = got["health"]
        row: dict[str, Any] = {
            "orders": got["orders"],
            "tick_late_p50_ms": h["tick_late_p50_ms"],
            "tick_late_p99_ms": h["tick_late_p99_ms"],
            "ticks": h["ticks"],
            "frame_rate_hz": 1.0 / float(np.median(got["interval_s"] or [np.inf])),
        }
        jitter = np.abs(np.array(got["interval_s"]) - 1.0 / rate_hz)
        for key, s in (
            ("head_to_frame", np.array(got["head_s"])),
            ("order_to_strike", np.array(got["strike_s"])),
            ("frame_jitter", jitter),
        ):
            row[key] = (
                (stats.summary(s, "ms") | {"ratio_to_baseline": stats.ratio_to_baseline(s, base)})
                if s.size
                else {"runs": 0}
            )
            row[key]["samples_ms"] = np.round(s * 1e3, 3).tolist()
        out["clients"][str(n)] = row
    return out
