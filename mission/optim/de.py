"""Differential evolution, DE/rand/1/bin (Storn & Price 1997), vectorised over the population.

Per generation: for every target ``x_i`` three distinct other members ``r1, r2, r3`` give the mutant
``v = x_r1 + F (x_r2 - x_r3)`` (F 0.5); binomial crossover with CR 0.9 and one forced dimension gives the
trial, clipped to the box; the trial replaces its target when not worse. ``population`` evaluations per
generation, one objective call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._common import Named, Run, check_initial, check_positive
from .base import Bounds, FloatArray, IterationCallback, Objective, OptimResult, initial_population


@dataclass(frozen=True)
class DE(Named):
    name = "de"
    population: int = 50
    iterations: int = 1100
    f: float = 0.5
    cr: float = 0.9

    def __post_init__(self) -> None:
        check_positive(population=self.population, iterations=self.iterations)
        if self.population < 4:
            raise ValueError("DE/rand/1 needs population >= 4")
        if not (self.f > 0 and 0 <= self.cr <= 1):
            raise ValueError("DE needs F > 0 and 0 <= CR <= 1")

    def minimize(self, objective: Objective, bounds: Bounds, rng: np.random.Generator, *,
                 initial: FloatArray | None = None,
                 callback: IterationCallback | None = None) -> OptimResult:
        run = Run(objective, bounds, callback)
        fobj, lb, ub = run.f, bounds.lower, bounds.upper
        n, dim = self.population, bounds.dim
        pop = initial_population(bounds, rng, n, check_initial(initial, bounds))
        cost = fobj(pop)
        rows = np.arange(n)
        eye = np.eye(n, dtype=bool)
        for _ in range(self.iterations):
            keys = rng.random((n, n))
            keys[eye] = 2.0  # never pick the target itself
            r = np.argsort(keys, axis=1)[:, :3]  # three distinct random others, random order
            mutant = pop[r[:, 0]] + self.f * (pop[r[:, 1]] - pop[r[:, 2]])
            cross = rng.random((n, dim)) < self.cr
            cross[rows, rng.integers(dim, size=n)] = True
            trial = np.where(cross, mutant, pop)
            np.minimum(trial, ub, out=trial)
            np.maximum(trial, lb, out=trial)
            tc = fobj.bounded(trial, cost)  # a trial only matters if not worse than its target
            win = tc <= cost
            pop[win] = trial[win]
            cost[win] = tc[win]
            if run.end_iteration():
                break
        return run.result(self.name)
