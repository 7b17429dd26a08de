"""Fixtures for the MQTT tests: a real Mosquitto broker per test, a listener on it, SITL flights."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.companion.e2e import Flight
from tests.helpers.sitl import held_instance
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


# SITL instances for the MQTT end-to-end tests: 85..89 (tests/helpers/sitl.py has the port arithmetic: their API
# streams 14625..14629 would reach instances 45..49, which nobody uses, and nothing runs 40 above them).
_INSTANCES = (85, 86, 87, 88, 89)


@pytest.fixture
def sitl_instance(worker_id: str) -> Iterator[int]:
    """One of ``_INSTANCES`` held for the test (tests.helpers.sitl.held_instance)."""
    with held_instance(_INSTANCES, worker_id) as n:
        yield n


@pytest.fixture
def flight_factory(tmp_path: Path, sitl_instance: int) -> Iterator[Callable[..., Flight]]:
    """An e2e Flight (SITL + independent watcher) on one of this suite's instances, always cleaned up."""
    made: list[Flight] = []

    def make(map_path: str | Path, *sitl_args: str, config: dict[str, Any] | None = None) -> Flight:
        # in real time: the bridge publishes what changed every 0.5 s of wall time (a household's pace), and
        # at 10x a 1 s hover lasts 0.1 s of it, so the state topic missed it (CI, 17 Dec)
        f = Flight(tmp_path, sitl_instance, map_path, *sitl_args, config=config, clock="wall")
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()
