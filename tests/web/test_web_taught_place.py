"""A place taught while the page is open becomes its button there, without a reload (real headless Chromium,
the real web server around a stand-in executor)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from companion.map_updates import MapHolder
from companion.status import LinkStatus, VehicleStatus
from mission.safety import NORMAL
from tests.helpers.sitl import DEFAULT_MAP
from tests.web.stand_in import serve
from tests.web.test_web_browser import phone, until, words_are

pytestmark = [pytest.mark.timeout(120)]


def test_a_taught_place_becomes_a_button_on_the_open_page(tmp_path: Path, browser: Any) -> None:
    with serve(tmp_path) as s:
        on_the_dock = {"link": LinkStatus(connected=True), "vehicle": VehicleStatus(landed_state="ON_GROUND")}
        s.inner.set_status(places=tuple(s.room_map.places), **on_the_dock)
        page = phone(browser)
        page.goto(f"{s.url}?token={s.token}")
        words_are(page, "Ready on the dock", 20)
        before = page.locator("#places button").count()
        assert before > 0 and page.get_by_role("button", name="Bring it to the reading spot").count() == 0
        markers = page.locator("#map circle.place").count()
        # `companion teach reading-spot` puts the place into the map flown (MapHolder.set_place); the
        # executor's status then lists it
        holder = MapHolder(s.room_map, str(DEFAULT_MAP), NORMAL)
        s.room_map = holder.set_place("reading-spot", (4.5, 6.5, 1.0))
        s.inner.set_status(places=tuple(s.room_map.places))
        until(page, "document.querySelectorAll('#places button').length === " + str(before + 1), 20,
              "the taught place's button")
        spot = page.get_by_role("button", name="Bring it to the reading spot")
        assert spot.is_visible()
        assert page.locator("#map circle.place").count() == markers + 1  # at rest: the top view shows it too
        spot.click()
        until(page, "document.getElementById('reply').textContent.length > 0", 10, "the command's reply")
        assert [c.place for c in s.inner.submitted if hasattr(c, "place")] == ["reading-spot"]
