"""The page's HTTP and WebSocket routes, behind the household token (docs/web.md lists them).

Every request passes :func:`auth_middleware` first: ``Authorization: Bearer TOKEN``, or the HttpOnly,
SameSite=Strict cookie, or ``?token=TOKEN`` on a page load (``/`` or ``/history``), which sets that cookie
and redirects to the same page without the token in its address. Anything else gets a bare 401. Commands
(``POST /api/command``, a JSON object of the control protocol) go through the same
:func:`companion.commands.parse_request` and the same :class:`~companion.command_gate.GatedHandler` as the
control socket; the gate's verdict becomes the HTTP status.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import sys
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

from aiohttp import web

from companion.command_gate import GatedHandler, Verdict
from companion.commands import Abort, Goto, Hold, Land, MapUpdate, RequestError, parse_request
from companion.mission_state import AT_REST
from companion.web import flights
from companion.web.auth import TokenStore
from companion.web.live import LiveFeed, status_message
from companion.web.mapjson import map_json
from mission.roommap import RoomMap

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).parent / "static"
COOKIE = "companion_token"
COOKIE_MAX_AGE_S = 365 * 24 * 3600
PAGES = {"/": "index.html", "/history": "history.html"}
MAX_BODY_BYTES = 4096
MAX_WS_MESSAGE_BYTES = 1024
REPORT_TIMEOUT_S = 300.0
HTTP_STATUS = {Verdict.ACCEPTED: 200, Verdict.REFUSED: 409, Verdict.FAILSAFE: 409, Verdict.NOT_ALLOWED: 403,
               Verdict.RATE_LIMITED: 429}
SECURITY_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Content-Security-Policy": "default-src 'self'; img-src 'self'; style-src 'self'; script-src 'self'; "
                               "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
}

Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]


@dataclass
class WebContext:
    gate: GatedHandler
    tokens: TokenStore
    room_map: Callable[[], RoomMap]
    logs_dir: Path
    feed: LiveFeed
    python: str = sys.executable
    reports: set[str] = field(default_factory=set)  # flights whose plots are being drawn


CTX: web.AppKey[WebContext] = web.AppKey("companion", WebContext)


def _unauthorized() -> web.Response:
    return web.Response(status=401, text="401: Unauthorized\n")


def _presented_token(request: web.Request) -> str | None:
    header = request.headers.get("Authorization", "")
    if header[:7].lower() == "bearer ":
        return header[7:].strip()
    return request.cookies.get(COOKIE)


@web.middleware
async def headers_middleware(request: web.Request, handler: Handler) -> web.StreamResponse:
    try:
        response = await handler(request)
    except web.HTTPException as exc:  # 404, 405, ...: the same headers, still raised
        for k, v in SECURITY_HEADERS.items():
            exc.headers.setdefault(k, v)
        raise
    for k, v in SECURITY_HEADERS.items():
        response.headers.setdefault(k, v)
    return response


def _served_over_tls(request: web.Request) -> bool:
    """Whether the browser reached us over TLS: directly, or through the reverse proxy of docs/web.md, which
    says so in ``X-Forwarded-Proto`` (Caddy always; nginx with ``proxy_set_header X-Forwarded-Proto
    $scheme``). Trusting the header is safe here: it only adds ``Secure`` to the cookie, and a client that
    lies about it only keeps its own browser from sending the cookie over plain HTTP."""
    forwarded = request.headers.get("X-Forwarded-Proto", "").split(",")[0].strip().lower()
    return request.secure or forwarded == "https"


@web.middleware
async def auth_middleware(request: web.Request, handler: Handler) -> web.StreamResponse:
    ctx = request.app[CTX]
    query_token = request.query.get("token")
    if query_token is not None:
        if request.method != "GET" or request.path not in PAGES or not ctx.tokens.accepts(query_token):
            return _unauthorized()
        redirect = web.Response(status=303, headers={"Location": request.path})  # the token leaves the address bar
        redirect.set_cookie(COOKIE, query_token, max_age=COOKIE_MAX_AGE_S, path="/", httponly=True,
                            samesite="Strict", secure=_served_over_tls(request))
        return redirect
    token = _presented_token(request)
    if token is None or not ctx.tokens.accepts(token):
        return _unauthorized()
    origin = request.headers.get("Origin")
    if request.method != "GET" or request.path == "/ws":
        if origin is not None and urlsplit(origin).netloc != request.host:
            return web.json_response({"ok": False, "error": "cross-site request refused"}, status=403)
    return await handler(request)


async def page(request: web.Request) -> web.StreamResponse:
    return web.FileResponse(STATIC_DIR / PAGES[request.path])


async def api_status(request: web.Request) -> web.Response:
    return web.json_response({"ok": True, **status_message(request.app[CTX].gate)})


async def api_map(request: web.Request) -> web.Response:
    return web.json_response({"ok": True, "map": map_json(request.app[CTX].room_map())})


async def api_plan(request: web.Request) -> web.Response:
    return web.json_response(request.app[CTX].gate.plan_view())


def _error(status: int, message: str) -> web.Response:
    return web.json_response({"ok": False, "error": message}, status=status)


async def api_command(request: web.Request) -> web.Response:
    ctx = request.app[CTX]
    if request.content_type != "application/json":
        return _error(415, "a command is a JSON object (Content-Type: application/json)")
    if request.content_length is not None and request.content_length > MAX_BODY_BYTES:
        return _error(413, f"a command is at most {MAX_BODY_BYTES} bytes")
    try:
        body = await request.read()
    except web.HTTPRequestEntityTooLarge:
        return _error(413, f"a command is at most {MAX_BODY_BYTES} bytes")
    try:
        obj = json.loads(body)
    except (ValueError, UnicodeDecodeError) as exc:
        return _error(400, f"not JSON: {exc}".splitlines()[0])
    try:
        req = parse_request(obj)
    except RequestError as exc:
        return _error(400, str(exc))
    if not isinstance(req, Goto | Hold | Land | Abort | MapUpdate):
        return _error(400, "status, plan and subscribe are GET /api/status, GET /api/plan and /ws")
    reply, verdict = ctx.gate.with_source(f"web {request.remote}").decide(req)
    return web.json_response(reply.to_dict(), status=HTTP_STATUS[verdict])


async def api_flights(request: web.Request) -> web.Response:
    ctx = request.app[CTX]
    entries = await asyncio.get_running_loop().run_in_executor(None, flights.list_flights, ctx.logs_dir)
    return web.json_response({"ok": True, "flights": [e.to_dict() for e in entries],
                              "drawing": sorted(ctx.reports)})


async def api_plot(request: web.Request) -> web.StreamResponse:
    ctx = request.app[CTX]
    path = flights.plot_path(ctx.logs_dir, request.match_info["name"], request.match_info["plot"])
    if path is None:
        return _error(404, "no such plot")
    return web.FileResponse(path, headers={"Content-Type": "image/png"})


async def api_draw_plots(request: web.Request) -> web.Response:
    """Run ``companion report`` on one flight in a child process (at low priority), refused while flying."""
    ctx = request.app[CTX]
    name = request.match_info["name"]
    folder = flights.find_flight(ctx.logs_dir, name)
    if folder is None:
        return _error(404, "no such flight")
    if ctx.gate.status().state not in {s.value for s in AT_REST}:
        return _error(409, "plots are drawn when the drone is not flying")
    if name in ctx.reports:
        return web.json_response({"ok": True, "drawing": True}, status=202)
    ctx.reports.add(name)
    asyncio.get_running_loop().create_task(_draw(ctx, name, folder))
    return web.json_response({"ok": True, "drawing": True}, status=202)


async def _draw(ctx: WebContext, name: str, folder: Path) -> None:
    try:
        proc = await asyncio.create_subprocess_exec(
            "nice", "-n", "10", ctx.python, "-m", "companion", "report", str(folder),
            stdin=asyncio.subprocess.DEVNULL, stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.PIPE,
            env={**os.environ, "MPLBACKEND": "Agg"})
        try:
            _, err = await asyncio.wait_for(proc.communicate(), REPORT_TIMEOUT_S)
        except TimeoutError:
            proc.kill()
            await proc.wait()
            err = b"timed out"
        if proc.returncode != 0:
            log.warning("web: companion report %s failed: %s", folder, err.decode(errors="replace").strip())
    except OSError as exc:
        log.warning("web: cannot run companion report for %s: %s", folder, exc)
    finally:
        ctx.reports.discard(name)


async def live(request: web.Request) -> web.StreamResponse:
    ctx = request.app[CTX]
    ws = web.WebSocketResponse(heartbeat=20.0, max_msg_size=MAX_WS_MESSAGE_BYTES)
    await ws.prepare(request)
    token = _presented_token(request)
    assert token is not None  # auth_middleware let it in
    await ctx.feed.add(ws, token)
    try:
        async for _msg in ws:  # the page sends nothing; commands are POST /api/command
            pass
    finally:
        ctx.feed.remove(ws)
    return ws


def make_app(ctx: WebContext) -> web.Application:
    app = web.Application(middlewares=[headers_middleware, auth_middleware], client_max_size=MAX_BODY_BYTES)
    app[CTX] = ctx
    app.router.add_get("/", page)
    app.router.add_get("/history", page)
    app.router.add_static("/static/", STATIC_DIR, follow_symlinks=False)
    app.router.add_get("/api/status", api_status)
    app.router.add_get("/api/map", api_map)
    app.router.add_get("/api/plan", api_plan)
    app.router.add_post("/api/command", api_command)
    app.router.add_get("/api/flights", api_flights)
    app.router.add_get("/api/flights/{name}/plots/{plot}", api_plot)
    app.router.add_post("/api/flights/{name}/plots", api_draw_plots)
    app.router.add_get("/ws", live)
    return app

