"""The heap held still in flight: one full collection and a freeze before arming, released after the flight.

CPython's full (generation 2) collection walks every tracked object while holding the GIL. The companion
carries about 140 000 of them once pymavlink's dialects, NumPy, SciPy and the planner are imported, and a
full collection then takes about 80 ms of CPU; on a loaded two-core computer that was 330-440 ms of wall
time (``bench/heap_pauses.py``, docs/benchmarks.md) in which no thread of the companion runs and no
setpoint is sent (PX4 declares offboard loss after ``COM_OF_LOSS_T``, 1 s by default).

:func:`freeze_for_flight` collects once on the ground (where a pause costs nothing) and moves every object
alive then into the permanent generation (:func:`gc.freeze`), so the collections in flight walk only what
the flight itself allocates. :func:`release_after_flight` hands them back to the collector once the vehicle
is on the ground, so a daemon that flies mission after mission never keeps a frozen cycle alive for good.
"""

from __future__ import annotations

import gc


def freeze_for_flight() -> int:
    """Collect, then freeze what is alive; returns the number of objects frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def release_after_flight() -> None:
    """Back to the collector: everything frozen by :func:`freeze_for_flight`."""
    gc.unfreeze()
