"""The soak benchmark, short: a loaded ``sparring serve`` keeps answering and stays bounded.

About ten seconds of the full load (20 viewers, 3 slow, a 5,000/s OSC flood, orders every
200 ms). Only non-timing properties are asserted: every order answered, the server alive,
memory growth within the benchmark's bound, slow viewers not holding frames, the flood's
junk counted as rejected (up to what the kernel dropped before the server read it), and
every garbage collection run by the tick loop between ticks, none inside one.
"""

from __future__ import annotations

from typing import Any

import pytest

from sparring.bench import soak


@pytest.fixture(scope="module")
def result() -> dict[str, Any]:
    return soak.run(soak.Load(seconds=10.0, idle_s=2.0))


def test_the_server_survives_and_answers_every_order(result: dict[str, Any]) -> None:
    assert result["server_alive"]
    orders = result["orders"]
    assert orders["sent"] >= 20
    assert orders["unanswered"] == 0
    assert orders["accepted"] + orders["refused_with_reason"] == orders["sent"]
    assert all(isinstance(r, str) and r for r in orders["refusal_reasons"])


def test_memory_growth_is_bounded(result: dict[str, Any]) -> None:
    memory = result["memory"]
    assert len(memory["series_mib"]) >= 8
    assert memory["growth_mib"] <= soak.RSS_GROWTH_BOUND_MIB, memory


def test_slow_viewers_do_not_hold_more_than_one_frame(result: dict[str, Any]) -> None:
    stream = result["stream"]
    assert stream["frames_held_max"] is not None
    assert stream["frames_held_max"] <= stream["frames_held_bound"]
    assert stream["viewers_closed_by_server"] == 0
    assert all(hz > 0 for hz in stream["slow_viewer_frames_hz"])  # slow, but served
    assert stream["frames_skipped_total"] > 0  # frames were skipped, not queued, for them


def test_the_flood_junk_is_counted_as_rejected(result: dict[str, Any]) -> None:
    flood = result["flood"]
    assert flood["junk"] > 0 and flood["valid_head_poses"] > 0
    counted, drops = flood["counted_rejected"], flood["kernel_drops"]
    assert 0 < counted <= flood["junk"]
    assert drops is not None and counted + drops >= flood["junk"]
    for reason in ("garbage", "bad-pose", "unsupported-type-tag", "unknown-address", "oversize"):
        assert flood["by_reason"].get(reason, 0) > 0, reason


def test_under_load_collections_run_between_ticks_only(result: dict[str, Any]) -> None:
    gc = result["gc"]
    assert gc["automatic"] is False and gc["frozen_objects"] > 10_000
    assert gc["count"] > 0, gc  # the load makes garbage, and it is collected
    assert gc["in_tick"] == 0, gc
    assert all(g["scheduled"] == g["count"] for g in gc["generations"]), gc


def test_the_machine_probe_ticked_through_the_loaded_window(result: dict[str, Any]) -> None:
    probe = result["machine_probe"]
    # 10 s at 60 Hz, less what a loaded machine drops when it falls a tick behind
    assert 0.9 * 600 <= probe["ticks"] <= 601, probe
    late, over = probe["late_ms"], probe["overrun_ms"]
    assert 0.0 <= late["p50"] <= late["p99"] <= late["max"]
    assert 0.0 <= over["p50"] <= over["p99"] <= over["max"]


def test_fast_viewers_frames_are_counted_by_id(result: dict[str, Any]) -> None:
    frames = result["frames"]
    assert frames["fast_viewers_counted"] == soak.Load().viewers - soak.Load().slow
    assert 0 < frames["frames_received"] <= frames["frames_expected"]
