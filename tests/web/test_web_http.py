"""The page's HTTP and WebSocket edge around a stand-in executor: the token, the cookie, rotation, bad
requests, floods; real aiohttp clients over 127.0.0.1."""

from __future__ import annotations

import asyncio
import json
import os
import stat
import time
from pathlib import Path
from typing import Any

import aiohttp
import pytest

from companion.commands import Goto, Land
from companion.web.auth import TokenError, TokenStore, read_token, same_token, write_new_token
from companion.web.server import WebError, WebServer
from tests.web.stand_in import Served, serve


def run(coro: Any) -> Any:
    return asyncio.run(coro)


async def fetch(s: Served, method: str, path: str, *, token: str | None = None, cookie: str | None = None,
                follow: bool = False, **kw: Any) -> tuple[int, dict[str, str], bytes]:
    headers = dict(kw.pop("headers", {}))
    if token is not None:
        headers["Authorization"] = f"Bearer {token}"
    if cookie is not None:
        headers["Cookie"] = f"companion_token={cookie}"
    async with aiohttp.ClientSession() as session, session.request(
            method, s.url.rstrip("/") + path, headers=headers, allow_redirects=follow, **kw) as r:
        return r.status, dict(r.headers), await r.read()


def test_token_file_is_0600_and_compared_in_constant_time(tmp_path: Path) -> None:
    path = tmp_path / "d" / "token"
    token = write_new_token(path)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600 and read_token(path) == token and len(token) >= 40
    assert same_token(token, token) and not same_token(token, token[:-1]) and not same_token(token, None)
    assert not same_token(token, "é" * 10)
    os.chmod(path, 0o644)
    with pytest.raises(TokenError, match="readable by others"):
        read_token(path)
    with pytest.raises(TokenError, match="no token yet"):
        TokenStore(tmp_path / "missing")


