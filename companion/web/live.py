"""The live feed of the page: one status message to every WebSocket client at about 5 Hz, and at once
after every ``state`` event, plus the event records.

Runs on the web server's event loop. The status is built once per tick for all clients (two phones cost
what one costs). Event records arrive from the mission thread through :meth:`LiveFeed.on_event`, which only
hands them to the loop (``call_soon_threadsafe``) and never blocks the emitter. A client whose token was
rotated away is closed with code 4401; a client that cannot take a message within :data:`SEND_TIMEOUT_S`
is dropped.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from typing import Any

from aiohttp import web

from companion.control import Handler
from companion.status_words import describe
from companion.web.auth import TokenStore

log = logging.getLogger(__name__)

PERIOD_S = 0.2
SEND_TIMEOUT_S = 2.0
MAX_QUEUED_EVENTS = 200
CLOSE_TOKEN_ROTATED = 4401


def status_message(handler: Handler) -> dict[str, Any]:
    """``{"type": "status", "status": MissionStatus as a dict, "words": the state line}``."""
    status = handler.status()
    return {"type": "status", "status": status.to_dict(), "words": describe(status)}


class LiveFeed:
    def __init__(self, handler: Handler, tokens: TokenStore, period_s: float = PERIOD_S):
        self.handler = handler
        self.tokens = tokens
        self.period_s = period_s
        self.clients: dict[web.WebSocketResponse, str] = {}  # client -> the token it connected with
        self._loop: asyncio.AbstractEventLoop | None = None
        self._events: asyncio.Queue[dict[str, Any]] | None = None
        self._wake: asyncio.Event | None = None
        self._task: asyncio.Task[None] | None = None

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        self._events = asyncio.Queue(MAX_QUEUED_EVENTS)
        self._wake = asyncio.Event()
        self._task = loop.create_task(self._run())
        self.handler.events.subscribe(self.on_event)

    async def stop(self) -> None:
        self.handler.events.unsubscribe(self.on_event)
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        for ws in list(self.clients):
            await ws.close(code=1001, message=b"server stopping")
        self.clients.clear()

    def on_event(self, record: dict[str, Any]) -> None:
        """Called in the emitting thread (the mission's): hand the record to the loop and return."""
        loop = self._loop
        if loop is None or not self.clients or loop.is_closed():
            return
        with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
            loop.call_soon_threadsafe(self._queue_event, record)

    def _queue_event(self, record: dict[str, Any]) -> None:
        assert self._events is not None and self._wake is not None
        with contextlib.suppress(asyncio.QueueFull):  # a burst of records loses the oldest news, never blocks
            self._events.put_nowait(record)
        if record.get("kind") == "state":
            self._wake.set()

    async def add(self, ws: web.WebSocketResponse, token: str) -> None:
        self.clients[ws] = token
        await self._send(ws, json.dumps(status_message(self.handler)))

    def remove(self, ws: web.WebSocketResponse) -> None:
        self.clients.pop(ws, None)

    async def _run(self) -> None:
        assert self._events is not None and self._wake is not None
        while True:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), self.period_s)
            self._wake.clear()
            if not self.clients:
                while not self._events.empty():
                    self._events.get_nowait()
                continue
            messages = []
            while not self._events.empty():
                messages.append(json.dumps({"type": "event", **self._events.get_nowait()}))
            try:
                messages.append(json.dumps(status_message(self.handler)))
            except Exception:  # a bug in a view must not end the feed
                log.exception("web: status for the live feed failed")
            for ws, token in list(self.clients.items()):
                if not self.tokens.accepts(token):
                    self.remove(ws)
                    await ws.close(code=CLOSE_TOKEN_ROTATED, message=b"token no longer valid")
                    continue
                for text in messages:
                    if not await self._send(ws, text):
                        break

    async def _send(self, ws: web.WebSocketResponse, text: str) -> bool:
        try:
            await asyncio.wait_for(ws.send_str(text), SEND_TIMEOUT_S)
            return True
        except (TimeoutError, ConnectionError, RuntimeError) as exc:
            log.info("web: live client dropped: %s", exc)
            self.remove(ws)
            with contextlib.suppress(Exception):
                await ws.close()
            return False
