"""Fixtures of the SITL tests: ``sitl`` starts SITL subprocesses and always stops them.

Instances used here (each test its own, so ``pytest -n 2`` never shares one): 1, 2, 6 pymavlink
flights, 3 MAVSDK, 4 MAVProxy (listens on 14554), 5 faults, 7, 8, 11 CLI, 9 signing, 10 and 60 energy
(test_energy.py; 60 because its peer ports 14600/14610 are nobody's). Instance N sends to
14540+N and 14550+N, so N and N+10 must not both have a listener on the shared port; all but 60 stay in 1..14
(the companion suite uses 25..29, the operator suite 72..79: see tests/companion/conftest.py).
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
