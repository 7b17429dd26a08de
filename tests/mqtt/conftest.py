"""Fixtures for the MQTT tests: a real Mosquitto broker per test and a listener on it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.mqtt.broker import Broker, Listener, start_broker


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[Broker]:
    with start_broker(tmp_path / "broker") as b:
        yield b


@pytest.fixture
def listener(broker: Broker) -> Iterator[Listener]:
    got = Listener(broker.port).start()
    try:
        yield got
    finally:
        got.close()
