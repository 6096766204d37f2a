"""The report pipeline on toy sizes: every section, plot and JSON file is produced and
REPORT.md shows the paper's rows beside ours (no timing is checked: speed is bench's)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sparring.bench import report
from sparring.server import cli
from sparring.server.search.clips import ORDERS

SECTIONS = (
    "## 1. The paper's table", "## 2. Search", "## 3. Accuracy", "## 4. What the design",
    "## 5. The server", "## 6. Fighters per tick", "## 7. Filmstrips", "## 8. Soak",
    "## 9. The user strikes back", "## 10. Following the user",
    "## 11. Motion quality of every strike", "## 12. Notes",
)  # fmt: skip
PAPER_ROWS = ("| order -> search starts | 3 ms |", "| 0.28 s |", "| 40 ms |", "| 88 us |",
              "| 515 us |", "| 1240 us |", "| 25-30 Hz |")  # fmt: skip
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("report")
    report.run_all(report.Settings.tiny(), folder)
    return folder


def test_every_section_and_paper_row_is_in_the_report(out: Path) -> None:
    text = (out / "REPORT.md").read_text(encoding="utf-8")
    for heading in SECTIONS:
        assert heading in text, heading
    for row in PAPER_ROWS:
        assert row in text, row
    assert "Intel" in text or "cores" in text
    assert "generated at commit `" in text


def test_every_image_the_report_links_exists_and_is_a_png(out: Path) -> None:
    text = (out / "REPORT.md").read_text(encoding="utf-8")
    linked = [ln.split("](", 1)[1].rstrip(")") for ln in text.splitlines() if ln.startswith("![")]
    expected = {"search_scaling.png", "adapt_vs_paper.png", "accuracy_variants.png",
                "latency_cdf.png", "tick_jitter.png", "fighters_per_tick.png",
                "accuracy_kid.png", "accuracy_giant.png", "following_paths.png",
                "following_turn.png", "quality_library.png", "quality_accad.png",
                "quality_bandai.png",
                *(f"filmstrip_{o}.png" for o in ORDERS)}  # fmt: skip
    assert expected <= set(linked)
    for name in linked:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 5000, name


def test_raw_json_holds_the_figures_the_report_shows(out: Path) -> None:
    for name in ("search", "adapt", "latency", "serverlat", "fighters", "order_path",
                 "accuracy", "filmstrip", "soak", "soak_100", "soak_300", "spar", "following",
                 "quality", "meta"):  # fmt: skip
        json.loads((out / f"{name}.json").read_text(encoding="utf-8"))
    acc = json.loads((out / "accuracy.json").read_text(encoding="utf-8"))
    assert set(acc["summary"]) == {"adapted", "no_eq1", "naive"}
    # the design buys accuracy: the naive retarget misses where the pipeline hits
    assert acc["summary"]["adapted"]["error_p50_m"] < acc["summary"]["naive"]["error_p50_m"]
    spar = json.loads((out / "spar.json").read_text(encoding="utf-8"))
    assert spar["result"]["levels"]["5"]["punches"] >= 1 and "difficulty 5:" in spar["table"]
    quality = json.loads((out / "quality.json").read_text(encoding="utf-8"))["result"]
    library = quality["library"]
    assert library["strikes"] == 12 and not any(library["missing"].values())  # kid x 4 x 3
    assert library["refused"] == [] and not any(library["first_missing"].values())
    # Bandai's one right kick flips the kid's elbow on the head-high target: refused, said
    assert any(r["order"] == "kick-right" and "kick_normal_001 misses flips" in r["refused"]
               for r in quality["bandai"]["refused"]), quality["bandai"]["refused"]
    assert not any(quality["bandai"]["missing"].values())  # what is played meets them all
    # the floor: the naive retarget (the actor's root path) floats the kid 15 cm up (sinks
    # the giant) where the adaptation stands on it
    stands = library["characters"]["kid"]["lowest_joint_m"]
    assert abs(library["naive"]["lowest_joint_m"] - stands) > 0.05 and abs(stands) < 0.03
    assert quality["accad"]["source"]["worst_skating_m"] > 0.05  # the capture's own shuffles
    meta = json.loads((out / "meta.json").read_text(encoding="utf-8"))
    assert set(meta["durations_s"]) == set(report.sections(report.Settings(), out))


def test_bench_report_redraws_from_the_json_alone(out: Path) -> None:
    (out / "REPORT.md").unlink()
    (out / "search_scaling.png").unlink()
    assert cli.main(["bench", "report", "--out", str(out)]) == 0
    assert (out / "REPORT.md").exists() and (out / "search_scaling.png").exists()
