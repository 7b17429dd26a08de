"""The household token: a random secret in a file of mode 0600, compared in constant time.

``companion token`` prints it (creating the file the first time), ``companion token --rotate`` replaces it.
The running daemon notices a replaced file at the next request (:class:`TokenStore` re-reads it when its
inode, size or modification time changed), so a rotated token locks out the old one at once.
"""

from __future__ import annotations

import hmac
import os
import secrets
import stat
import threading
from pathlib import Path

TOKEN_BYTES = 32  # 256 bits, written as 43 URL-safe characters
MAX_TOKEN_CHARS = 256


class TokenError(Exception):
    """The token file cannot be read, written or is not a token; ``str`` is one line naming the file."""


def _check_text(path: Path, text: str) -> str:
    token = text.strip()
    if not token or len(token) > MAX_TOKEN_CHARS or not token.isascii() or any(c.isspace() for c in token):
        raise TokenError(f"{path}: not a token (one line of at most {MAX_TOKEN_CHARS} printable characters)")
    return token


def read_token(path: str | Path) -> str:
    """The token in ``path``; :class:`TokenError` if the file is missing, unreadable or readable by others."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        if stat.S_IMODE(mode) & 0o077:
            raise TokenError(f"{path}: readable by others (mode {stat.S_IMODE(mode):04o}); "
                             f"run `chmod 600 {path}` or `companion token --rotate`")
        text = path.read_text(encoding="ascii")
    except FileNotFoundError:
        raise TokenError(f"{path}: no token yet (run `companion token` to create one)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TokenError(f"{path}: cannot read the token: {getattr(exc, 'strerror', None) or exc}") from None
    return _check_text(path, text)


def write_new_token(path: str | Path) -> str:
    """A fresh random token written to ``path`` (mode 0600, replaced atomically); returns it."""
    path = Path(path)
    token = secrets.token_urlsafe(TOKEN_BYTES)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(token + "\n")
        os.chmod(tmp, 0o600)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise TokenError(f"{path}: cannot write the token: {exc.strerror or exc}") from None
    return token


def ensure_token(path: str | Path) -> str:
    """The token in ``path``, created first if there is no file."""
    if not Path(path).exists():
        return write_new_token(path)
    return read_token(path)


def same_token(expected: str, presented: str | None) -> bool:
    """Constant-time comparison (:func:`hmac.compare_digest`); None or a non-ASCII string never matches."""
    if presented is None or not presented.isascii():
        return False
    return hmac.compare_digest(expected.encode("ascii"), presented.encode("ascii"))


class TokenStore:
    """The current token of a file, re-read when the file was replaced (rotation) or changed."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._key: tuple[int, int, int] | None = None
        self._token = read_token(self.path)  # a missing or bad file fails at start-up, with its one line
        self._key = self._stat_key()

    def _stat_key(self) -> tuple[int, int, int] | None:
        try:
            st = self.path.stat()
        except OSError:
            return None
        return (st.st_ino, st.st_size, st.st_mtime_ns)

    def current(self) -> str | None:
        """The token now, or None (every request refused) while the file is missing or bad."""
        key = self._stat_key()
        with self._lock:
            if key is None:
                return None
            if key != self._key:
                try:
                    self._token = read_token(self.path)
                except TokenError:
                    return None
                self._key = key
            return self._token

    def accepts(self, presented: str | None) -> bool:
        token = self.current()
        return token is not None and same_token(token, presented)
