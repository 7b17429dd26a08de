"""Book-keeping shared by every optimiser: evaluation counting, history, callback, result.

Kept tiny on purpose: :meth:`Run.end_iteration` is called once per iteration of every algorithm, so its cost
is part of the per-iteration overhead budget (a few microseconds).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .base import Bounds, CountingObjective, FloatArray, IterationCallback, Objective, OptimResult


class Named:
    """Declares the ``name`` attribute of the :class:`~mission.optim.base.Optimizer` protocol.

    Each optimiser (a frozen dataclass) sets ``name = "..."`` as a plain class attribute (not a field).
    """

    name: str


class Run:
    """One run: the counting objective, the best-so-far history and the callback.

    The same :class:`Run` can be carried through several phases (WCA-HS hands it from HS to WCA) so the
    evaluation count, history and iteration index continue across phases.
    """

    __slots__ = ("bounds", "callback", "f", "history", "stopped")

    def __init__(self, objective: Objective, bounds: Bounds, callback: IterationCallback | None):
        self.f = CountingObjective(objective, bounds)
        self.bounds = bounds
        self.callback = callback
        self.history: list[float] = []
        self.stopped = False

    def end_iteration(self) -> bool:
        """Record the best cost so far; call the callback. True when the run must stop."""
        best = self.f.best_cost
        self.history.append(best)
        if self.callback is not None and self.callback(len(self.history) - 1, best):
            self.stopped = True
        return self.stopped

    def result(self, algorithm: str, extra: dict[str, object] | None = None) -> OptimResult:
        return OptimResult(
            best_x=np.array(self.f.best_x, dtype=float),
            best_cost=float(self.f.best_cost),
            history=list(self.history),
            evaluations=int(self.f.evaluations),
            iterations=len(self.history),
            algorithm=algorithm,
            extra=dict(extra or {}),
        )


def check_initial(initial: FloatArray | None, bounds: Bounds) -> FloatArray | None:
    """Validate the shape of ``initial`` (``(M, D)`` or ``(D,)``); None or empty gives None."""
    if initial is None:
        return None
    arr = np.atleast_2d(np.asarray(initial, dtype=float))
    if arr.size == 0:
        return None
    if arr.ndim != 2 or arr.shape[1] != bounds.dim:
        raise ValueError(f"initial must have shape (M, {bounds.dim}), got {np.shape(initial)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("initial must be finite")
    return arr


def check_positive(**values: int) -> None:
    """Raise ValueError naming the first argument that is not a positive integer."""
    for key, value in values.items():
        if int(value) != value or value < 1:
            raise ValueError(f"{key} must be a positive integer (got {value!r})")


@njit(cache=True, nogil=True)
def merge_best(memory, cost, new, new_cost):  # pragma: no cover - compiled
    """The ``len(memory)`` best rows of ``memory`` (sorted by cost) and ``new`` together, sorted by cost; on
    equal costs old rows come first, then new rows in their order (a stable sort of the two concatenated).
    Compiled: HS and ACO_R call it every iteration."""
    keep = memory.shape[0]
    order = np.argsort(new_cost, kind="mergesort")
    out = np.empty_like(memory)
    out_cost = np.empty(keep)
    i = 0
    j = 0
    for k in range(keep):
        if j >= order.shape[0] or (i < keep and cost[i] <= new_cost[order[j]]):
            out[k] = memory[i]
            out_cost[k] = cost[i]
            i += 1
        else:
            out[k] = new[order[j]]
            out_cost[k] = new_cost[order[j]]
            j += 1
    return out, out_cost
