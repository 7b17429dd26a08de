"""The web server's thread: its own asyncio event loop, apart from the mission loop and the setpoint streamer.

:meth:`WebServer.start` binds ``web.listen`` and returns once the socket is listening (or raises
:class:`WebError` with one line); :meth:`WebServer.close` stops the loop and joins the thread. The thread
runs at normal priority; the streamer keeps its SCHED_FIFO priority, and the work per request is small
(a status view, a JSON reply), so the page does not move the setpoint timing (bench/web_jitter.py).
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Callable
from pathlib import Path

from aiohttp import web

from companion.command_gate import GatedHandler
from companion.web.auth import TokenStore
from companion.web.errors import WebError
from companion.web.live import LiveFeed
from companion.web.routes import WebContext, make_app
from mission.roommap import RoomMap

log = logging.getLogger(__name__)

START_TIMEOUT_S = 15.0
__all__ = ["WebError", "WebServer"]


class WebServer:
    def __init__(self, gate: GatedHandler, tokens: TokenStore, host: str, port: int, *,
                 room_map: Callable[[], RoomMap], logs_dir: str | Path):
        self.host = host
        self.port = port
        self.feed = LiveFeed(gate, tokens)
        self.ctx = WebContext(gate, tokens, room_map, Path(logs_dir), self.feed)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: str | None = None
        self._stopped: asyncio.Event | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def start(self) -> None:
        self._thread = threading.Thread(target=self._main, name="web", daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise WebError(f"web.listen {self.host}:{self.port}: the server did not start within "
                           f"{START_TIMEOUT_S:g} s")
        if self._error is not None:
            self._thread.join(timeout=5.0)
            raise WebError(self._error)

    def close(self) -> None:
        loop, stopped = self._loop, self._stopped
        if loop is not None and stopped is not None and not loop.is_closed():
            loop.call_soon_threadsafe(stopped.set)
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    def _main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._serve())
        finally:
            loop.close()

    async def _serve(self) -> None:
        self._stopped = asyncio.Event()
        runner = web.AppRunner(make_app(self.ctx), access_log=None, handle_signals=False,
                               shutdown_timeout=2.0)
        await runner.setup()
        try:
            site = web.TCPSite(runner, self.host, self.port, backlog=64)
            try:
                await site.start()
            except OSError as exc:
                self._error = (f"web.listen {self.host}:{self.port}: cannot listen: "
                               f"{exc.strerror or exc}")
                return
            except Exception as exc:  # e.g. a host name that does not resolve
                self._error = f"web.listen {self.host}:{self.port}: cannot listen: {exc}"
                return
            else:
                self.port = runner.addresses[0][1]  # the real one when asked for port 0
            finally:
                self._ready.set()
            self.feed.start(asyncio.get_running_loop())
            await self._stopped.wait()
            await self.feed.stop()
        finally:
            await runner.cleanup()
