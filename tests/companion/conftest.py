"""Fixtures for the companion tests: a small room, a fast config, a fake flight controller on a pipe."""

from __future__ import annotations

import fcntl
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import pytest

from companion.config import Config, parse_config
from companion.demo import port_free
from tests.helpers.sitl import private_gcs_port

SMALL_ROOM = textwrap.dedent("""
    name: small
    room: {size: [6.0, 4.0, 2.5]}
    places: {dock: [1.0, 2.0, 1.0], shelf: [4.5, 2.0, 1.0], near: [2.5, 2.0, 1.0]}
    obstacles:
      - {shape: cylinder, center: [3.0, 0.5], radius: 0.3, height: 2.0}
""")


@pytest.fixture
def small_map(tmp_path: Path) -> Path:
    p = tmp_path / "small.yaml"
    p.write_text(SMALL_ROOM)
    return p


@pytest.fixture
def fast_config(tmp_path: Path) -> Config:
    """A config that keeps fake-FC flights to a few seconds."""
    return parse_config({
        "link": {"connect_timeout_s": 5, "heartbeat_timeout_s": 1.5},
        "mission": {"hover_s": 0.5, "armable_deadline_s": 5, "arm_deadline_s": 5, "land_deadline_s": 15,
                    "settle_deadline_s": 3, "takeoff_speed_m_s": 1.0, "land_speed_m_s": 1.0},
        "safety": {"telemetry_timeout_s": 0.5},
        "control": {"socket": str(tmp_path / "control.sock")},
        "logs": {"dir": str(tmp_path / "logs")},
    }, "test")


def with_(cfg: Config, section: str, **values: object) -> Config:
    return replace(cfg, **{section: replace(getattr(cfg, section), **values)})


# SITL instances for these tests: 25..29. Instance N binds 14580+N and 18570+N, its companion listens on
# 14540+N and the e2e watcher on 24550+N (start_sitl's --gcs-port; PX4 SITL itself sends every instance's
# ground-station link to 14550). The arithmetic in tests/helpers/sitl.py: an API stream 14540+N lands on
# instance N-40's API bind, so no two instances 40 apart may run at once; the SITL tests use 0..19 and
# the operator tests 72..79 (once 52..59: instance 56's ground-station stream, then sent to 14550+N, went
# into 14606, where the SITL of instance 26 listens for its companion). Each xdist worker runs its tests
# serially and takes one of these.
_INSTANCES = (25, 26, 27, 28, 29)


def _ports_free(n: int) -> bool:
    return all(port_free(port) for port in (14540 + n, 14580 + n, 18570 + n, private_gcs_port(n)))


@pytest.fixture
def sitl_instance(worker_id: str):  # type: ignore[no-untyped-def]
    """A SITL instance of ``_INSTANCES`` held for the test: a lock file per instance (several runs of this suite
    may share the machine) and its UDP ports checked free."""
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
def flight_factory(tmp_path: Path, sitl_instance: int):  # type: ignore[no-untyped-def]
    """Build an e2e Flight (SITL + watcher + companion) that is always cleaned up."""
    from tests.companion.e2e import Flight

    made: list[Flight] = []

    def make(map_path, *sitl_args, config=None, clock="wall"):  # type: ignore[no-untyped-def]
        f = Flight(tmp_path, sitl_instance, map_path, *sitl_args, config=config, clock=clock)
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()
