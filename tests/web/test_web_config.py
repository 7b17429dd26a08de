"""The `web:` section of the configuration and `companion token [--rotate]`."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from companion.config import ConfigError, load_config, parse_config
from tests.helpers.sitl import REPO_ROOT


def test_defaults_listen_on_loopback_8080() -> None:
    cfg = parse_config({})
    assert cfg.web.listen == "127.0.0.1:8080" and cfg.web.token_file is None
    assert parse_config({"web": {"listen": None}}).web.listen is None  # off
    assert parse_config({"web": {"listen": "[::1]:9000"}}).web.listen == "[::1]:9000"


@pytest.mark.parametrize(("web", "error"), [
    ({"listen": "8080"}, "cfg.yaml: web.listen: must be HOST:PORT with a port 1..65535 (got '8080')"),
    ({"listen": "127.0.0.1:99999"},
     "cfg.yaml: web.listen: must be HOST:PORT with a port 1..65535 (got '127.0.0.1:99999')"),
    ({"listen": ":8080"}, "cfg.yaml: web.listen: must be HOST:PORT with a port 1..65535 (got ':8080')"),
    ({"listen": 8080}, "cfg.yaml: web.listen: must be a non-empty string (got 8080)"),
    ({"port": 8080}, "cfg.yaml: web.port: unknown key (expected one of listen, token_file)"),
])
def test_bad_web_settings_are_one_line(web: dict[str, object], error: str) -> None:
    with pytest.raises(ConfigError) as exc:
        parse_config({"web": web}, "cfg.yaml")
    assert str(exc.value) == error


def run_token(config: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "companion", "token", "--config", str(config), *args],
                          cwd=REPO_ROOT, env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), capture_output=True,
                          text=True, timeout=60)


def test_token_is_created_once_printed_and_rotated(tmp_path: Path) -> None:
    token_file = tmp_path / "state" / "web-token"
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"web": {"listen": "127.0.0.1:8123", "token_file": str(token_file)}}))
    first = run_token(config)
    assert first.returncode == 0, first.stderr
    token = first.stdout.strip()
    assert token_file.read_text().strip() == token and stat.S_IMODE(token_file.stat().st_mode) == 0o600
    assert f"http://127.0.0.1:8123/?token={token}" in first.stderr
    again = run_token(config)
    assert again.stdout.strip() == token  # printing does not change it
    rotated = run_token(config, "--rotate")
    assert rotated.returncode == 0 and rotated.stdout.strip() not in ("", token)
    assert token_file.read_text().strip() == rotated.stdout.strip()
    assert load_config(config).web_token_path() == str(token_file)


def test_token_errors_are_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("web: {listen: nowhere}\n")
    r = run_token(bad)
    assert r.returncode == 2 and r.stderr.strip() == (
        f"companion token: {bad}: web.listen: must be HOST:PORT with a port 1..65535 (got 'nowhere')")
    token_file = tmp_path / "open-token"
    token_file.write_text("abc\n")
    token_file.chmod(0o644)
    config = tmp_path / "c.yaml"
    config.write_text(yaml.safe_dump({"web": {"token_file": str(token_file)}}))
    r = run_token(config)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "readable by others" in r.stderr
    assert "Traceback" not in r.stderr
