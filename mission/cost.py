"""The path cost of design section 6 (docs/design.md), evaluated for a whole population at once.

Decision vector: K intermediate waypoints flattened to ``(3K,)`` (x1, y1, z1, x2, ...). Path: the natural
cubic spline through start, the waypoints and goal (chord-length parameter). Cost:

    feasible path:    length + w_dyn * dynamic excess
    infeasible path:  infeasible_offset + length + w_geo * geometric violation + w_dyn * dynamic excess

``infeasible_offset`` is the longest length a feasible path may have (a path longer than that counts as
infeasible), so every feasible path costs less than every infeasible one. "Geometric violation" is the
length-weighted intrusion into the inflated obstacles, the walls, ceiling and floor band, checked on
samples with a small extra margin, ``sample_margin_m``. The samples are at most ``sample_spacing_m`` apart
along each segment's control polygon (so along its arc), and the spacing is lowered until nothing that
hides between two samples can reach the clearance boundary (see ``PathCost.sample_spacing_m``); the dense
check of :mod:`mission.verify` still decides feasibility. "Dynamic excess" is the integral along the path
of how far the timed spline (the chord parameter run at ``v_max``, as the seed times its paths) goes over
the speed limit and the tilt limit of the seed's Eq. 19, ``tan(tilt) = |a_xy| / (g + a_z)``, by three-point
Gauss-Legendre per segment. Dynamic limits are enforced exactly later by the trajectory timing; here they
only favour smooth paths.

:meth:`PathCost.bounded` is the same cost with an early exit for rows certainly above a limit, for
optimisers that only compare a candidate with one known cost.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._kernels import (
    GL_U,
    GL_W,
    N_PARAMS,
    OUT_COMPLETE,
    OUT_COST,
    OUT_DYNAMIC,
    OUT_LENGTH,
    OUT_MIN_MARGIN,
    OUT_VIOLATED,
    OUT_VIOLATION,
    path_costs,
)
from .broadphase import ClearanceField
from .geometry import FloatArray
from .optim.base import Bounds
from .roommap import RoomMap
from .safety import NORMAL, SafetyProfile
from .spline import SplineBatch

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class CostWeights:
    geometric: float = 100.0  # per metre of intrusion depth per metre of path
    dynamic: float = 0.5  # per (m/s of speed excess + rad of tilt excess) per metre of path
    sample_margin_m: float = 0.03
    sample_spacing_m: float = 0.3  # at most; PathCost lowers it to what the clearance and sample margin allow
    max_samples_per_segment: int = 48


@dataclass
class PathCost:
    """Callable objective over waypoint populations ``(P, 3K)`` -> costs ``(P,)``."""

    room_map: RoomMap
    start_m: FloatArray
    goal_m: FloatArray
    n_waypoints: int
    profile: SafetyProfile = NORMAL
    weights: CostWeights = field(default_factory=CostWeights)
    field_: ClearanceField | None = None

    def __post_init__(self) -> None:
        self.start_m = np.ascontiguousarray(self.start_m, dtype=float)
        self.goal_m = np.ascontiguousarray(self.goal_m, dtype=float)
        if self.field_ is None:
            self.field_ = ClearanceField.build(self.room_map, self.profile)
        size = np.asarray(self.room_map.size_m, dtype=float)
        self.max_length_m = 20.0 * float(np.linalg.norm(size))
        self.tan_tilt_max = float(np.tan(np.radians(self.profile.tilt_max_deg)))
        f, w = self.field_, self.weights
        # Samples at most ``spacing`` apart, each at least sample_margin_m clear, leave nothing between them
        # that can reach the clearance boundary: the deepest a straight chord of length s can dip into a
        # boundary of radius c (the clearance rounds every edge) is sqrt(c^2 + s^2 / 4) - c.
        c, margin = self.profile.clearance_m, w.sample_margin_m
        self.sample_spacing_m = min(w.sample_spacing_m, 0.9 * 2.0 * float(np.sqrt((c + margin) ** 2 - c * c)))
        self._table = f.table_rows()
        self._cells = np.ascontiguousarray(f.cells)
        self._params = np.array([
            self.sample_spacing_m, w.max_samples_per_segment, f.cell_m, f.shape[0], f.shape[1], *f.size_m,
            f.clearance_m, f.floor_m, f.influence_m, w.sample_margin_m, self.profile.v_max_m_s,
            float(np.arctan(self.tan_tilt_max)), GRAVITY_M_S2, w.dynamic, w.geometric, self.max_length_m],
            dtype=float)
        assert self._params.shape == (N_PARAMS,)
        self._no_limit = np.full(64, np.inf)

    @property
    def bounds(self) -> Bounds:
        """Waypoints stay inside the room shrunk by the clearance (and above the floor band)."""
        size = np.asarray(self.room_map.size_m, dtype=float)
        c = self.profile.clearance_m
        lo = np.array([c, c, self.profile.floor_m])
        hi = size - np.array([c, c, c])
        hi = np.maximum(hi, lo)
        return Bounds(np.tile(lo, self.n_waypoints), np.tile(hi, self.n_waypoints))

    def knots(self, x: FloatArray) -> FloatArray:
        """Start, waypoints, goal for each row of ``x`` (P, 3K): ``(P, K+2, 3)``, C-contiguous."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[None]
        out = np.empty((x.shape[0], self.n_waypoints + 2, 3))
        out[:, 0] = self.start_m
        out[:, 1:-1] = x.reshape(x.shape[0], self.n_waypoints, 3)
        out[:, -1] = self.goal_m
        return out

    def _rows(self, x: FloatArray) -> FloatArray:
        if not (type(x) is np.ndarray and x.ndim == 2 and x.dtype == np.float64 and x.flags.c_contiguous):
            x = np.asarray(x, dtype=float)
            if x.ndim == 1:
                x = x[None]
            x = np.ascontiguousarray(x)
        if x.shape[1] != 3 * self.n_waypoints:
            raise ValueError(f"path cost needs rows of {3 * self.n_waypoints} values, got shape {x.shape}")
        return x

    def _limits(self, limit: FloatArray | None, rows: int) -> FloatArray:
        if limit is None:
            if rows > self._no_limit.shape[0]:
                self._no_limit = np.full(rows, np.inf)
            return self._no_limit[:rows]
        if not (type(limit) is np.ndarray and limit.shape == (rows,) and limit.dtype == np.float64
                and limit.flags.c_contiguous):
            limit = np.ascontiguousarray(np.broadcast_to(np.asarray(limit, dtype=float), (rows,)))
        return limit

    def _evaluate(self, x: FloatArray, limit: FloatArray | None) -> FloatArray:
        x = self._rows(x)
        return path_costs(x, self.start_m, self.goal_m, self._limits(limit, x.shape[0]), self._cells, self._table,
                          self._params)

    def terms(self, x: FloatArray) -> dict[str, FloatArray]:
        """Length, geometric violation and dynamic excess of each path (all ``(P,)``), compiled kernel."""
        out = self._evaluate(x, None)
        return {"length": out[OUT_LENGTH], "violation": out[OUT_VIOLATION],
                "violated": out[OUT_VIOLATED] > 0.5, "dynamic": out[OUT_DYNAMIC],
                "min_margin": out[OUT_MIN_MARGIN]}

    def terms_numpy(self, x: FloatArray) -> dict[str, FloatArray]:
        """Reference implementation of :meth:`terms` in plain numpy (slow; used to test the kernel)."""
        knots = self.knots(x)
        out: dict[str, list[float]] = {k: [] for k in ("length", "violation", "violated", "dynamic",
                                                         "min_margin")}
        assert self.field_ is not None
        v = self.profile.v_max_m_s
        tilt_max = np.arctan(self.tan_tilt_max)
        for row in knots:
            spline = SplineBatch.through(row)
            parts = []
            dynamic = 0.0
            for i, h in enumerate(spline.h[0]):
                y0, y1, m0, m1 = spline.y[0, i], spline.y[0, i + 1], spline.m[0, i], spline.m[0, i + 1]
                v0 = (y1 - y0) / h - h * (2.0 * m0 + m1) / 6.0
                v1 = (y1 - y0) / h + h * (m0 + 2.0 * m1) / 6.0
                p1, p2 = y0 + h / 3.0 * v0, y1 - h / 3.0 * v1
                polygon = np.linalg.norm(p1 - y0) + np.linalg.norm(p2 - p1) + np.linalg.norm(y1 - p2)
                count = int(np.clip(np.ceil(polygon / self.sample_spacing_m), 2,
                                    self.weights.max_samples_per_segment))
                u = np.arange(count + (i == len(spline.h[0]) - 1)) / count
                sub = SplineBatch(spline.y[:, i:i + 2], spline.h[:, i:i + 1], spline.m[:, i:i + 2])
                parts.append(sub.sample_segments(u)[0][0, 0])
                _, vel, acc = (a[0, 0] for a in sub.sample_segments(GL_U))
                speed = np.linalg.norm(vel, axis=-1)
                a = acc * (v * v)
                tilt = np.arctan2(np.hypot(a[:, 0], a[:, 1]), np.maximum(GRAVITY_M_S2 + a[:, 2], 1e-3))
                excess = np.maximum(speed - 1.0, 0.0) * v + np.maximum(tilt - tilt_max, 0.0)
                dynamic += float(np.sum(GL_W * excess * speed * h))
            pos = np.concatenate(parts)
            step = np.linalg.norm(np.diff(pos, axis=0), axis=-1)
            margin = self.field_.margin(pos)
            intrusion = np.maximum(self.weights.sample_margin_m - margin, 0.0)
            out["length"].append(step.sum())
            out["violation"].append((0.5 * step * (intrusion[1:] + intrusion[:-1])).sum())
            out["dynamic"].append(dynamic)
            out["violated"].append(bool(np.any(intrusion > 0.0)) or step.sum() > self.max_length_m)
            out["min_margin"].append(margin.min())
        return {k: np.array(v_) for k, v_ in out.items()}

    def __call__(self, x: FloatArray) -> FloatArray:
        """Cost of each row of ``x`` (P, 3K), shape ``(P,)``."""
        return self._evaluate(x, None)[OUT_COST]

    def bounded(self, x: FloatArray, limit: FloatArray) -> FloatArray:
        """Like ``self(x)``, except that a row whose cost is above ``limit[row]`` may come back as ``inf``
        (its evaluation was abandoned as soon as the cost was certainly above the limit).

        Exact for the decisions "is this row's cost below / at most the limit?", so an optimiser that only
        compares a candidate with a known cost (a WCA stream with its river, a DE trial with its target)
        takes the same path as with full evaluations, for a fraction of the work.
        """
        return self._evaluate(x, limit)[OUT_COST]

    def abandoned(self, x: FloatArray, limit: FloatArray) -> FloatArray:
        """Which rows :meth:`bounded` gives up on (bool ``(P,)``; for tests and benchmarks)."""
        return self._evaluate(x, limit)[OUT_COMPLETE] < 0.5

    def is_feasible_cost(self, cost: float) -> bool:
        return bool(cost < self.max_length_m)
