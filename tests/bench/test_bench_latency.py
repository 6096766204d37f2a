"""The latency benchmark's code path on tiny settings (its figures are not asserted)."""

from __future__ import annotations

from sparring.bench import latency


def test_latency_bench_produces_every_figure() -> None:
    report = latency.run(seconds=5.0, clients=2)
    for key in ("head_to_frame", "order_to_strike", "tick_lateness", "frame_interval_jitter"):
        assert report[key]["runs"] > 0, key
        assert report[key]["p50_ms"] <= report[key]["p99_ms"]
    assert report["orders"] >= 1
    assert "ratio_to_baseline" in report["head_to_frame"]
    assert "order_to_strike" in latency.table(report)
