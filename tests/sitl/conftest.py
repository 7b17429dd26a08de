"""Fixtures of the SITL tests: ``sitl`` starts SITL subprocesses and always stops them.

Instances used here (each test its own, so ``pytest -n 2`` never shares one), all in 0..19 and never 10
(14550, PX4's shared ground-station port, is instance 10's API port), and 60: 0..3 four side by side,
4 MAVProxy, 5 faults, 6, 12, 13 pymavlink flights, 7, 8, 11, 14 CLI, 9 signing, 15, 16 MAVSDK, 17 and 60
energy (test_energy.py; 60 because its peer port 14600 is nobody's), 90..92 sensors (test_sensors_sitl.py).
Each sends its ground-station link to its own 24550+N (``start_sitl``'s --gcs-port); the port arithmetic
that keeps the suites apart (the companion suite uses 25..29, the operator suite 72..79) is in
tests/helpers/sitl.py.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests.helpers.sitl import SitlHandle, start_sitl


@pytest.fixture
def sitl(tmp_path: Path) -> Iterator[Callable[..., SitlHandle]]:
    """``sitl(instance, *args, **kw) -> SitlHandle``; every handle is stopped at teardown."""
    handles: list[SitlHandle] = []

    def start(instance: int, *args: str, **kwargs: object) -> SitlHandle:
        h = start_sitl(tmp_path, instance, *args, **kwargs)  # type: ignore[arg-type]
        handles.append(h)
        return h

    yield start
    for h in handles:
        h.stop()
