"""`sparring bench soak`: a real server under load on loopback, watched from the outside.

The server runs in its own process (``sparring serve``). For ``seconds`` it gets:
- ``viewers`` stream WebSockets, ``slow`` of which read only ``slow_hz`` messages a second
  (their TCP buffers fill, so the server's sends to them block and their slot keeps the
  newest frame only);
- an OSC flood of ``flood_pps`` datagrams a second from another process: one in ten a
  valid head pose in the striking band, the rest junk of every kind the OSC edge refuses;
- an order every ``order_period_s``, alternately over HTTP and the supervisor WebSocket.

Reported: the server's tick lateness (its own deadlines; p99 target 2 ms) next to an
idle phase of the same run, its RSS over time (``/proc/PID/status``; the bound held is
``RSS_GROWTH_BOUND_MIB`` after warm-up), what the stream holds per client, flood packets
sent / counted as rejected / dropped by the kernel (``/proc/net/udp``), and every order's
answer (accepted, or refused with a reason) with its latency; medians and p99 with a ratio
to ``sparring.bench.stats``'s baseline measured in the same run.
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import httpx
import numpy as np
import websockets
from pythonosc.osc_message_builder import OscMessageBuilder

from sparring.bench import hiccup, soak_ticks, stats

if TYPE_CHECKING:
    from sparring.bench.live import Remote

TOKEN = "test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
ORDERS = ("punch-left", "kick-right", "punch-right", "kick-left")
RSS_GROWTH_BOUND_MIB = 32.0  # after warm-up; a leak of one frame per tick would pass it in ~6 min
TICK_P99_TARGET_MS = 2.0
CONNECT_WITHIN_S = 60.0  # for every viewer's first frame
SLOW_RCVBUF = 4096  # bytes: a slow viewer's socket receive buffer (the kernel doubles it)
HEAD_M = (0.0, 1.6, 1.2)


@dataclass
class Load:
    seconds: float = 60.0
    viewers: int = 20
    slow: int = 3
    slow_hz: float = 10.0  # messages a slow viewer reads a second (frames and texts)
    flood_pps: float = 5000.0
    order_period_s: float = 0.2
    rate_hz: float = 60.0
    idle_s: float = 5.0
    warmup_s: float = 3.0
    gc: str = "idle"  # the server's --gc (server/collector.py)


# -- the flood (its own process, `python -m sparring.bench.soak flood PORT PPS SECONDS`) ----------


def _message(address: str, *args: Any) -> bytes:
    b = OscMessageBuilder(address)
    for a in args:
        b.add_arg(a)
    return bytes(b.build().dgram)


def junk_packets() -> dict[str, bytes]:
    """One datagram of each kind the OSC edge must refuse, by what is wrong with it."""
    nan = float("nan")
    return {
        "random-bytes": bytes(range(7, 90)),
        "wrong-tags": b"/tracker/head/pose\0\0,fQ\0" + bytes(8),
        "too-few-args": _message("/tracker/head/pose", 0.1, 1.6),
        "too-many-args": _message("/tracker/head/pose", *([0.5] * 12)),
        "nan": _message("/tracker/head/pose", nan, 1.6, 0.0, 0.0, 0.0, 0.0, 1.0),
        "huge": _message("/tracker/head/pose", 1e30, 1.6, 0.0, 0.0, 0.0, 0.0, 1.0),
        "unknown-address": _message("/what/is/this", 1.0),
        "bad-order": _message("/fighter/order", 42),
        "oversize": b"/tracker/head/pose\0\0,b\0\0" + struct.pack(">i", 9000) + bytes(9000),
        "bad-bundle": b"#bundle\0" + bytes(8) + struct.pack(">i", -4),
    }


def flood(port: int, pps: float, seconds: float, start_at_s: float = 0.0) -> tuple[int, int]:
    """Send ``pps`` datagrams a second for ``seconds`` from ``start_at_s`` (the machine's
    monotonic clock); returns (valid, junk) counts."""
    junk = list(junk_packets().values())
    head = _message("/tracker/head/pose", *HEAD_M, 0.0, 0.0, 0.0, 1.0)
    cycle = [head if i % 10 == 0 else junk[i % len(junk)] for i in range(100)]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = valid = 0
    time.sleep(max(0.0, start_at_s - time.monotonic()))
    start = time.monotonic()
    while (now := time.monotonic()) - start < seconds:
        due = int((now - start) * pps)
        while sent < due:
            packet = cycle[sent % len(cycle)]
            sock.sendto(packet, ("127.0.0.1", port))
            valid += packet is head
            sent += 1
        time.sleep(0.002)
    sock.close()
    return valid, sent - valid


def udp_drops(port: int) -> int | None:
    """Datagrams the kernel dropped for the local UDP socket on ``port`` (Linux), or None."""
    try:
        with open("/proc/net/udp", encoding="ascii") as fh:
            next(fh)
            for line in fh:
                cols = line.split()
                if int(cols[1].split(":")[1], 16) == port:
                    return int(cols[-1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def rss_mib(pid: int) -> float:
    """Resident set size of a process, MiB (``VmRSS`` in ``/proc/PID/status``)."""
    with open(f"/proc/{pid}/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for process {pid}")


# -- the clients ---------------------------------------------------------------------


@dataclass
class Tally:
    frames: list[int] = field(default_factory=list)  # per viewer
    frame_ids: list[tuple[int, int] | None] = field(default_factory=list)  # first, last
    closed_by_server: int = 0
    answers: list[dict[str, Any]] = field(default_factory=list)
    rss: list[tuple[float, float]] = field(default_factory=list)
    health: list[dict[str, Any]] = field(default_factory=list)
    health_missed: int = 0  # health requests that timed out during the load
    loaded: dict[str, Any] | None = None  # the health over the loaded window, before closing
    connected: int = 0  # viewers that have received a frame
    first_s: list[float] = field(default_factory=list)  # per viewer: its first frame (monotonic)
    stop_s: float = 0.0
    flood: tuple[int, int] = (0, 0)  # valid, junk datagrams sent in the loaded window
    probe: dict[str, Any] = field(default_factory=dict)  # sparring.bench.hiccup, same window

    def count_frame(self, index: int, data: bytes) -> None:
        """One frame received by viewer ``index``; its id (header bytes 8-11) is kept."""
        self.frames[index] += 1
        frame_id = int.from_bytes(data[8:12], "little")
        ids = self.frame_ids[index]
        if ids is None:
            self.connected += 1
            self.first_s[index] = time.monotonic()
        self.frame_ids[index] = (frame_id, frame_id) if ids is None else (ids[0], frame_id)


async def _viewer(port: int, slow_hz: float | None, stop: asyncio.Event, tally: Tally) -> None:
    index = len(tally.frames)
    tally.frames.append(0)
    tally.frame_ids.append(None)
    tally.first_s.append(float("nan"))
    url = f"ws://127.0.0.1:{port}/ws/stream"
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if slow_hz:  # a small window, so the server's sends block instead of filling kernel buffers
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, SLOW_RCVBUF)
    sock.connect(("127.0.0.1", port))
    sock.setblocking(False)
    queue = 1 if slow_hz else 64
    async with websockets.connect(url, sock=sock, compression=None, max_queue=queue) as ws:
        try:
            # No timeout per message (a task each in Python 3.11): frames come 60 times a
            # second, so the stop is seen at the next one; a closed stream ends the loop.
            async for data in ws:
                if isinstance(data, bytes):
                    tally.count_frame(index, data)
                if stop.is_set():
                    return
                if slow_hz:
                    await asyncio.sleep(1.0 / slow_hz)
        except websockets.ConnectionClosedError:
            pass
        tally.closed_by_server += not stop.is_set()


async def _orders(live: Remote, load: Load, stop: asyncio.Event, tally: Tally) -> None:
    url = f"ws://127.0.0.1:{live.http_port}/ws/supervisor"
    async with (
        httpx.AsyncClient(base_url=f"http://127.0.0.1:{live.http_port}", timeout=10) as http,
        websockets.connect(url, additional_headers=AUTH) as ws,
    ):
        k = 0
        next_s = time.monotonic()
        while not stop.is_set():
            order = ORDERS[k % len(ORDERS)]
            t0 = time.monotonic()
            if k % 2 == 0:
                answer = await _http_order(http, order)
            else:
                answer = await _ws_order(ws, order)
            answer["latency_s"] = time.monotonic() - t0
            answer["channel"] = "http" if k % 2 == 0 else "supervisor-ws"
            tally.answers.append(answer)
            k += 1
            next_s += load.order_period_s
            await asyncio.sleep(max(0.0, next_s - time.monotonic()))


async def _http_order(http: httpx.AsyncClient, order: str) -> dict[str, Any]:
    try:
        r = await http.post("/api/orders", json={"order": order}, headers=AUTH)
        body: dict[str, Any] = r.json()
        return {"status": r.status_code, **body}
    except (httpx.HTTPError, ValueError) as exc:
        return {"status": None, "error": repr(exc)}


async def _ws_order(ws: Any, order: str) -> dict[str, Any]:
    await ws.send(json.dumps({"type": "order", "order": order}))
    try:
        while True:
            msg = json.loads(await asyncio.wait_for(ws.recv(), timeout=10))
            if msg["type"] in ("answer", "error"):
                return {"status": "ws", **msg}
    except (TimeoutError, websockets.ConnectionClosed) as exc:
        return {"status": None, "error": repr(exc)}


async def _watch(live: Remote, stop: asyncio.Event, tally: Tally, t0: float) -> None:
    """RSS every second, the server's health every five (a late answer is a missed sample:
    an overloaded server is what a soak is for)."""
    url = f"http://127.0.0.1:{live.http_port}"
    async with httpx.AsyncClient(base_url=url, timeout=10) as http:
        k = 0
        while not stop.is_set():
            tally.rss.append((time.monotonic() - t0, rss_mib(live.process.pid)))
            if k % 5 == 4:
                try:
                    h = (await http.get("/api/health", params={"window_s": 5})).json()
                except httpx.HTTPError:
                    tally.health_missed += 1
                else:
                    tally.health.append(
                        {"t_s": time.monotonic() - t0, "load_1min": os.getloadavg()[0], **h}
                    )
            k += 1
            await asyncio.sleep(1.0)


async def _health_now(live: Remote, window_s: float) -> dict[str, Any]:
    url = f"http://127.0.0.1:{live.http_port}"
    async with httpx.AsyncClient(base_url=url, timeout=10) as http:
        got: dict[str, Any] = (await http.get("/api/health", params={"window_s": window_s})).json()
        return got


async def _load(live: Remote, load: Load) -> Tally:
    tally = Tally()
    stop = asyncio.Event()
    t0 = time.monotonic()
    tasks = [
        asyncio.create_task(_viewer(live.http_port, load.slow_hz if i < load.slow else None,
                                    stop, tally))
        for i in range(load.viewers)
    ]  # fmt: skip
    tasks.append(asyncio.create_task(_watch(live, stop, tally, t0)))
    await _all_connected(tally, load.viewers, CONNECT_WITHIN_S)
    # The connect storm is not the loaded window, nor are the helpers' start-ups: two
    # Python processes importing numpy take both cores for a moment (a tick 8 ms late).
    start_at_s = time.monotonic() + load.warmup_s
    flood, probe = _start_flood(live, load, start_at_s), _start_probe(load, start_at_s)
    await asyncio.sleep(max(0.0, start_at_s - time.monotonic()))
    if load.order_period_s > 0:
        tasks.append(asyncio.create_task(_orders(live, load, stop, tally)))
    await asyncio.sleep(load.seconds)
    tally.loaded = await _health_now(live, load.seconds)  # before 100s of viewers close at once
    tally.stop_s = time.monotonic()
    stop.set()
    await asyncio.gather(*tasks)
    valid, junk = _printed(flood)
    tally.flood, tally.probe = (int(valid), int(junk)), _printed(probe)
    return tally


async def _all_connected(tally: Tally, viewers: int, within_s: float) -> None:
    """Until every viewer has had a frame (or ``within_s``: the soak then goes on with
    those it has, and the report's viewer figures show the others)."""
    until = time.monotonic() + within_s
    while tally.connected < viewers and time.monotonic() < until:
        await asyncio.sleep(0.05)


# -- the run and its report -------------------------------------------------------------


def _start_flood(live: Remote, load: Load, start_at_s: float) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "sparring.bench.soak", "flood", str(live.osc_port)]
    cmd += [str(load.flood_pps), str(load.seconds), str(start_at_s)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def _start_probe(load: Load, start_at_s: float) -> subprocess.Popen[str]:
    """The machine's own stalls over the same window (``sparring.bench.hiccup``)."""
    cmd = [sys.executable, "-m", "sparring.bench.hiccup", str(load.seconds), str(start_at_s)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def _printed(proc: subprocess.Popen[str]) -> Any:
    """What a helper process (the flood, the probe) printed as JSON once it ends."""
    out, _ = proc.communicate(timeout=30)
    return json.loads(out)


def measure(load: Load) -> dict[str, Any]:
    """Run the soak; the raw figures (see ``report`` for the summary)."""
    from sparring.bench.live import (  # here: the flood's process need not import it
        subprocess_server,
        wait_warm,
    )

    flags = ("--no-replay", "--rate-hz", str(load.rate_hz), "--gc", load.gc)
    with subprocess_server(*flags, token=TOKEN) as live:
        base_url = f"http://127.0.0.1:{live.http_port}"
        with httpx.Client(base_url=base_url, timeout=10) as http:
            warm_s = wait_warm(live.http_port)
            time.sleep(load.idle_s)
            idle = http.get("/api/health", params={"window_s": load.idle_s}).json()
            drops_before = udp_drops(live.osc_port)
            tally = asyncio.run(_load(live, load))
            time.sleep(0.5)  # the last datagrams read
            final = http.get("/api/health", params={"window_s": min(60.0, load.seconds)}).json()
            drops_after = udp_drops(live.osc_port)
            alive = live.process.poll() is None
    drops = None if drops_before is None or drops_after is None else drops_after - drops_before
    return {
        "idle": idle,
        "final": final,
        "tally": tally,
        "flood": {"valid": tally.flood[0], "junk": tally.flood[1], "kernel_drops": drops},
        "alive": alive,
        "warm_up_s": warm_s,
        "probe": tally.probe,
    }


def _orders_report(answers: list[dict[str, Any]], base: np.ndarray) -> dict[str, Any]:
    accepted = [a for a in answers if a.get("accepted") is True]
    refused = [a for a in answers if a.get("accepted") is False and a.get("reason")]
    reasons: dict[str, int] = {}
    for a in refused:
        reasons[a["reason"]] = reasons.get(a["reason"], 0) + 1
    latency = np.array([a["latency_s"] for a in answers])
    out: dict[str, Any] = {
        "sent": len(answers),
        "accepted": len(accepted),
        "refused_with_reason": len(refused),
        "unanswered": len(answers) - len(accepted) - len(refused),
        "refusal_reasons": reasons,
    }
    if latency.size:
        out["answer_latency"] = {
            **stats.summary(latency, "ms"),
            "ratio_to_baseline": stats.ratio_to_baseline(latency, base),
        }
    return out


def _memory_report(rss: list[tuple[float, float]], warmup_s: float) -> dict[str, Any]:
    after = [(t, m) for t, m in rss if t >= warmup_s] or rss
    t = np.array([x for x, _ in after])
    m = np.array([y for _, y in after])
    slope = float(np.polyfit(t, m, 1)[0] * 60.0) if t.size > 2 else None
    growth = float(m.max() - m[0])
    return {
        "source": "VmRSS of the server process, /proc/PID/status, every second",
        "rss_after_warmup_mib": float(m[0]),
        "rss_max_mib": float(m.max()),
        "rss_end_mib": float(m[-1]),
        "growth_mib": growth,
        "slope_mib_per_min": slope,
        "bound_growth_mib": RSS_GROWTH_BOUND_MIB,
        "within_bound": growth <= RSS_GROWTH_BOUND_MIB,
        "series_mib": [[round(x, 1), round(y, 2)] for x, y in rss],
    }


def _costs(health: dict[str, Any], name: str) -> dict[str, float | None]:
    """p50, p99 and max (ms) of one of the health's timings (``/api/health``'s ``_costs``)."""
    return {k: health.get(f"{name}_{k}_ms") for k in ("p50", "p99", "max")}


def _tick_report(
    load: Load, idle: dict[str, Any], final: dict[str, Any], tally: Tally, base: np.ndarray
) -> dict[str, Any]:
    loaded = tally.loaded or final
    p50, p99 = loaded["tick_late_p50_ms"], loaded["tick_late_p99_ms"]
    idle_p99 = idle["tick_late_p99_ms"]
    target_p99 = soak_ticks.targets(load.viewers)["p99"] or TICK_P99_TARGET_MS
    return {
        "source": "the server's own tick deadlines (GET /api/health) over the loaded window "
        "(after the viewers' warm-up, before they close)",
        "p50_ms": p50,
        "p99_ms": p99,
        "max_ms": loaded.get("tick_late_max_ms"),
        "max_ms_connecting": tally.health[0]["tick_late_max_ms"] if tally.health else None,
        "max_ms_with_the_closing": final.get("tick_late_max_ms"),
        "target_p99_ms": target_p99,
        "meets_target": p99 <= target_p99,
        **soak_ticks.lateness_checks(load.viewers, loaded, base),
        "idle_p50_ms": idle["tick_late_p50_ms"],
        "idle_p99_ms": idle_p99,
        "ratio_p99_to_idle": p99 / idle_p99 if idle_p99 else None,
        "ratio_p50_to_baseline": (p50 / 1e3) / float(np.median(base)),
        "p99_ms_per_5s_window": [h["tick_late_p99_ms"] for h in tally.health],
        "max_ms_per_5s_window": [h["tick_late_max_ms"] for h in tally.health],
        "compute_ms": _costs(loaded, "tick_cost"),
        "extra_ticks": loaded.get("extra_ticks"),
        "extra_compute_ms": _costs(loaded, "extra_tick_cost"),
        "machine_load_1min_per_window": [round(h["load_1min"], 2) for h in tally.health],
    }


def _stream_report(load: Load, tally: Tally, final: dict[str, Any]) -> dict[str, Any]:
    """Per-viewer frame rates, and what the server's slots held (sampled every 5 s)."""
    connected_s = tally.stop_s - np.array(tally.first_s)  # NaN: never had a frame
    hz = np.where(np.isnan(connected_s), 0.0, np.array(tally.frames) / connected_s)
    fast, slow = hz[load.slow :], hz[: load.slow]  # each over its own time connected
    queued = [h["stream_slots"]["texts_queued_max"] for h in tally.health if "stream_slots" in h]
    held = [h["stream_slots"]["frames_held"] for h in tally.health if "stream_slots" in h]
    skipped = [h["stream_slots"]["frames_skipped"] for h in tally.health if "stream_slots" in h]
    return {
        "fast_viewer_frames_hz_min": float(fast.min()) if fast.size else None,
        "fast_viewer_frames_hz_p50": float(np.median(fast)) if fast.size else None,
        "slow_viewer_frames_hz": [round(float(x), 2) for x in slow],
        "viewers_closed_by_server": tally.closed_by_server,
        "clients_at_end": final["stream_clients"],
        "frames_held_max": max(held, default=None),
        "frames_held_bound": load.viewers,
        "texts_queued_max": max(queued, default=None),
        "frames_skipped_total": max(skipped, default=None),  # by the connected viewers' slots
    }


def _flood_report(load: Load, got: dict[str, Any]) -> dict[str, Any]:
    f = got["flood"]
    before = got["idle"]["rejected"].get("osc", {})
    after = got["final"]["rejected"].get("osc", {})
    by_reason = {k: n - before.get(k, 0) for k, n in after.items() if n - before.get(k, 0)}
    counted = sum(by_reason.values())
    return {
        "target_pps": load.flood_pps,
        "sent": f["valid"] + f["junk"],
        "achieved_pps": (f["valid"] + f["junk"]) / load.seconds,
        "valid_head_poses": f["valid"],
        "junk": f["junk"],
        "junk_kinds": sorted(junk_packets()),
        "counted_rejected": counted,
        "kernel_drops": f["kernel_drops"],
        "by_reason": by_reason,
    }


def report(load: Load, got: dict[str, Any], base: np.ndarray) -> dict[str, Any]:
    tally: Tally = got["tally"]
    return {
        "machine": {**stats.machine(), "load_average_1min": os.getloadavg()[0]},
        "load": load.__dict__,
        "baseline": stats.summary(base, "us"),
        "server_alive": got["alive"],
        "warm_up_s": got["warm_up_s"],  # start to planner and bodies ready, not measured
        "health_requests_missed": tally.health_missed,  # timed out (10 s) during the load
        "tick_lateness": _tick_report(load, got["idle"], got["final"], tally, base),
        "machine_probe": got["probe"],
        "late_ticks": soak_ticks.late_ticks_report(tally.loaded or got["final"], got["probe"]),
        "gc": soak_ticks.gc_report(got["idle"], got["final"]),
        "frames": soak_ticks.frames_report(load, tally),
        "memory": _memory_report(tally.rss, load.warmup_s),
        "stream": _stream_report(load, tally, got["final"]),
        "flood": _flood_report(load, got),
        "orders": _orders_report(tally.answers, base),
        "rejected_at_end": got["final"]["rejected"],
    }


def run(load: Load | None = None) -> dict[str, Any]:
    load = load or Load()
    base = stats.baseline_s()
    return report(load, measure(load), base)


def table(r: dict[str, Any]) -> str:
    t, m, s, f, o = r["tick_lateness"], r["memory"], r["stream"], r["flood"], r["orders"]
    return "\n".join(
        [
            f"tick lateness  p50 {t['p50_ms']:.3f} ms  p99 {t['p99_ms']:.3f} ms "
            f"(target {t['target_p99_ms']} ms; idle p99 {t['idle_p99_ms']:.3f} ms)",
            *soak_ticks.table_lines(r),
            hiccup.line(r["machine_probe"]),
            f"server RSS     {m['rss_after_warmup_mib']:.1f} -> max {m['rss_max_mib']:.1f} MiB "
            f"(growth {m['growth_mib']:.1f}, bound {m['bound_growth_mib']:.0f} MiB)",
            f"viewers        fast p50 {s['fast_viewer_frames_hz_p50']:.1f} Hz, slow "
            f"{s['slow_viewer_frames_hz']} Hz, closed by server {s['viewers_closed_by_server']}",
            f"OSC flood      {f['sent']} sent ({f['achieved_pps']:.0f}/s), junk {f['junk']}, "
            f"counted {f['counted_rejected']}, kernel drops {f['kernel_drops']}",
            f"orders         {o['sent']} sent, {o['accepted']} accepted, "
            f"{o['refused_with_reason']} refused with a reason, {o['unanswered']} unanswered",
            f"server alive   {r['server_alive']}",
        ]
    )


def main(as_json: bool, load: Load) -> int:
    r = run(load)
    print(json.dumps(r, indent=2) if as_json else table(r))
    return 0


if __name__ == "__main__" and sys.argv[1:2] == ["flood"]:
    start_at = float(sys.argv[5]) if len(sys.argv) > 5 else 0.0
    print(json.dumps(flood(int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), start_at)))
