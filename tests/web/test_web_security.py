"""Attacks on the page of a real daemon flying the SITL: wrong or missing tokens, a command replayed after
rotation, malformed and oversized requests, floods. All refused, nothing flown, the mission in progress
goes on to its end. Real HTTP clients (aiohttp) over 127.0.0.1."""

from __future__ import annotations

import asyncio
import json
from collections import Counter
from typing import Any

import aiohttp
import pytest

from companion.control import request
from tests.companion.e2e import wait_until
from tests.web.conftest import DAEMON_CONFIG, Daemon

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(400)]

GOTO = {"cmd": "goto", "place": "kitchen"}  # the farthest place: the attacks happen while it flies


@pytest.fixture
def daemon_config() -> dict[str, Any]:
    return {**DAEMON_CONFIG, "mission": {"hover_s": 20.0}}


@pytest.fixture
def daemon_speedup() -> float:
    """The attacks, a token rotation and a flood take wall seconds (15 s on a loaded machine); the mission
    must still be in the air after them: 2x, so outbound, hover and return last 28 s of wall time or more
    (at 10x a loaded CI run saw the mission end before the flood did)."""
    return 2.0


async def attack(url: str, token: str) -> Counter[int]:
    """A burst of hostile requests, all at once; the HTTP statuses they got."""
    big = json.dumps({"cmd": "goto", "place": "armchair", "pad": "x" * 50_000}).encode()
    async with aiohttp.ClientSession() as session:
        async def one(method: str, path: str, headers: dict[str, str], **kw: Any) -> int:
            async with session.request(method, url + path, headers=headers, allow_redirects=False, **kw) as r:
                await r.read()
                return r.status

        bearer = {"Authorization": f"Bearer {token}"}
        jobs = []
        for i in range(60):
            jobs.append(one("POST", "api/command", {}, json=GOTO))  # no token
            jobs.append(one("POST", "api/command", {"Authorization": f"Bearer wrong{i}"}, json=GOTO))
            jobs.append(one("POST", "api/command", {"Cookie": f"companion_token=x{i}"}, json={"cmd": "land"}))
            jobs.append(one("GET", f"?token=guess{i}", {}))
        for _ in range(10):
            jobs.append(one("POST", "api/command", {**bearer, "Content-Type": "application/json"}, data=b"{nope"))
            jobs.append(one("POST", "api/command", {**bearer, "Content-Type": "application/json"}, data=big))
            jobs.append(one("POST", "api/command", {**bearer, "Origin": "http://evil.example"}, json={"cmd": "land"}))
            jobs.append(one("POST", "api/command", bearer, data=b'{"cmd": "land"}'))  # not JSON content type
            jobs.append(one("POST", f"api/command?token={token}", {}, json={"cmd": "land"}))  # query: pages only
        return Counter(await asyncio.gather(*jobs))


async def post(url: str, token: str, obj: Any) -> tuple[int, Any]:
    async with aiohttp.ClientSession(headers={"Authorization": f"Bearer {token}"}) as session, \
            session.post(url + "api/command", json=obj) as r:
        body = await r.read()
        return r.status, json.loads(body) if r.content_type == "application/json" else body


async def flood_valid(url: str, token: str, n: int) -> Counter[int]:
    """A flood with the right token of a command the executor refuses anyway (an unknown place)."""
    async with aiohttp.ClientSession(headers={"Authorization": f"Bearer {token}"}) as session:
        async def one() -> int:
            async with session.post(url + "api/command", json={"cmd": "goto", "place": "garage"}) as r:
                await r.read()
                return r.status
        return Counter(await asyncio.gather(*(one() for _ in range(n))))


def state(d: Daemon) -> str:
    return request(d.socket_path, {"cmd": "status"})["status"]["state"]  # type: ignore[no-any-return]


def test_attacks_are_refused_nothing_flies_and_the_mission_in_progress_completes(daemon: Daemon) -> None:
    old = daemon.token()
    wait_until(lambda: request(daemon.socket_path, {"cmd": "status"})["status"]["link"]["connected"], 30, "link")
    idle = asyncio.run(attack(daemon.url, old))
    assert set(idle) <= {401, 400, 403, 413, 415}, idle
    assert idle[401] == 250 and idle[400] == 10 and idle[413] == 10 and idle[403] == 10 and idle[415] == 10
    assert state(daemon) == "idle" and not daemon.logs.exists()  # no mission was even started

    assert asyncio.run(post(daemon.url, old, GOTO)) == (200, {"ok": True})
    wait_until(lambda: state(daemon) == "outbound", 180, "the mission outbound")
    rotated = daemon.companion("token", "--rotate")
    assert rotated.returncode == 0, rotated.stderr
    new = rotated.stdout.strip()
    assert new != old and daemon.token() == new
    assert asyncio.run(post(daemon.url, old, {"cmd": "land"})) == (401, b"401: Unauthorized\n")  # the replay
    flying = asyncio.run(attack(daemon.url, old))  # now even the "valid" token of the attack is the old one
    assert set(flying) == {401}, flying
    valid = asyncio.run(flood_valid(daemon.url, new, 100))
    assert set(valid) == {409, 429} and valid[409] <= 10, valid  # refused by the executor, then by the bucket
    assert state(daemon) not in ("idle", "landing", "aborted", "failed")

    wait_until(lambda: state(daemon) == "idle", 180, "the mission's end")
    (folder,) = list(daemon.logs.iterdir())  # one mission flew: the one asked for
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["result"] == "completed" and summary["place"] == "kitchen", summary
    records = [json.loads(line) for line in (folder / "events.jsonl").open()]
    gated = [r for r in records if r["kind"] == "command" and r.get("source")]
    assert gated[0]["message"] == "mission asked by web 127.0.0.1: goto kitchen"
    assert not any(r.get("ok") for r in gated), gated  # nothing else got through
    web_refusals = [r for r in gated[1:] if r["source"].startswith("web")]
    assert len(web_refusals) == 100 and {r["verdict"] for r in web_refusals} == {"refused", "rate_limited"}
