"""Fixtures for the MQTT tests: a real Mosquitto broker per test, a listener on it, SITL flights."""

from __future__ import annotations

import fcntl
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from companion.demo import port_free
from tests.companion.e2e import Flight
from tests.helpers.sitl import private_gcs_port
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


def _ports_free(n: int) -> bool:
    return all(port_free(port) for port in (14540 + n, 14580 + n, 18570 + n, private_gcs_port(n)))


@pytest.fixture
def sitl_instance(worker_id: str) -> Iterator[int]:
    """One of ``_INSTANCES`` held for the test (a lock file each; its UDP ports checked free)."""
    index = 0 if worker_id == "master" else int(worker_id.lstrip("gw") or 0)
    order = _INSTANCES[index % len(_INSTANCES):] + _INSTANCES[:index % len(_INSTANCES)]
    deadline = time.monotonic() + 180.0
    while True:
        for n in order:
            fh = open(f"/tmp/companion-tests-sitl-{n}.lock", "w")  # noqa: SIM115 - held for the test
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            if not _ports_free(n):
                fh.close()
                continue
            try:
                yield n
            finally:
                fh.close()
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"no free SITL instance among {_INSTANCES} for 180 s")
        time.sleep(0.5)


@pytest.fixture
def flight_factory(tmp_path: Path, sitl_instance: int) -> Iterator[Callable[..., Flight]]:
    """An e2e Flight (SITL + independent watcher) on one of this suite's instances, always cleaned up."""
    made: list[Flight] = []

    def make(map_path: str | Path, *sitl_args: str, config: dict[str, Any] | None = None) -> Flight:
        f = Flight(tmp_path, sitl_instance, map_path, *sitl_args, config=config)
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()
