"""Config: parsed once into frozen dataclasses; every error is one line naming file, key and value."""

from __future__ import annotations

import dataclasses

import pytest

from companion.config import ConfigError, load_config, parse_config
from tests.helpers.sitl import REPO_ROOT


def test_shipped_config_is_valid_and_frozen():
    cfg = load_config(REPO_ROOT / "config" / "companion.yaml")
    assert cfg.link.connect == "udpin:127.0.0.1:14540" and cfg.link.dialect == "auto"
    assert cfg.setpoints.rate_hz == 20 and cfg.safety.profile == "normal"
    assert cfg.setpoints.gil_switch_interval_ms == 0.2  # a 25th of CPython's default 5 ms
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.link.connect = "x"  # type: ignore[misc]


def test_low_light_profile_is_slower_with_a_larger_margin():
    cfg = parse_config({"safety": {"profile": "low-light"}})
    p, n = cfg.safety.safety_profile, parse_config({}).safety.safety_profile
    assert p.clearance_m > n.clearance_m and p.v_max_m_s < n.v_max_m_s


@pytest.mark.parametrize("data, text", [
    ({"setpoints": {"rate_hz": 1}}, "test.yaml: setpoints.rate_hz: must be between 2 and 100 (got 1)"),
    ({"setpoints": {"gil_switch_interval_ms": 20}},
     "test.yaml: setpoints.gil_switch_interval_ms: must be between 0.1 and 10 (got 20)"),
    ({"link": {"connect": 5}}, "test.yaml: link.connect: must be a non-empty string (got 5)"),
    ({"frame": {"origin": [0, 0, float("nan")]}}, "test.yaml: frame.origin: must be a finite number"),
    ({"planner": {"population": True}}, "test.yaml: planner.population: must be an integer (got True)"),
    ({"mission": {"nope": 1}}, "test.yaml: mission.nope: unknown key"),
    ({"safety": {"profile": "dark"}}, "test.yaml: safety.profile: must be one of normal, low-light"),
    ({"mission": {"hover_s": 0}}, "test.yaml: mission.hover_s: must be > 0 (got 0)"),
    ([1, 2], "test.yaml: top level must be a mapping"),
])
def test_errors_name_file_key_and_value(data, text):  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError) as err:
        parse_config(data, "test.yaml")
    assert str(err.value).startswith(text)
    assert "\n" not in str(err.value)


def test_unreadable_and_invalid_yaml(tmp_path):  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("link: {connect: [\n")
    with pytest.raises(ConfigError, match="not valid YAML at line"):
        load_config(bad)


def test_control_socket_default_paths(monkeypatch):  # type: ignore[no-untyped-def]
    cfg = parse_config({})
    monkeypatch.setenv("RUNTIME_DIRECTORY", "/run/companion")
    assert cfg.control_socket_path() == "/run/companion/control.sock"
    monkeypatch.delenv("RUNTIME_DIRECTORY")
    assert cfg.control_socket_path().startswith("/tmp/companion-")
    assert parse_config({"control": {"socket": "/x/y.sock"}}).control_socket_path() == "/x/y.sock"
