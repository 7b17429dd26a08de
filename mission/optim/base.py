"""The one interface every optimiser implements.

An optimiser minimises a vectorised objective over a box: ``objective(X)`` takes a population
``X`` of shape ``(P, D)`` and returns costs of shape ``(P,)``. It draws every random number from the
``numpy.random.Generator`` it is given, so a run is reproducible from its seed. Constraint handling is
the objective's business (the path cost makes every feasible path cheaper than every infeasible one).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Objective = Callable[[FloatArray], FloatArray]
# Called once per iteration with (iteration index, best cost so far); returning True stops the run.
IterationCallback = Callable[[int, float], bool | None]


@dataclass(frozen=True)
class Bounds:
    """Box ``lower <= x <= upper`` of the decision space, both of shape ``(D,)``."""

    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        lo = np.asarray(self.lower, dtype=float).reshape(-1)
        hi = np.asarray(self.upper, dtype=float).reshape(-1)
        finite = bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)))
        if lo.shape != hi.shape or not finite or np.any(hi < lo):
            raise ValueError("bounds need finite lower <= upper of equal shape")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    @property
    def dim(self) -> int:
        return int(self.lower.shape[0])

    @property
    def span(self) -> FloatArray:
        return self.upper - self.lower

    def clip(self, x: FloatArray) -> FloatArray:
        return np.clip(x, self.lower, self.upper)

    def uniform(self, rng: np.random.Generator, n: int) -> FloatArray:
        """``n`` points drawn uniformly in the box, shape ``(n, D)``."""
        return self.lower + rng.random((n, self.dim)) * self.span


@dataclass
class OptimResult:
    """Outcome of one run: the best point, its cost, and the best cost after each iteration."""

    best_x: FloatArray
    best_cost: float
    history: list[float]
    evaluations: int
    iterations: int
    algorithm: str
    extra: dict[str, object] = field(default_factory=dict)


class BoundedObjective(Protocol):
    """An objective that can stop early on rows it can prove are above a limit.

    ``bounded(X, limit)`` returns the exact cost of every row whose cost is at most ``limit[row]``; a row
    above its limit may come back as ``inf`` instead. :class:`mission.cost.PathCost` is one.
    """

    def __call__(self, x: FloatArray) -> FloatArray: ...

    def bounded(self, x: FloatArray, limit: FloatArray) -> FloatArray: ...


class CountingObjective:
    """Wraps an objective to count evaluations and remember the best point ever evaluated.

    :meth:`bounded` is for optimisers whose decision about a candidate is only "is it better than this known
    cost?" (a WCA stream against its river, a harmony against the worst of the memory, a DE trial against its
    target): it uses the objective's own ``bounded`` when it has one (see :class:`BoundedObjective`) and a
    full evaluation otherwise. An abandoned row still counts as an evaluation.
    """

    def __init__(self, objective: Objective, bounds: Bounds):
        self._objective = objective
        self._bounded = getattr(objective, "bounded", None)
        self.bounds = bounds
        self.evaluations = 0
        self.best_cost = np.inf
        self.best_x = bounds.lower + 0.5 * bounds.span

    def __call__(self, x: FloatArray) -> FloatArray:
        x = _rows(x)
        return self._count(x, _costs(self._objective(x), x.shape[0]))

    def bounded(self, x: FloatArray, limit: FloatArray) -> FloatArray:
        """Costs of the rows of ``x``, exact where at most ``limit`` (shape ``(P,)``); others may be inf."""
        if self._bounded is None:
            return self(x)
        x = _rows(x)
        return self._count(x, _costs(self._bounded(x, limit), x.shape[0]))

    def _count(self, x: FloatArray, cost: FloatArray) -> FloatArray:
        self.evaluations += x.shape[0]
        i = int(cost.argmin())
        best = float(cost[i])
        if not best > -np.inf:  # NaN (argmin finds the first NaN) or -inf: both count as +inf
            cost = np.where(np.isfinite(cost), cost, np.inf)
            i = int(cost.argmin())
            best = float(cost[i])
        if best < self.best_cost:
            self.best_cost = best
            self.best_x = x[i].copy()
        return cost


def _costs(cost: object, rows: int) -> FloatArray:
    if type(cost) is np.ndarray and cost.dtype == np.float64 and cost.shape == (rows,):
        return cost
    return np.asarray(cost, dtype=float).reshape(rows)


def _rows(x: FloatArray) -> FloatArray:
    if type(x) is np.ndarray and x.ndim == 2 and x.dtype == np.float64:
        return x
    return np.atleast_2d(np.asarray(x, dtype=float))


class Optimizer(Protocol):
    """A population-based minimiser. ``initial`` (``(M, D)``, optional) seeds part of the population."""

    name: str

    def minimize(
        self,
        objective: Objective,
        bounds: Bounds,
        rng: np.random.Generator,
        *,
        initial: FloatArray | None = None,
        callback: IterationCallback | None = None,
    ) -> OptimResult: ...


def initial_population(bounds: Bounds, rng: np.random.Generator, n: int,
                       initial: FloatArray | None = None) -> FloatArray:
    """``n`` points: the rows of ``initial`` first (clipped to the bounds), the rest uniform."""
    pop = bounds.uniform(rng, n)
    if initial is not None and len(initial):
        seeds = bounds.clip(np.atleast_2d(np.asarray(initial, dtype=float)))[:n]
        pop[: len(seeds)] = seeds
    return pop


# Test functions for the conformance tests (each has minimum 0 at the origin).
def sphere(x: FloatArray) -> FloatArray:
    return np.sum(x * x, axis=-1)


def rastrigin(x: FloatArray) -> FloatArray:
    return 10.0 * x.shape[-1] + np.sum(x * x - 10.0 * np.cos(2.0 * np.pi * x), axis=-1)
