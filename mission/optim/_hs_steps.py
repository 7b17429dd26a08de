"""Compiled steps of one HS iteration (numba), for :meth:`mission.optim.hs.HS.search`.

The same arithmetic, in the same order, as the numpy expressions they replaced (the random numbers are still
drawn by the caller, in the same order), so a run is bit-for-bit what it was: they only remove the dozen
small numpy calls per iteration that cost as much as evaluating the batch.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def improvise(memory, pick, u, fresh_draws, pitch_draws, hmcr, p_pitch, bw, lb, ub, span, out):
    """New harmonies into ``out`` (B, D): variable ``d`` of harmony ``b`` is ``memory[pick[b, d], d]`` (memory
    consideration, ``u < HMCR``) or ``lb + fresh * span`` (random), then, where ``u < HMCR * PAR``, shifted
    by ``bw * (2 * pitch - 1)``; clipped to the box. ``fresh_draws`` may be empty when no ``u >= HMCR``."""
    batch, dim = out.shape
    for b in range(batch):
        for d in range(dim):
            x = memory[pick[b, d], d]
            if u[b, d] >= hmcr:
                x = lb[d] + fresh_draws[b, d] * span[d]
            shift = 1.0 if u[b, d] < p_pitch else 0.0
            x = x + shift * bw[d] * (2.0 * pitch_draws[b, d] - 1.0)
            out[b, d] = max(min(x, ub[d]), lb[d])
