"""The config's ``mqtt:`` section and the bridge settings read from it: one line per mistake."""

from __future__ import annotations

import pytest

from companion.config import ConfigError, MqttConfig, parse_config
from companion.mqtt.bridge import MqttError, settings_from_config
from companion.mqtt.topics import Topics


def test_off_by_default_and_the_documented_defaults():
    assert parse_config({}).mqtt == MqttConfig(None, 1883, None, None, False, None, "homeassistant",
                                                "assistant_drone")


@pytest.mark.parametrize("mqtt, text", [
    ({"port": 0}, "c.yaml: mqtt.port: must be between 1 and 65535 (got 0)"),
    ({"port": "1883"}, "c.yaml: mqtt.port: must be an integer (got '1883')"),
    ({"tls": "yes"}, "c.yaml: mqtt.tls: must be true or false (got 'yes')"),
    ({"base_topic": "drone/#"}, "c.yaml: mqtt.base_topic: must be a topic without wildcards (+ #) and without "
                                "leading, trailing or double slashes (got 'drone/#')"),
    ({"discovery_prefix": "/ha"}, "c.yaml: mqtt.discovery_prefix: must be a topic without wildcards (+ #) and "
                                  "without leading, trailing or double slashes (got '/ha')"),
    ({"password_file": "/x"}, "c.yaml: mqtt.password_file: needs mqtt.username (got '/x')"),
    ({"hots": "x"}, "c.yaml: mqtt.hots: unknown key (expected one of host, port, username, password_file, tls, "
                    "ca_file, discovery_prefix, base_topic)"),
])
def test_bad_values_are_one_line(mqtt, text):  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError) as err:
        parse_config({"mqtt": mqtt}, "c.yaml")
    assert str(err.value) == text


def test_settings_read_the_password_file(tmp_path):  # type: ignore[no-untyped-def]
    pw = tmp_path / "pw"
    pw.write_text("s3cret\nignored\n")
    cfg = parse_config({"mqtt": {"host": "broker", "username": "drone", "password_file": str(pw),
                                 "ca_file": "/etc/ssl/ca.pem", "base_topic": "home/drone"}}).mqtt
    s = settings_from_config(cfg)
    assert (s.host, s.port, s.username, s.password, s.tls) == ("broker", 1883, "drone", "s3cret", True)
    assert s.topics == Topics("home/drone", "homeassistant")


@pytest.mark.parametrize("content, text", [(None, "cannot read: No such file or directory"),
                                           ("\n", "empty (the password is its first line)")])
def test_a_bad_password_file_is_one_line(tmp_path, content, text):  # type: ignore[no-untyped-def]
    pw = tmp_path / "pw"
    if content is not None:
        pw.write_text(content)
    cfg = parse_config({"mqtt": {"host": "broker", "username": "drone", "password_file": str(pw)}}).mqtt
    with pytest.raises(MqttError) as err:
        settings_from_config(cfg)
    assert str(err.value) == f"{pw}: mqtt.password_file: {text}"
