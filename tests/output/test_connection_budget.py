"""The connection cap read off the fd limit: what is safe, what is refused at start."""

from __future__ import annotations

import pytest

from sparring.server.config import Config, ConfigError
from sparring.server.output import connections


def test_the_default_cap_is_what_the_fd_limit_leaves_after_the_reserve() -> None:
    b = connections.budget(Config(), limit=1024, in_use=20)
    assert b.max_connections == 1024 - 20 - connections.RESERVE_FDS
    assert b.fd_limit == 1024 and b.fds_at_start == 20


def test_a_cap_at_or_below_the_safe_value_is_kept() -> None:
    safe = connections.safe_max(1024, 20)
    assert connections.budget(Config(max_connections=safe), 1024, 20).max_connections == safe
    assert connections.budget(Config(max_connections=5), 1024, 20).max_connections == 5


def test_a_cap_above_the_safe_value_names_itself_and_the_limit() -> None:
    safe = connections.safe_max(256, 10)
    with pytest.raises(ConfigError) as info:
        connections.budget(Config(max_connections=safe + 1), 256, 10)
    text = str(info.value)
    assert f"max_connections {safe + 1}" in text and f"safe {safe}" in text and "256" in text
    assert "\n" not in text


def test_a_limit_too_low_for_any_connection_is_refused() -> None:
    with pytest.raises(ConfigError, match="ulimit -n"):
        connections.budget(Config(), limit=64, in_use=10)


def test_this_process_reads_its_own_limit_and_descriptors() -> None:
    assert connections.fd_limit() > 0
    assert 3 <= connections.fds_in_use() < connections.fd_limit()
