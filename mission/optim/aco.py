"""ACO_R, ant colony optimisation for continuous domains (Socha & Dorigo 2008), vectorised.

A solution archive of ``k = population`` solutions sorted by cost; solution of rank ``l`` (0-based) has
weight ``w_l = exp(-l^2 / (2 q^2 k^2)) / (q k sqrt(2 pi))``. Each of the ``ants`` (default: population)
ants picks one archive solution ``l`` with probability ``w_l / sum(w)`` and samples every variable from
``N(s_l, sigma_l)`` with ``sigma_l = xi * sum_e |s_e - s_l| / (k - 1)`` (per variable), clipped to the
box. The ``ants`` new solutions join the archive and the worst ``ants`` are dropped. q = 0.1 (Socha &
Dorigo use 1e-4 for unimodal and larger values for multimodal functions; 0.1 keeps about the best 10 of 50
in play), xi = 0.85. ``ants`` evaluations per iteration, one objective call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._common import Named, Run, check_initial, check_positive, merge_best
from .base import Bounds, FloatArray, IterationCallback, Objective, OptimResult, initial_population


def abs_deviation_sums(archive: FloatArray) -> FloatArray:
    """``out[l, d] = sum_e |archive[e, d] - archive[l, d]|`` for an archive ``(k, D)``, in O(k log k D).

    From the per-variable sorted values ``v`` with prefix sums ``S``: the row at rank ``r`` sums to
    ``v_r (2 r - k + 2) + S[k-1] - 2 S[r]``; values are taken relative to row 0 to limit cancellation.
    """
    k = archive.shape[0]
    rel = archive - archive[0]
    order = np.argsort(rel, axis=0, kind="stable")
    srt = np.take_along_axis(rel, order, axis=0)
    csum = np.cumsum(srt, axis=0)
    ranks = np.arange(k, dtype=float)[:, None]
    by_rank = srt * (2.0 * ranks - k + 2.0) + csum[-1] - 2.0 * csum  # (k, D), by sorted position
    out = np.empty_like(by_rank)
    np.put_along_axis(out, order, by_rank, axis=0)
    return np.maximum(out, 0.0)


@dataclass(frozen=True)
class ACOR(Named):
    name = "aco"
    population: int = 50
    iterations: int = 1100
    q: float = 0.1
    xi: float = 0.85
    ants: int | None = None

    def __post_init__(self) -> None:
        check_positive(population=self.population, iterations=self.iterations)
        if self.ants is not None:
            check_positive(ants=self.ants)
        if self.population < 2 or not (self.q > 0 and self.xi > 0):
            raise ValueError("ACO_R needs an archive of at least 2 and q, xi > 0")

    def minimize(self, objective: Objective, bounds: Bounds, rng: np.random.Generator, *,
                 initial: FloatArray | None = None,
                 callback: IterationCallback | None = None) -> OptimResult:
        run = Run(objective, bounds, callback)
        fobj, lb, ub = run.f, bounds.lower, bounds.upper
        k, dim = self.population, bounds.dim
        m = self.ants or k
        rank = np.arange(k)
        qk = self.q * k
        w = np.exp(-(rank**2) / (2.0 * qk * qk)) / (qk * math.sqrt(2.0 * math.pi))
        cum = np.cumsum(w / w.sum())
        cum[-1] = 1.0
        archive = initial_population(bounds, rng, k, check_initial(initial, bounds))
        cost = fobj(archive)
        order = np.argsort(cost, kind="stable")
        archive, cost = archive[order], cost[order]
        for _ in range(self.iterations):
            pick = np.searchsorted(cum, rng.random(m), side="right")
            sigma = abs_deviation_sums(archive)[pick] * (self.xi / (k - 1))
            new = archive[pick] + sigma * rng.standard_normal((m, dim))
            np.minimum(new, ub, out=new)
            np.maximum(new, lb, out=new)
            archive, cost = merge_best(archive, cost, new, fobj(new))
            if run.end_iteration():
                break
        return run.result(self.name)
