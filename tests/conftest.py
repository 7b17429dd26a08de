"""Suite-wide set-up: numba's compiled planner kernels are built once, before the workers start.

On a fresh clone the kernels are not in numba's on-disk cache yet (``cache=True``, next to the sources), and
the first plan compiles them: about 37 s of one core. Left to the tests, both xdist workers and every
companion and SITL process started in the first minute compiled them at the same time (a planning test
that takes 1 s warm took 103 s). The controller compiles them here once; everything after loads the cache.
"""

from __future__ import annotations

import pytest


def pytest_configure(config: pytest.Config) -> None:
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it before starting it
        return
    from companion.config import PlannerSettings
    from companion.planning import warm_up
    from mission.roommap import load_map
    from mission.safety import NORMAL
    from tests.helpers.sitl import DEFAULT_MAP

    warm_up(load_map(DEFAULT_MAP), PlannerSettings(), NORMAL)
