"""Water Cycle Algorithm (Eskandar, Sadollah, Bahreininejad, Hamdi 2012; the seed's Algorithm 1, Eqs. 4-16).

Follows the authors' published WCA.m (Sadollah, revised 2016):

* ``population`` raindrops (Npop 50); the best is the *sea*, the next ``n_sr - 1`` are *rivers* (Nsr 4:
  1 sea + 3 rivers), the remaining ``N_stream = Npop - Nsr`` are *streams*.
* Flow intensity: ``cs = [sea, rivers, best stream]`` costs, ``CN = cs - max(cs)``,
  ``NS = round(|CN / sum(CN)| * N_stream)`` for the sea and each river, repaired so the counts sum to
  ``N_stream`` with none zero (:func:`stream_counts`). The streams, sorted by cost, are handed out in
  that order once, at the start: the best ``NS[0]`` flow to the sea, the next ``NS[1]`` to river 1, ...
* Each iteration:
  stream -> sea ``X += C * rand * (sea - X)`` with ONE scalar ``rand`` per stream; stream -> river
  ``X += C * rand(1, D) * (river - X)``; clip to the bounds; a stream better than its river (or than the
  sea) swaps roles with it, and a river better than the sea swaps with the sea; river -> sea
  ``X += C * rand(1, D) * (sea - X)``, clip, swap. Evaporation and raining: a river with
  ``||river - sea|| < d_max`` or ``rand < 0.1`` has all its streams rained anew uniformly in the box; a
  stream of the sea closer than ``d_max`` to it rains near the sea, ``sea + sqrt(mu) * randn(1, D)``
  (``mu = 0.1``, Eskandar et al. Eq. 15), clipped. ``d_max -= d_max / max_it``.

Vectorisation (the only reading that differs from the loop-by-loop MATLAB code): all streams of the sea
and of every river move together from the positions at the start of the phase and are evaluated in one
objective call; then each group's best stream swaps with its guide if better, then the best river swaps
with the sea if better. Every swap is a permutation of the evaluated points, so the sea is always the best
point evaluated so far (as in WCA.m). The rivers move in a second call. So one iteration costs two
objective calls and ``Npop - 1`` evaluations (46 streams + 3 rivers; the sea does not move, as in WCA.m).
Rained streams are not evaluated where they land: like WCA.m, they are evaluated after their next move.

A constant objective, or costs with ``inf`` in them, gives ``sum(CN) = 0`` or NaN in WCA.m; here the
non-finite costs count as the worst finite one and a zero total splits the streams evenly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ._common import Named, Run, check_initial, check_positive
from ._wca_steps import flow_streams, rain_anew, settle_rivers_and_evaporate, settle_streams, settle_then_flow_rivers
from .base import Bounds, FloatArray, IterationCallback, Objective, OptimResult, initial_population

IntArray = NDArray[np.int64]
# Test hook: called after every iteration with (pop, cost); row 0 is the sea, 1..Nsr-1 the rivers.
Observer = Callable[[FloatArray, FloatArray], None]


def stream_counts(costs: FloatArray, n_stream: int) -> IntArray:
    """Streams per sea/river (WCA.m's NS), shape ``(Nsr,)``, descending, summing to ``n_stream``, none 0.

    ``costs`` are ``[sea, river_1, ..., river_{Nsr-1}, best stream]`` (shape ``(Nsr + 1,)``, ascending in
    WCA). Requires ``n_stream >= Nsr``.
    """
    cs = np.asarray(costs, dtype=float).reshape(-1)
    nsr = cs.size - 1
    if nsr < 1 or n_stream < nsr:
        raise ValueError(f"need at least one sea and n_stream >= Nsr (Nsr={nsr}, n_stream={n_stream})")
    finite = np.isfinite(cs)
    if not finite.all():
        cs = np.where(finite, cs, cs[finite].max() if finite.any() else 0.0)
    cn = cs - cs.max()
    total = float(cn.sum())
    share = np.abs(cn / total) if total != 0.0 else np.full(cs.size, 1.0 / nsr)
    # MATLAB's round (half away from zero) of the sea's and rivers' shares; the best stream's is dropped.
    ns = np.floor(share[:nsr] * n_stream + 0.5).astype(np.int64)
    ns = np.sort(ns)[::-1].copy()
    # WCA.m's repair: take from the last (weakest) river while too many, give the sea the shortfall ...
    i = nsr - 1
    while ns.sum() > n_stream:
        if ns[i] > 1:
            ns[i] -= 1
        else:
            i -= 1
    ns[0] += n_stream - ns.sum()
    # ... and feed every empty river from the largest group, round(NS/6) at a time (at least 1).
    for z in np.flatnonzero(ns == 0):
        while ns[z] == 0:
            donor = int(np.argmax(ns))
            give = min(max(1, int(math.floor(ns[donor] / 6 + 0.5))), int(ns[donor]) - 1)
            ns[z] += give
            ns[donor] -= give
    return np.sort(ns)[::-1].copy()


@dataclass(frozen=True)
class WCA(Named):
    """Water Cycle Algorithm. ``population`` = Npop, ``n_sr`` = Nsr (sea + rivers), ``c`` = C."""

    name = "wca"
    population: int = 50
    iterations: int = 1000
    n_sr: int = 4
    d_max: float = 1e-16
    c: float = 2.0
    mu: float = 0.1
    rain_probability: float = 0.1

    def __post_init__(self) -> None:
        check_positive(population=self.population, iterations=self.iterations, n_sr=self.n_sr)
        if self.population - self.n_sr < self.n_sr:
            raise ValueError(f"WCA needs population >= 2 * n_sr (got {self.population}, n_sr={self.n_sr})")
        if not (self.d_max >= 0 and self.c > 0 and self.mu >= 0 and 0 <= self.rain_probability <= 1):
            raise ValueError("WCA needs d_max >= 0, c > 0, mu >= 0 and 0 <= rain_probability <= 1")

    def minimize(self, objective: Objective, bounds: Bounds, rng: np.random.Generator, *,
                 initial: FloatArray | None = None,
                 callback: IterationCallback | None = None) -> OptimResult:
        run = Run(objective, bounds, callback)
        pop = initial_population(bounds, rng, self.population, check_initial(initial, bounds))
        cost = run.f(pop)
        extra = self.search(run, rng, pop, cost)
        return run.result(self.name, extra)

    def search(self, run: Run, rng: np.random.Generator, pop: FloatArray, cost: FloatArray, *,
               observer: Observer | None = None) -> dict[str, object]:
        """Run ``self.iterations`` WCA iterations from an evaluated population (``(Npop, D)``, ``(Npop,)``).

        Appends to ``run.history``; returns per-phase information for ``OptimResult.extra``.
        """
        if pop.shape[0] != self.population or cost.shape != (self.population,):
            raise ValueError(f"WCA needs {self.population} evaluated rows, got {pop.shape[0]}")
        f, bounds = run.f, run.bounds
        lb, ub, span = bounds.lower, bounds.upper, bounds.span
        nsr, npop, dim = self.n_sr, self.population, bounds.dim
        n_stream = npop - nsr
        order = np.argsort(cost, kind="stable")
        pop = np.array(pop[order], dtype=float)  # row 0 sea, rows 1..nsr-1 rivers, rows nsr.. streams
        cost = np.array(cost[order], dtype=float)
        ns = stream_counts(cost[: nsr + 1], n_stream)
        n_sea = int(ns[0])
        guide = np.repeat(np.arange(nsr), ns)  # guide row of each stream
        river_of_stream = guide[n_sea:] - 1  # river index (0..nsr-2) of each river-stream
        starts = np.concatenate(([0], np.cumsum(ns)[:-1])).astype(np.int64)
        limit = np.empty(n_stream)  # each stream's guide cost: the one decision its cost feeds
        rain = np.zeros(n_stream - n_sea, dtype=bool)  # per river-stream: its river evaporated
        no_rivers = np.empty(0)
        near = np.zeros(n_sea, dtype=bool)

        streams = pop[nsr:]  # views into pop: the steps write rows of pop in place
        sea_streams = streams[:n_sea]
        rivers = pop[1:nsr]
        sea = pop[0]
        c, dmax, sqrt_mu, p_rain = self.c, self.d_max, math.sqrt(self.mu), self.rain_probability
        shrink = 1.0 - 1.0 / self.iterations
        rained = 0

        # The draws every iteration makes, in order (streams' rand, rivers' rand, evaporation's rand), come
        # from one call: Generator.random fills its output in order, so this is the same stream of numbers.
        n_r_streams, n_r_rivers = n_stream * dim, (nsr - 1) * dim
        n_draws = n_r_streams + n_r_rivers + nsr - 1
        for _ in range(self.iterations):
            draws = rng.random(n_draws)
            # Streams -> sea (one scalar rand each) and streams -> rivers (rand(1, D)), one batch. A stream's
            # cost only decides whether it swaps with its guide, so it is evaluated against the guide's cost.
            flow_streams(pop, cost, guide, draws[:n_r_streams].reshape(n_stream, dim), n_sea, nsr, c, lb, ub, limit)
            new_cost = f.bounded(streams, limit)
            if nsr > 1:
                # Group swaps, then rivers -> sea (full evaluations: a river's cost is the bar for its streams).
                settle_then_flow_rivers(pop, cost, new_cost, starts, ns, nsr,
                                        draws[n_r_streams:n_r_streams + n_r_rivers].reshape(nsr - 1, dim), c, lb, ub)
                river_cost = f(rivers)
            else:
                settle_streams(pop, cost, new_cost, starts, ns, nsr)
                river_cost = no_rivers
            # Evaporation: rivers near the sea (or by chance), and sea streams within d_max of the sea.
            n_rain, n_near = settle_rivers_and_evaporate(pop, cost, river_cost, nsr, draws[n_r_streams + n_r_rivers:],
                                                         p_rain, dmax * dmax, n_sea, river_of_stream, rain, near)
            if n_rain:  # a raining river's streams rain anew anywhere in the box
                rain_anew(pop, nsr + n_sea, rain, rng.random((n_rain, dim)), lb, span, ub)
                rained += n_rain
            if n_near:  # the sea's streams within d_max rain near the sea
                idx = np.flatnonzero(near)
                sea_streams[idx] = np.clip(sea + sqrt_mu * rng.standard_normal((idx.size, dim)), lb, ub)
                rained += idx.size
            dmax *= shrink  # d_max -= d_max / max_it
            if observer is not None:
                observer(pop, cost)
            if run.end_iteration():
                break
        return {"wca_stream_counts": ns.tolist(), "wca_rained_streams": rained, "wca_d_max_final": dmax,
                "sea_cost": float(cost[0])}
