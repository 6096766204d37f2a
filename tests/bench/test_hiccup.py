"""The machine probe: its schedule and its summary, on figures that can be checked by hand."""

from __future__ import annotations

import time

import numpy as np
import pytest

from sparring.bench import hiccup, soak_ticks


def test_summary_of_known_lateness_and_overrun() -> None:
    late = np.array([0.0, 0.001, 0.002, 0.006])
    over = np.array([0.0, 0.0, 0.0075, 0.0])
    r = hiccup.summary(late, over, 60.0, 0.002)
    assert r["ticks"] == 4
    assert r["late_ms"]["p50"] == pytest.approx(1.5)
    assert r["late_ms"]["max"] == pytest.approx(6.0)
    assert r["overrun_ms"]["max"] == pytest.approx(7.5)
    assert (r["late_over_5ms"], r["overrun_over_5ms"]) == (1, 1)
    assert "late p99" in hiccup.line(r) and "max 6.00 ms" in hiccup.line(r)


def test_no_ticks_is_said_not_divided_by() -> None:
    r = hiccup.summary(np.array([]), np.array([]), 60.0, 0.002)
    assert r["late_ms"]["max"] is None
    assert hiccup.line(r) == "machine probe  no ticks"


def test_the_probe_keeps_a_deadline_grid_and_spins_its_work() -> None:
    r = hiccup.probe(0.5, rate_hz=40.0, work_s=0.001)
    assert 18 <= r["ticks"] <= 20  # 0.5 s at 40 Hz, the first deadline one period in
    assert r["late_ms"]["p50"] < 25.0  # woken within a period of each deadline
    assert r["overrun_ms"]["p50"] >= 0.0


def test_a_server_tick_late_beside_a_probe_stall_is_the_machines() -> None:
    loaded = {"late_ticks": [[100.0, 7.0], [100.5, 9.0], [200.0, 6.0]]}
    probe = {"stalls": [[100.03, 8.0, 0.0], [150.0, 0.0, 12.0]]}
    r = soak_ticks.late_ticks_report(loaded, probe)
    assert (r["over_5ms"], r["with_a_machine_stall"], r["server_own"]) == (3, 1, 2)
    assert [t["machine_stall"] for t in r["ticks"]] == [True, False, False]
    assert r["server_own_max_ms"] == pytest.approx(9.0)


def test_no_late_ticks_and_no_probe_stalls() -> None:
    r = soak_ticks.late_ticks_report({"late_ticks": []}, {})
    assert (r["over_5ms"], r["server_own"], r["server_own_max_ms"]) == (0, 0, None)


def test_the_probe_lists_its_stalls_with_their_times() -> None:
    t0 = time.monotonic()
    r = hiccup.probe(0.3, rate_hz=40.0, work_s=0.03)  # work longer than the period: late
    assert r["stalls"] and all(t0 < s[0] < t0 + 1.0 for s in r["stalls"])
    assert all(max(s[1], s[2]) > 5.0 for s in r["stalls"])
