"""The supervisor page takes ?token= out of the address bar once read, keeps it for a reload of
the tab, and without a token is told nothing by the server (the real page in Chromium)."""

from __future__ import annotations

from typing import Any

from playwright.sync_api import Page

from tests.web.conftest import Running

SUPERVISING = "window.panel && window.panel.linkState === 'connected' && window.panel.authed"


def _token_in_address(page: Page, token: str) -> bool:
    address: str = page.evaluate("location.href")
    return token in address or "token=" in address or token in page.url


def test_the_token_leaves_the_address_bar_and_a_reload_still_supervises(
    open_page: Any, server: Running
) -> None:
    panel: Page = open_page(f"/supervisor?token={server.token}&view=x", 1200, 800)
    panel.wait_for_function(SUPERVISING)
    assert not _token_in_address(panel, server.token)
    assert panel.evaluate("location.search") == "?view=x"  # other parameters stay
    assert panel.evaluate("history.length") == 2  # replaced, not pushed: no entry keeps it
    panel.reload()
    panel.wait_for_function(SUPERVISING)
    panel.wait_for_function("window.panel.state !== null")
    assert not _token_in_address(panel, server.token)


def test_without_a_token_the_page_gets_no_state_until_one_is_entered(
    open_page: Any, server: Running
) -> None:
    panel: Page = open_page("/supervisor", 1200, 800)
    panel.wait_for_function("window.panel && window.panel.linkState === 'connected'")
    panel.wait_for_timeout(1500)  # 15 states would have come before the token check
    assert panel.evaluate("window.panel.state") is None
    assert panel.evaluate("window.panel.linkState") == "connected"  # silence is not "lost"
    assert "no valid token" in panel.locator("#link").inner_text()
    panel.fill("#token", server.token)
    panel.click("#token-form button")
    panel.wait_for_function(SUPERVISING)
    panel.wait_for_function("window.panel.state !== null")
    assert panel.evaluate("sessionStorage.getItem('sparring-token')") == server.token
