"""Harmony Search (Geem, Kim, Loganathan 2001), vectorised.

A harmony memory (HM) of ``population`` (= HMS) harmonies. A new harmony takes, for each variable
independently, with probability HMCR (0.9) the value of that variable in a random harmony of the memory,
then with probability PAR (0.3) shifts it by ``bw * U(-1, 1)``; otherwise (probability 1 - HMCR) it draws
the variable uniformly in the box. The bandwidth ``bw`` starts at ``bw_start`` (5 %) of each variable's
range and decays exponentially to ``bw_end`` (0.01 %) over the run (Mahdavi et al. 2007's damping).

What "one HS iteration" means here (the project's reading): **one iteration improvises a
batch of HMS new harmonies** (mealpy's OriginalHS reading: pop_size harmonies per epoch), evaluated in one
objective call; memory and batch are merged and the best HMS are kept, which generalises Geem's "the new
harmony replaces the worst if better" (exactly Geem's rule when ``batch = 1``). So the seed's "population
50, 100 HS iterations" is 50 + 100 x 50 = 5,050 evaluations, matching its nominal 50 x (100 + 1000) budget
of WCA-HS. Geem's one harmony per iteration is ``HS(batch=1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._common import Named, Run, check_initial, check_positive, merge_best
from ._hs_steps import improvise
from .base import Bounds, FloatArray, IterationCallback, Objective, OptimResult, initial_population


@dataclass(frozen=True)
class HS(Named):
    """Harmony search. ``population`` = HMS; ``batch`` new harmonies per iteration (None: HMS)."""

    name = "hs"
    population: int = 50
    iterations: int = 1100
    hmcr: float = 0.9
    par: float = 0.3
    bw_start: float = 0.05
    bw_end: float = 1e-4
    batch: int | None = None

    def __post_init__(self) -> None:
        check_positive(population=self.population, iterations=self.iterations)
        if self.batch is not None:
            check_positive(batch=self.batch)
        if not (0 <= self.hmcr <= 1 and 0 <= self.par <= 1 and 0 < self.bw_end <= self.bw_start):
            raise ValueError("HS needs 0 <= hmcr, par <= 1 and 0 < bw_end <= bw_start")

    def minimize(self, objective: Objective, bounds: Bounds, rng: np.random.Generator, *,
                 initial: FloatArray | None = None,
                 callback: IterationCallback | None = None) -> OptimResult:
        run = Run(objective, bounds, callback)
        memory = initial_population(bounds, rng, self.population, check_initial(initial, bounds))
        cost = run.f(memory)
        self.search(run, rng, memory, cost)
        return run.result(self.name)

    def search(self, run: Run, rng: np.random.Generator, memory: FloatArray,
               cost: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Run ``self.iterations`` HS iterations from an evaluated memory; return the final memory sorted
        by cost (``(HMS, D)``, ``(HMS,)``). Appends to ``run.history``."""
        f, bounds = run.f, run.bounds
        lb, ub, span = bounds.lower, bounds.upper, bounds.span
        hms, dim = memory.shape[0], bounds.dim
        batch = self.batch or hms
        p_pitch = self.hmcr * self.par
        steps = max(self.iterations - 1, 1)
        ratio = self.bw_end / self.bw_start
        order = np.argsort(cost, kind="stable")
        memory, cost = memory[order], cost[order]
        limit = np.empty(batch)
        new = np.empty((batch, dim))
        no_fresh = np.empty((0, 0))
        for t in range(self.iterations):
            bw = (self.bw_start * ratio ** (t / steps)) * span
            u = rng.random((batch, dim))  # u < HMCR: memory consideration; u < HMCR * PAR: also pitch
            pick = rng.integers(hms, size=(batch, dim))
            fresh = rng.random((batch, dim)) if (u >= self.hmcr).any() else no_fresh
            improvise(memory, pick, u, fresh, rng.random((batch, dim)), self.hmcr, p_pitch, bw, lb, ub, span, new)
            # a harmony no better than the worst of the memory never enters it: evaluate it against that
            limit.fill(cost[-1])
            memory, cost = merge_best(memory, cost, new, f.bounded(new, limit))
            if run.end_iteration():
                break
        return memory, cost
