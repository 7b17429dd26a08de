"""Fixtures for the companion tests: a small room, a fast config, a fake flight controller on a pipe."""

from __future__ import annotations

import textwrap
from dataclasses import replace
from pathlib import Path

import pytest

from companion.config import Config, parse_config
from tests.helpers.sitl import held_instance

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


@pytest.fixture
def sitl_instance(worker_id: str):  # type: ignore[no-untyped-def]
    """A SITL instance of ``_INSTANCES`` held for the test (tests.helpers.sitl.held_instance)."""
    with held_instance(_INSTANCES, worker_id) as n:
        yield n


@pytest.fixture
def flight_factory(tmp_path: Path, sitl_instance: int):  # type: ignore[no-untyped-def]
    """Build an e2e Flight (SITL + watcher + companion) that is always cleaned up."""
    from tests.companion.e2e import Flight

    made: list[Flight] = []

    def make(map_path, *sitl_args, config=None, clock="autopilot", speedup=None):  # type: ignore[no-untyped-def]
        f = Flight(tmp_path, sitl_instance, map_path, *sitl_args, config=config, clock=clock, speedup=speedup)
        made.append(f)
        return f

    yield make
    for f in made:
        f.close()
