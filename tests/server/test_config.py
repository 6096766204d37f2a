from __future__ import annotations

from pathlib import Path

import pytest

from sparring.server import config


def test_defaults_bind_loopback_with_units_in_names() -> None:
    c = config.load(environ={})
    assert c.host == "127.0.0.1" and c.http_port == 8000 and c.osc_port == 9000
    assert c.dtrack_port == 5000 and c.rate_hz == 60.0
    assert c.replay_enabled  # no tracker configured


def test_precedence_file_then_environment_then_flags(tmp_path: Path) -> None:
    path = tmp_path / "lab.toml"
    path.write_text(
        'http_port = 8100\nosc_port = 9100\nvrpn = ["Head0@tcp://127.0.0.1:3883"]\n'
        '[tracking]\nhead_body = "glasses"\n[[fighters]]\nid = 0\ncharacter = "kid"\n'
        '[[fighters]]\nid = 1\ncharacter = "giant"\n'
    )
    c = config.load(path, {"osc_port": 9200}, environ={"SPARRING_HTTP_PORT": "8200"})
    assert (c.http_port, c.osc_port) == (8200, 9200)
    assert c.tracking.head_body == "glasses"
    assert [f.character for f in c.fighters] == ["kid", "giant"]
    assert not c.replay_enabled  # a tracker is configured


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("osc_prot = 1\n", "unknown key(s) osc_prot"),
        ("rate_hz = 0\n", "rate_hz must be in 1..1000"),
        ("tracker_rate_hz = 0\n", "tracker_rate_hz must be in 1..1000"),
        ("http_port = 70000\n", "http_port must be a port number"),
        ("[tracking]\nlost_after = 1\n", "tracking.lost_after"),
        ("[[fighters]]\nid = 0\n[[fighters]]\nid = 0\n", "fighter ids must be unique"),
        ("http_port = \n", "lab.toml"),
        ("[tracking]\nvrpn_sensors = {elbow = 1}\n", "tracking.vrpn_sensors: unknown bod"),
        ("[tracking]\ndtrack_bodies = {head = 1, hand_left = 1}\n", "must be distinct"),
        ("[tracking]\ndtrack_bodies = {head = 'x'}\n", "dtrack_bodies.head must be int"),
        ("[tracking]\ndtrack_bodies = [1, 2]\n", "dtrack_bodies must be a table"),
    ],
)
def test_bad_configuration_names_the_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "lab.toml"
    path.write_text(text)
    with pytest.raises(config.ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        config.load(path, environ={})


def test_bad_environment_value_is_named() -> None:
    with pytest.raises(config.ConfigError, match="http_port must be int"):
        config.load(environ={"SPARRING_HTTP_PORT": "eighty"})


def test_tracked_body_ids_from_a_table_or_pairs(tmp_path: Path) -> None:
    path = tmp_path / "lab.toml"
    path.write_text(
        "[tracking]\nhead_body = 'glasses'\nvrpn_sensors = {head = 2, hand_right = 0}\n"
    )
    t = config.load(path, environ={}).tracking
    assert t.vrpn_sensors == {"head": 2, "hand_right": 0}
    assert t.names(t.vrpn_sensors) == {2: "glasses", 0: "hand_right"}  # the head keeps its name
    assert t.dtrack_bodies == {"head": 0, "hand_left": 1, "hand_right": 2}  # the default
    pairs = config.load(None, {"tracking": {"dtrack_bodies": "head=4, hand_left=7"}}, environ={})
    assert pairs.tracking.dtrack_bodies == {"head": 4, "hand_left": 7}
