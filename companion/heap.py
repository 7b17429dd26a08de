"""The heap held still in flight: one full collection and a freeze before arming, released after the flight.

CPython's full (generation 2) collection walks every tracked object while holding the GIL. The companion
carries about 150 000 of them once pymavlink's dialects, NumPy, SciPy and the planner are imported, and a
full collection then takes about 0.1 s of CPU; on a loaded two-core computer that is 0.5-1 s of wall time in
which no thread of the companion runs: no setpoint is sent and the autopilot declares offboard loss
(``COM_OF_LOSS_T``, 1 s by default). Measured on a SITL flight under load (docs/benchmarks.md).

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
