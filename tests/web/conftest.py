"""Fixtures of the web tests: a SITL instance of their own, the real daemon with its page, headless Chromium.

SITL instances 106..109 (tests/helpers/sitl.py has the port arithmetic and every suite's range); the daemon's
page listens on 127.0.0.1:28000+N (outside every SITL range and below the ephemeral ports). Chromium is the
system's (/usr/bin/chromium, Debian's package; `make test` installs it), driven by Playwright for Python,
never a browser that Playwright downloads.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.companion.e2e import wait_until
from tests.helpers.sitl import REPO_ROOT, held_instance, instance_ports_free

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
PHONE = {"width": 390, "height": 844}  # CSS pixels of a common phone
WEB_INSTANCES = (106, 107, 108, 109)
WEB_PORT_BASE = 28000
APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
DAEMON_CONFIG = {"mission": {"hover_s": 1.0}}  # the default planner budget: paths with more room


def _port_free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _free(n: int) -> bool:
    return instance_ports_free(n) and _port_free(WEB_PORT_BASE + n, socket.SOCK_STREAM)


@pytest.fixture
def web_instance(worker_id: str) -> Iterator[int]:
    """One of WEB_INSTANCES with its page's TCP port free too, held for the test."""
    with held_instance(WEB_INSTANCES, worker_id, free=_free) as n:
        yield n


@dataclass
class Daemon:
    """`companion run` with its page, on a SITL of its own."""

    flight: Any  # tests.companion.e2e.Flight (config, SITL, logs)
    proc: subprocess.Popen[bytes]
    port: int
    out_path: Path

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    @property
    def socket_path(self) -> str:
        return str(self.flight.tmp / "control.sock")

    @property
    def token_path(self) -> Path:
        return Path(self.flight.tmp) / "state" / "web-token"

    @property
    def logs(self) -> Path:
        return Path(self.flight.tmp) / "logs"

    def token(self) -> str:
        return self.token_path.read_text().strip()

    def companion(self, *args: str) -> subprocess.CompletedProcess[str]:
        """Run another `companion` command on the daemon's config."""
        return subprocess.run([sys.executable, "-m", "companion", *args, "--config", str(self.flight.config_path)],
                              cwd=REPO_ROOT, env=_env(), capture_output=True, text=True, timeout=60)


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(REPO_ROOT))


@pytest.fixture
def daemon_config() -> dict[str, Any]:
    """Config sections for the daemon (a test module may override this fixture)."""
    return DAEMON_CONFIG


@pytest.fixture
def daemon_speedup() -> float:
    """The SITL's speed-up for the daemon (a test module may override this fixture)."""
    from tests.companion.e2e import SPEEDUP

    return SPEEDUP


@pytest.fixture
def daemon(tmp_path: Path, web_instance: int, daemon_config: dict[str, Any],
           daemon_speedup: float) -> Iterator[Daemon]:
    """SITL + `companion run` serving its page on 127.0.0.1:28000+N; stopped with SIGTERM, must exit 0."""
    from tests.companion.e2e import Flight

    port = WEB_PORT_BASE + web_instance
    config = {**daemon_config, "web": {"listen": f"127.0.0.1:{port}",
                                      "token_file": str(tmp_path / "state" / "web-token")}}
    f = Flight(tmp_path, web_instance, APARTMENT, config=config, speedup=daemon_speedup).start_sitl()
    out_path = tmp_path / "daemon.out"
    rc: int | None = None
    try:
        with open(out_path, "wb") as out:
            # on the SITL's clock (--clock autopilot): a SITL slowed by a loaded machine flies the same mission
            proc = subprocess.Popen(f.daemon_command(), cwd=REPO_ROOT, env=_env(),
                                    stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        d = Daemon(f, proc, port, out_path)
        try:
            wait_until(lambda: proc.poll() is not None or _listening(port), 60, "the web page")
            assert proc.poll() is None, out_path.read_text()
            yield d
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                rc = proc.wait(60)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                rc = proc.wait(5)
    finally:
        f.close()
    assert rc == 0, out_path.read_text()


def _listening(port: int) -> bool:
    with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
        return True
    return False


@pytest.fixture
def browser() -> Iterator[Any]:
    """Headless Chromium of the system (Playwright for Python drives it)."""
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"{CHROMIUM} is missing: `make test` installs Debian's chromium (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()
