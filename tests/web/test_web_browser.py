"""The household's page in a real headless Chromium at phone size, against the real daemon and the SITL."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import pytest

from companion.control import request
from tests.companion.e2e import wait_until
from tests.web.conftest import PHONE, Daemon

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(400)]

# states whose words do not depend on a failsafe (a failsafe's landing has its own words)
STATE_WORDS = {"outbound": "Flying to the armchair", "hover": "At the armchair", "return": "Coming back to the dock"}
FLIGHT_WORDS = ["Flying to the armchair", "At the armchair", "Coming back to the dock", "Landing", "Back on the dock"]
SCREENSHOTS = os.environ.get("WEB_SCREENSHOTS_DIR")  # set to docs/img to refresh the README's screenshots


def shot(page: Any, tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    page.screenshot(path=str(path), full_page=True)
    if SCREENSHOTS:
        shutil.copy(path, Path(SCREENSHOTS) / name)


def steps(page: Any) -> list[str]:
    return [t.strip() for t in page.locator("#steps li").all_inner_texts()]


def in_order(seen: list[str], wanted: list[str]) -> bool:
    it = iter(seen)
    return all(any(s == w for s in it) for w in wanted)


def until(page: Any, js: str, timeout_s: float, what: str) -> None:
    """Poll a JavaScript expression in the page (the page's CSP forbids Playwright's in-page eval polling)."""
    try:
        wait_until(lambda: bool(page.evaluate(js)), timeout_s, what, period_s=0.1)
    except AssertionError as exc:  # say what the page showed instead
        raise AssertionError(f"{exc}; the page's steps: {steps(page)}") from None


def words_are(page: Any, text: str, timeout_s: float) -> None:
    until(page, f"document.getElementById('words').textContent === {json.dumps(text)}", timeout_s, repr(text))


def phone(browser: Any) -> Any:
    return browser.new_context(viewport=PHONE, device_scale_factor=2, is_mobile=True, has_touch=True).new_page()


def test_page_refuses_without_token_and_flies_to_the_armchair_showing_each_state(
        daemon: Daemon, browser: Any, tmp_path: Path) -> None:
    page = phone(browser)
    refused = page.goto(daemon.url)
    assert refused is not None and refused.status == 401 and "Unauthorized" in page.content()
    assert page.locator("#words").count() == 0
    printed = daemon.companion("token")
    assert printed.returncode == 0 and printed.stdout.strip() == daemon.token(), printed.stderr
    loaded = page.goto(f"{daemon.url}?token={daemon.token()}")
    assert loaded is not None and loaded.status == 200 and page.url == daemon.url  # the token left the address
    words_are(page, "Ready on the dock", 30)
    armchair = page.get_by_role("button", name="Bring it to the armchair")
    assert armchair.is_visible() and page.locator("#places button").count() == 4
    assert armchair.bounding_box()["height"] >= 56  # type: ignore[index]  # a large touch target (CSS px)
    assert page.locator("#map rect.dock").count() == 1 and page.locator("#map circle.place").count() == 4
    assert page.evaluate("document.documentElement.scrollWidth") <= PHONE["width"]  # no sideways scrolling
    shot(page, tmp_path, "web-ready.png")
    armchair.click()
    words_are(page, "Flying to the armchair", 180)
    until(page, "document.getElementById('drone').getAttribute('visibility') === 'visible' && "
                "document.querySelector('#map .plan').getAttribute('points').length > 0", 20,
          "the drone and the plan on the top view")
    shot(page, tmp_path, "web-flying.png")
    until(page, "[...document.querySelectorAll('#steps li')].some(li => li.textContent === 'Back on the dock' || "
                "li.textContent.startsWith('Stopped: '))", 180, "the end of the mission")
    (folder,) = list(daemon.logs.iterdir())
    wait_until(lambda: (folder / "summary.json").exists(), 20, "summary.json")
    summary = json.loads((folder / "summary.json").read_text())
    records = [json.loads(line) for line in (folder / "events.jsonl").open()]
    assert summary["result"] == "completed", summary["exit_reason"]
    # the page showed what the daemon did, in its order, ending on the dock
    logged = [STATE_WORDS[r["state"]] for r in records if r["kind"] == "state" and r.get("state") in STATE_WORDS]
    expected = [w for i, w in enumerate(logged) if i == 0 or logged[i - 1] != w] + ["Back on the dock"]
    assert in_order(steps(page), expected), (expected, steps(page))
    assert in_order(steps(page), FLIGHT_WORDS), steps(page)
    assert page.locator("#battery").inner_text().startswith("Battery ")
    commands = [r for r in records if r["kind"] == "command" and r.get("source")]
    assert [(r["source"], r["message"]) for r in commands] == [
        ("web 127.0.0.1", "mission asked by web 127.0.0.1: goto armchair")]

    history = page.goto(daemon.url + "history")
    assert history is not None and history.status == 200
    card = page.locator("#flights > li").first
    card.wait_for(timeout=10_000)
    assert "To the armchair" in card.inner_text() and "Delivered and back" in card.inner_text()
    wait_until(lambda: request(daemon.socket_path, {"cmd": "status"})["status"]["state"] == "idle", 20, "idle")
    card.get_by_role("button", name="Draw the plots").click()
    until(page, "document.querySelectorAll('#flights > li:first-child .plots img').length === 6 && "
                "[...document.querySelectorAll('#flights > li:first-child .plots img')]"
                ".every(i => i.complete && i.naturalWidth > 0)", 240, "six plots loaded")
    shot(page, tmp_path, "web-history.png")


def test_land_now_asks_first_then_lands_where_it_is(daemon: Daemon, browser: Any, tmp_path: Path) -> None:
    page = phone(browser)
    page.goto(f"{daemon.url}?token={daemon.token()}")
    words_are(page, "Ready on the dock", 30)
    land = page.get_by_role("button", name="Land now")
    assert land.is_disabled()  # nothing to land while on the dock
    page.get_by_role("button", name="Bring it to the bedside").click()
    words_are(page, "Flying to the bedside", 180)

    def away_from_the_dock() -> bool:
        pos = request(daemon.socket_path, {"cmd": "status"})["status"]["vehicle"]["position_m"]
        return pos is not None and abs(pos[0] - 0.9) + abs(pos[1] - 7.5) > 1.0

    wait_until(away_from_the_dock, 60, "the drone on its way, 1 m from the dock")
    land.click()
    confirm = page.locator("#confirm")
    assert confirm.is_visible() and "Land right where it is now?" in confirm.inner_text()
    shot(page, tmp_path, "web-land-confirm.png")
    assert request(daemon.socket_path, {"cmd": "status"})["status"]["state"] == "outbound"  # asked, not landed
    page.get_by_role("button", name="Yes, land now").click()
    until(page, "document.getElementById('words').textContent.startsWith('Stopped: operator land')", 90,
          "Stopped: operator land")
    assert in_order(steps(page), ["Flying to the bedside", "Landing", "Stopped: operator land"]), steps(page)
    status = request(daemon.socket_path, {"cmd": "status"})["status"]
    assert not status["vehicle"]["armed"] and status["vehicle"]["landed_state"] == "ON_GROUND"
    x, y, _ = status["vehicle"]["position_m"]
    assert abs(x - 0.9) + abs(y - 7.5) > 0.5  # it landed on the way, not back on the dock
