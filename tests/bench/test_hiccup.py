"""The machine probe: its schedule and its summary, on figures that can be checked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sparring.bench import hiccup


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