def test_every_route_refuses_without_the_token_with_a_bare_401(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        for method, path in [("GET", "/"), ("GET", "/history"), ("GET", "/static/app.js"), ("GET", "/api/status"),
                             ("GET", "/api/map"), ("GET", "/api/plan"), ("GET", "/api/flights"), ("GET", "/ws"),
                             ("POST", "/api/command"), ("GET", "/nowhere")]:
            for kw in ({}, {"token": "wrong"}, {"cookie": "wrong"}, {"token": s.token[:-1]},
                       {"headers": {"Authorization": s.token}}):  # no "Bearer": not a credential
                status, headers, body = run(fetch(s, method, path, **kw))  # type: ignore[arg-type]
                assert (status, body) == (401, b"401: Unauthorized\n"), (method, path, kw)
                assert "Set-Cookie" not in headers
        status, _, _ = run(fetch(s, "GET", "/?token=wrong"))
        assert status == 401
        status, _, _ = run(fetch(s, "GET", f"/api/status?token={s.token}"))  # the query token is for pages only
        assert status == 401
        assert s.inner.submitted == []


def test_query_token_sets_an_httponly_strict_cookie_and_leaves_the_address(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        status, headers, _ = run(fetch(s, "GET", f"/?token={s.token}"))
        assert status == 303 and headers["Location"] == "/"
        cookie = headers["Set-Cookie"]
        assert f"companion_token={s.token}" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
        assert "Secure" not in cookie  # plain HTTP on loopback: a Secure cookie would never come back
        _, proxied, _ = run(fetch(s, "GET", f"/?token={s.token}", headers={"X-Forwarded-Proto": "https"}))
        assert "Secure" in proxied["Set-Cookie"]  # behind the TLS proxy of docs/web.md
        status, headers, body = run(fetch(s, "GET", "/", cookie=s.token))
        assert status == 200 and b"Come back" in body and headers["X-Frame-Options"] == "DENY"
        assert "default-src 'self'" in headers["Content-Security-Policy"]
        status, _, body = run(fetch(s, "GET", "/api/map", token=s.token))
        places = [p["name"] for p in json.loads(body)["map"]["places"]]
        assert status == 200 and "armchair" in places and "dock" not in places


def test_commands_through_the_gate_with_http_statuses(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        def post(obj: Any, **kw: Any) -> tuple[int, Any]:
            status, _, body = run(fetch(s, "POST", "/api/command", token=s.token, json=obj, **kw))
            return status, json.loads(body)

        assert post({"cmd": "goto", "place": "armchair"}) == (200, {"ok": True})
        assert post({"cmd": "goto", "place": "garage"}) == (409, {"ok": False, "error": "unknown place 'garage'"})
        assert post({"cmd": "map_update", "obstacles": []})[0] == 403
        assert post({"cmd": "status"})[0] == 400
        assert post({"cmd": "fly_away"}) == (400, {"ok": False, "error": "unknown command 'fly_away'"})
        assert post([1, 2]) == (400, {"ok": False, "error": 'a request is an object with a "cmd" string'})
        assert post({"cmd": "goto", "place": "x" * 100})[0] == 403
        s.inner.set_status(state="holding", failsafe=replace_failsafe("battery_low"))
        status, reply = post({"cmd": "goto", "place": "armchair"})
        assert status == 409 and "failsafe is active" in reply["error"]
        assert post({"cmd": "land"}) == (200, {"ok": True})
        assert s.inner.submitted == [Goto("armchair"), Goto("garage"), Land()]
        sources = {r["source"] for r in s.records if r["kind"] == "command"}
        assert sources == {"web 127.0.0.1"}


def replace_failsafe(reason: str) -> Any:
    from companion.status import FailsafeStatus

    return FailsafeStatus(reason=reason, action="land", detail="battery below the reserve")


def test_malformed_oversized_and_cross_site_requests_are_refused(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        status, _, _ = run(fetch(s, "POST", "/api/command", token=s.token, data=b"not json",
                                 headers={"Content-Type": "application/json"}))
        assert status == 400
        status, _, _ = run(fetch(s, "POST", "/api/command", token=s.token, data=b'{"cmd": "land"}',
                                 headers={"Content-Type": "text/plain"}))  # what a cross-site form can send
        assert status == 415
        big = json.dumps({"cmd": "goto", "place": "armchair", "pad": "x" * 100_000}).encode()
        status, _, _ = run(fetch(s, "POST", "/api/command", token=s.token, data=big,
                                 headers={"Content-Type": "application/json"}))
        assert status == 413
        status, _, _ = run(fetch(s, "POST", "/api/command", token=s.token, json={"cmd": "land"},
                                 headers={"Origin": "http://evil.example"}))
        assert status == 403
        status, _, _ = run(fetch(s, "GET", "/api/flights/..%2F..%2Fetc/plots/battery.png", token=s.token))
        assert status == 404
        assert s.inner.submitted == []


def test_a_rotated_token_is_refused_at_once_and_its_live_feed_closed(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        old = s.token
        command = {"cmd": "goto", "place": "armchair"}
        assert run(fetch(s, "POST", "/api/command", token=old, json=command))[0] == 200

        async def feed_then_rotate() -> tuple[dict[str, Any], int | None]:
            async with aiohttp.ClientSession(headers={"Cookie": f"companion_token={old}"}) as session, \
                    session.ws_connect(s.url + "ws") as ws:
                first = json.loads((await ws.receive(timeout=5)).data)
                new = write_new_token(s.token_path)
                assert new != old
                deadline = time.monotonic() + 5
                while not ws.closed and time.monotonic() < deadline:
                    await ws.receive(timeout=5)
                return first, ws.close_code

        first, code = run(feed_then_rotate())
        assert first["type"] == "status" and first["words"] == "Not connected to the drone"
        assert code == 4401
        status, _, body = run(fetch(s, "POST", "/api/command", token=old, json=command))  # the replay
        assert (status, body) == (401, b"401: Unauthorized\n")
        new = read_token(s.token_path)
        assert run(fetch(s, "GET", "/api/status", token=new))[0] == 200
        assert s.inner.submitted == [Goto("armchair")]


def test_a_flood_of_commands_is_rate_limited_and_nothing_reaches_the_executor_past_the_burst(tmp_path: Path) -> None:
    with serve(tmp_path, burst=3, rate_per_s=0.2) as s:
        async def flood() -> list[int]:
            async with aiohttp.ClientSession(headers={"Authorization": f"Bearer {s.token}"}) as session:
                async def one() -> int:
                    async with session.post(s.url + "api/command", json={"cmd": "hold"}) as r:
                        return r.status
                return list(await asyncio.gather(*(one() for _ in range(200))))

        statuses = run(flood())
        assert statuses.count(200) == 3 and statuses.count(429) == 197
        assert len(s.inner.submitted) == 3
        assert run(fetch(s, "GET", "/api/status", token=s.token))[0] == 200  # queries still answered


def test_the_live_feed_sends_status_and_events(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        async def watch() -> list[dict[str, Any]]:
            got: list[dict[str, Any]] = []
            async with aiohttp.ClientSession(headers={"Authorization": f"Bearer {s.token}"}) as session, \
                    session.ws_connect(s.url + "ws") as ws:
                got.append(json.loads((await ws.receive(timeout=5)).data))
                s.inner.set_status(state="outbound", target="armchair")
                s.inner.events.emit("state", "outbound to armchair", state="outbound")
                deadline = time.monotonic() + 5
                while time.monotonic() < deadline and not any(m.get("kind") == "state" for m in got):
                    got.append(json.loads((await ws.receive(timeout=5)).data))
                got.append(json.loads((await ws.receive(timeout=5)).data))
            return got

        got = run(watch())
        assert any(m["type"] == "event" and m["message"] == "outbound to armchair" for m in got)
        assert got[-1]["type"] == "status" and got[-1]["words"] == "Flying to the armchair"


def test_a_busy_port_is_one_line(tmp_path: Path) -> None:
    with serve(tmp_path) as s:
        other = WebServer(s.server.ctx.gate, s.server.ctx.tokens, "127.0.0.1", s.server.port,
                          room_map=lambda: s.room_map, logs_dir=tmp_path)
        with pytest.raises(WebError, match=rf"web.listen 127.0.0.1:{s.server.port}: cannot listen: "):
            other.start()
