"""Compiled steps of one WCA iteration (numba), for :meth:`mission.optim.wca.WCA.search`.

Once the path cost became a few microseconds per path, the two dozen small numpy operations of a WCA
iteration took as long as the objective itself. These kernels do the same arithmetic, in the same order of
floating-point operations, on the population in place; the random numbers are still drawn by the caller from
its ``numpy.random.Generator``, in the same order, so a run is bit-for-bit the run of the numpy version.

Row layout of ``pop`` / ``cost``: row 0 the sea, rows ``1 .. nsr - 1`` the rivers, rows ``nsr ..`` the
streams; ``guide[s]`` is the row (sea or river) stream ``s`` flows to.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def flow_streams(pop, cost, guide, r, n_sea, nsr, c, lb, ub, limit):
    """Streams -> sea (one rand per stream: ``r[s, 0]``) and streams -> rivers (``r[s, :]``), clipped.

    ``X += (guide - X) * r * C``; writes each stream's guide cost into ``limit`` (the cost it must beat).
    """
    n_stream, dim = r.shape
    for s in range(n_stream):
        g = guide[s]
        row = nsr + s
        limit[s] = cost[g]
        for d in range(dim):
            rr = r[s, 0] if s < n_sea else r[s, d]
            x = pop[row, d]
            x = x + (pop[g, d] - x) * rr * c
            pop[row, d] = max(min(x, ub[d]), lb[d])


@njit(cache=True, nogil=True)
def _swap(pop, cost, a, b):
    for d in range(pop.shape[1]):
        t = pop[a, d]
        pop[a, d] = pop[b, d]
        pop[b, d] = t
    t = cost[a]
    cost[a] = cost[b]
    cost[b] = t


@njit(cache=True, nogil=True)
def sea_to_front(pop, cost, nsr):
    """Swap the best of the sea and rivers into row 0 (first best on ties, as ``argmin``)."""
    k = 0
    for i in range(1, nsr):
        if cost[i] < cost[k]:
            k = i
    if k:
        _swap(pop, cost, 0, k)


@njit(cache=True, nogil=True)
def settle_streams(pop, cost, new_cost, starts, counts, nsr):
    """Store the streams' new costs; each group's best stream (first on ties) swaps with its guide if
    better; then the best of sea and rivers becomes the sea."""
    n_stream = new_cost.shape[0]
    for s in range(n_stream):
        cost[nsr + s] = new_cost[s]
    swapped = False
    for g in range(nsr):
        best = -1
        best_cost = np.inf
        for s in range(starts[g], starts[g] + counts[g]):
            if new_cost[s] < best_cost:
                best_cost = new_cost[s]
                best = s
        if best >= 0 and best_cost < cost[g]:
            _swap(pop, cost, g, nsr + best)
            swapped = True
    if swapped:
        sea_to_front(pop, cost, nsr)


@njit(cache=True, nogil=True)
def flow_rivers(pop, r, nsr, c, lb, ub):
    """Rivers -> sea: ``X += C * r * (sea - X)``, clipped."""
    dim = pop.shape[1]
    for i in range(1, nsr):
        for d in range(dim):
            x = pop[i, d]
            x = x + c * r[i - 1, d] * (pop[0, d] - x)
            pop[i, d] = max(min(x, ub[d]), lb[d])


@njit(cache=True, nogil=True)
def settle_then_flow_rivers(pop, cost, new_cost, starts, counts, nsr, r, c, lb, ub):
    """:func:`settle_streams`, then :func:`flow_rivers` (one call: the two always follow each other)."""
    settle_streams(pop, cost, new_cost, starts, counts, nsr)
    flow_rivers(pop, r, nsr, c, lb, ub)


@njit(cache=True, nogil=True)
def settle_rivers_and_evaporate(pop, cost, river_cost, nsr, u, p_rain, dmax2, n_sea, river_of_stream, rain, near):
    """Store the rivers' new costs and bring the best of sea and rivers to row 0; then evaporation: a river
    evaporates when ``u < p_rain`` or it is closer than d_max to the sea, and all its streams rain; a sea
    stream closer than d_max to the sea rains near it. Fills ``rain`` (one flag per river-stream) and
    ``near`` (one per sea stream); returns ``(streams raining anew in the box, sea streams near the sea)``."""
    for i in range(nsr - 1):
        cost[1 + i] = river_cost[i]
    sea_to_front(pop, cost, nsr)
    dim = pop.shape[1]
    raining = np.zeros(max(nsr - 1, 1), dtype=np.bool_)
    for i in range(1, nsr):
        d2 = 0.0
        for d in range(dim):
            e = pop[i, d] - pop[0, d]
            d2 += e * e
        raining[i - 1] = (u[i - 1] < p_rain) or (d2 < dmax2)
    n_rain = 0
    for s in range(river_of_stream.shape[0]):
        rain[s] = raining[river_of_stream[s]]
        n_rain += rain[s]
    n_near = 0
    for s in range(n_sea):
        d2 = 0.0
        for d in range(dim):
            e = pop[nsr + s, d] - pop[0, d]
            d2 += e * e
        near[s] = d2 < dmax2
        n_near += near[s]
    return n_rain, n_near


@njit(cache=True, nogil=True)
def rain_anew(pop, first_row, rain, draws, lb, span, ub):
    """Row ``first_row + s`` for each flagged ``s`` takes the next row of ``draws``: ``min(lb + r * span, ub)``."""
    k = 0
    for s in range(rain.shape[0]):
        if rain[s]:
            for d in range(pop.shape[1]):
                pop[first_row + s, d] = min(lb[d] + draws[k, d] * span[d], ub[d])
            k += 1
