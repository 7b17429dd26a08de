"""The daemon's side of the page: start it for ``companion run``, and ``companion token [--rotate]``."""

from __future__ import annotations

import sys
from collections.abc import Callable

from companion.command_gate import HOUSEHOLD_COMMANDS, CommandLog, GatedHandler, TokenBucket
from companion.config import Config, parse_listen
from companion.control import Handler
from companion.web.auth import TokenStore, ensure_token, write_new_token
from companion.web.server import WebServer
from mission.roommap import RoomMap


def start_web(cfg: Config, inner: Handler, room_map: Callable[[], RoomMap], limiter: TokenBucket,
              log: CommandLog) -> WebServer | None:
    """The page for ``cfg.web`` (None when ``web.listen`` is null), wrapped in its own gate.

    Raises :class:`companion.web.auth.TokenError` or :class:`companion.web.server.WebError` (one line)."""
    if cfg.web.listen is None:
        return None
    host, port = parse_listen(cfg.web.listen, f"{cfg.source}: web.listen")
    token_path = cfg.web_token_path()
    ensure_token(token_path)  # the first start creates it; `companion token` prints it
    gate = GatedHandler(inner, "web", limiter, log, allowed=HOUSEHOLD_COMMANDS)
    server = WebServer(gate, TokenStore(token_path), host, port, room_map=room_map, logs_dir=cfg.logs.dir)
    server.start()
    return server


def print_token(cfg: Config, rotate: bool) -> int:
    """``companion token``: the token on stdout (created the first time, replaced with ``rotate``), the page's
    address with it on stderr. Raises TokenError (one line)."""
    path = cfg.web_token_path()
    token = write_new_token(path) if rotate else ensure_token(path)
    print(token)
    if cfg.web.listen is not None:
        host, port = parse_listen(cfg.web.listen)
        print(f"companion token: open http://{host}:{port}/?token={token} (token file {path})", file=sys.stderr)
    return 0
