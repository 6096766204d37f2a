"""The machine's own stalls, measured beside the server: a probe that ticks like it.

A tick that starts late or computes long can be the server's doing (its event loop busy,
a collection) or the machine's: the process was not running (other processes on the same
cores, the hypervisor, the kernel's own work). The probe tells them apart. It is a
process of its own, with none of the server's code, that keeps the server's schedule: it
sleeps to a deadline every ``1 / rate_hz`` s, then spins ``work_s`` of CPU (a tick's
compute). Its lateness is how late the machine woke a sleeping process on time; its
overrun, how long a running process was stopped mid-work. Run in the same window as a
load, its maximum is a floor under the server's: no tick can be reliably earlier than the
machine lets a process wake.

``python -m sparring.bench.hiccup SECONDS [START_AT]`` (START_AT on the machine's monotonic
clock, so another process can start it on its own schedule) prints its figures as JSON
(``summary``).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np

RATE_HZ = 60.0
WORK_S = 0.002  # about the server's tick compute with one fighter
STALL_S = 0.005  # a tick this late, or work this much overrun, is listed with its time


def probe(
    seconds: float, rate_hz: float = RATE_HZ, work_s: float = WORK_S, start_at_s: float = 0.0
) -> dict[str, Any]:
    """Tick for ``seconds`` from ``start_at_s`` (the machine's monotonic clock; 0: now); per
    tick, seconds late at wake-up and seconds of work overrun."""
    period = 1.0 / rate_hz
    late: list[float] = []
    overrun: list[float] = []
    stalls: list[list[float]] = []  # [deadline (machine monotonic s), late ms, overrun ms]
    time.sleep(max(0.0, start_at_s - time.monotonic()))
    start = time.monotonic()
    deadline = start + period
    while deadline < start + seconds:
        time.sleep(max(0.0, deadline - time.monotonic()))
        late.append(max(0.0, time.monotonic() - deadline))
        overrun.append(_spin(work_s))
        if max(late[-1], overrun[-1]) > STALL_S:
            stalls.append([deadline, late[-1] * 1e3, overrun[-1] * 1e3])
        deadline += period
        if time.monotonic() > deadline + period:
            deadline = time.monotonic()  # as the server: fell behind, do not catch up
    return {**summary(np.array(late), np.array(overrun), rate_hz, work_s), "stalls": stalls}


def _spin(work_s: float) -> float:
    """Busy for ``work_s``; returns how much longer it took (the process stopped meanwhile)."""
    t0 = time.perf_counter()
    while (now := time.perf_counter()) - t0 < work_s:
        pass
    return now - t0 - work_s


def _ms(x: np.ndarray) -> dict[str, float | None]:
    if not x.size:
        return {"p50": None, "p99": None, "max": None}
    got = {"p50": np.median(x), "p99": np.percentile(x, 99), "max": x.max()}
    return {k: float(v) * 1e3 for k, v in got.items()}


def summary(
    late_s: np.ndarray, overrun_s: np.ndarray, rate_hz: float, work_s: float
) -> dict[str, Any]:
    """Medians, p99 and maxima (ms) of the probe's lateness and overrun."""
    return {
        "source": f"a process sleeping to a {rate_hz:g} Hz deadline grid, then spinning "
        f"{work_s * 1e3:g} ms (sparring.bench.hiccup)",
        "ticks": int(late_s.size),
        "late_ms": _ms(late_s),
        "overrun_ms": _ms(overrun_s),
        "late_over_5ms": int(np.sum(late_s > STALL_S)),
        "overrun_over_5ms": int(np.sum(overrun_s > STALL_S)),
    }


def line(r: dict[str, Any]) -> str:
    """One line for a report: the probe's lateness and overrun."""
    late, over = r["late_ms"], r["overrun_ms"]
    if late["max"] is None:
        return "machine probe  no ticks"
    return (
        f"machine probe  {r['ticks']} ticks of a process beside the server: late p99 "
        f"{late['p99']:.2f} / max {late['max']:.2f} ms, {r['late_over_5ms']} over 5 ms; "
        f"work overrun p99 {over['p99']:.2f} / max {over['max']:.2f} ms"
    )


if __name__ == "__main__":
    start_at = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
    print(json.dumps(probe(float(sys.argv[1]), start_at_s=start_at)))
