"""Unexplained returns clustered into obstacles and tracked over time (room plane, metres, seconds).

Clustering: single-linkage Euclidean clustering, two returns closer than ``cluster_gap_m`` share a cluster.
A scan sees only the near side of an object: the width ``w`` is the largest distance between two of its
returns, the radius ``w / 2``, and the centre lies ``r`` beyond the nearest return's range (for a round
object the nearest point faces the sensor; it moves less with the viewpoint than the centroid), on the
bearing halfway across the returns' angular extent. (Measured, 17 Dec: on the nearest return's own bearing
the centre jumped sideways by a bin, 8 cm at 4 m, whenever the range noise made another of the three or
four returns across a person's front the nearest; a person standing still was then filtered up to 0.78 m/s,
and one who set off at 1.2 m/s was put at 0.62 m/s 0.4 s later. The extent's edges move only when the
person does: 0.4 cm of sideways jitter, at most 0.41 m/s standing and at least 0.98 m/s 0.4 s into a walk,
in the same runs: tests/companion/test_perception_tracking.py.)

Tracking: greedy nearest-neighbour association (closest pairs first, within ``gate_m`` of the predicted
position) and an alpha-beta filter per track (constant velocity). Classification:

* PERSON: seen moving (filtered speed above ``moving_speed_m_s`` for ``moving_confirm_updates`` updates
  in a row). Sticky: a person who stops is still a person. Anything that walks is treated as a person.
* PERSON_SIZED: never seen moving and at most ``person_max_width_m`` wide: it may be a person standing still
  (or a chair: a horizontal scan cannot tell). It keeps the person clearance.
* OBJECT: never seen moving and wider than a person.

Confirmation: a track counts for the reaction (:attr:`Track.confirmed`) once it was associated in
``confirm_scans`` scans in a row that could see it (a scan in which it lay in view and was not associated
restarts the count; a scan that could not see it leaves the count alone). Once confirmed, for good. Noise
beyond the map's tolerance scatters single returns from scan to scan; a person, a pet or a chair is there
in every scan.

Expiry: a track whose predicted position lies in the current field of view and within range, where the
sensor measures free space at least ``miss_margin_m`` beyond it, misses; ``expire_misses`` misses in a row
drop it. A track out of view (or occluded) is kept, extrapolated for at most ``coast_s``, until
``memory_s`` after it was last seen.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from companion.perception.decode import BinState
from companion.perception.placement import PlacedScan
from companion.perception.settings import SensingConfig

FloatArray = NDArray[np.float64]


class ObstacleKind(enum.Enum):
    PERSON = "person"
    PERSON_SIZED = "person_sized"
    OBJECT = "object"

    @property
    def person_like(self) -> bool:
        return self is not ObstacleKind.OBJECT


@dataclass(frozen=True)
class Cluster:
    center_xy_m: tuple[float, float]
    radius_m: float
    width_m: float
    n_points: int


@dataclass(frozen=True)
class Track:
    """A tracked unexplained obstacle (room frame)."""

    track_id: int
    position_xy_m: tuple[float, float]
    velocity_xy_m_s: tuple[float, float]
    radius_m: float
    width_m: float
    first_seen_s: float
    last_seen_s: float
    updated_s: float  # time of the last filter step (seen or predicted)
    hits: int
    misses: int = 0
    moving_streak: int = 0
    seen_moving: bool = False
    kind: ObstacleKind = ObstacleKind.PERSON_SIZED
    static_since_s: float = 0.0  # since when it has not moved (first_seen_s if it never did)
    seen_streak: int = 1  # scans in a row (of those that could see it) it was associated in
    confirmed: bool = False  # seen in confirm_scans scans in a row, once
    origin_xy_m: tuple[float, float] | None = None  # where it was first seen (None: at position_xy_m)

    @property
    def speed_m_s(self) -> float:
        return math.hypot(*self.velocity_xy_m_s)

    def predicted_xy(self, time_s: float, coast_s: float = math.inf) -> tuple[float, float]:
        dt = min(max(time_s - self.updated_s, 0.0), coast_s)
        return (self.position_xy_m[0] + self.velocity_xy_m_s[0] * dt,
                self.position_xy_m[1] + self.velocity_xy_m_s[1] * dt)


def cluster_points(points_xy: FloatArray, origin_xy: tuple[float, float], gap_m: float,
                   min_points: int = 1) -> list[Cluster]:
    """Cluster returns (K, 2) seen from ``origin_xy`` (see the module text for the geometry)."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    k = len(pts)
    if k == 0:
        return []
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    # imported here: scipy.sparse costs a flight without sensing about 0.4 s of CPU at start-up, and the
    # companion imports this module for its decision types (a function-level import is a dict lookup after
    # the first scan)
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    _, roots = connected_components(csr_matrix(d < gap_m), directed=False)
    clusters = []
    for root in np.unique(roots):
        idx = np.flatnonzero(roots == root)
        if len(idx) < min_points:
            continue
        width = float(d[np.ix_(idx, idx)].max())
        radius = 0.5 * width
        rel = pts[idx] - np.asarray(origin_xy)
        ranges = np.hypot(rel[:, 0], rel[:, 1])
        nearest = int(np.argmin(ranges))
        c = pts[idx[nearest]]
        if ranges[nearest] > 1e-9:
            a0 = math.atan2(rel[nearest, 1], rel[nearest, 0])
            da = np.arctan2(rel[:, 1], rel[:, 0]) - a0
            da = (da + np.pi) % (2.0 * np.pi) - np.pi
            mid = a0 + 0.5 * (float(da.min()) + float(da.max()))
            r = ranges[nearest] + radius
            c = np.asarray(origin_xy) + r * np.array([math.cos(mid), math.sin(mid)])
        clusters.append(Cluster((float(c[0]), float(c[1])), radius, width, len(idx)))
    return clusters


def in_view_miss(scan: PlacedScan, xy: tuple[float, float], radius_m: float, margin_m: float) -> bool | None:
    """Does ``scan`` see free space past an obstacle predicted at ``xy``?

    True: in view and within range, and every observing bin across it measures at least ``margin_m``
    beyond its centre (a miss). False: something is there (or in front of it). None: out of view or range.
    """
    dx, dy = xy[0] - scan.origin_m[0], xy[1] - scan.origin_m[1]
    dist = math.hypot(dx, dy)
    if dist < scan.min_range_m or dist > scan.max_range_m:
        return None
    angle = math.atan2(dy, dx)
    centre = scan.bins_covering(angle)
    if len(centre) == 0 or not np.any(np.isin(scan.states[centre], (BinState.RETURN, BinState.NOTHING))):
        return None
    extent = math.asin(min(1.0, radius_m / dist)) if dist > 0 else math.pi
    idx = scan.bins_covering(angle, extent)
    st = scan.states[idx]
    seen = np.where(st == BinState.NOTHING, np.inf, scan.ranges_m[idx])[st != BinState.UNKNOWN]
    seen = seen[~np.isnan(seen)]
    if len(seen) == 0:
        return None
    return bool(np.min(seen) > dist + margin_m)


class Tracker:
    """Tracks of unexplained obstacles; :meth:`update` once per placed scan (times in seconds)."""

    def __init__(self, config: SensingConfig):
        self.config = config
        self.tracks: list[Track] = []
        self._next_id = 1

    def update(self, clusters: list[Cluster], scan: PlacedScan) -> list[Track]:
        """Associate ``clusters`` from ``scan`` (taken at ``scan.time_s``), expire the unseen, return all."""
        cfg, t = self.config, scan.time_s
        predicted = [tr.predicted_xy(t, cfg.coast_s) for tr in self.tracks]
        pairs = []
        for i, tr in enumerate(self.tracks):
            gate = cfg.gate_m + tr.radius_m
            for j, c in enumerate(clusters):
                dist = math.hypot(c.center_xy_m[0] - predicted[i][0], c.center_xy_m[1] - predicted[i][1])
                if dist <= gate:
                    pairs.append((dist, i, j))
        used_t: set[int] = set()
        used_c: set[int] = set()
        out: list[Track] = []
        for _, i, j in sorted(pairs):
            if i in used_t or j in used_c:
                continue
            used_t.add(i)
            used_c.add(j)
            out.append(self._correct(self.tracks[i], clusters[j], predicted[i], t))
        for i, tr in enumerate(self.tracks):
            if i in used_t:
                continue
            kept = self._unseen(tr, scan, predicted[i])
            if kept is not None:
                out.append(kept)
        for j, c in enumerate(clusters):
            if j not in used_c:
                out.append(self._new(c, t))
        self.tracks = out
        return list(out)

    def _new(self, c: Cluster, t: float) -> Track:
        kind = ObstacleKind.PERSON_SIZED if c.width_m <= self.config.person_max_width_m else ObstacleKind.OBJECT
        track = Track(self._next_id, c.center_xy_m, (0.0, 0.0), c.radius_m, c.width_m, t, t, t, 1,
                      kind=kind, static_since_s=t, confirmed=self.config.confirm_scans <= 1,
                      origin_xy_m=c.center_xy_m)
        self._next_id += 1
        return track

    def _correct(self, tr: Track, c: Cluster, pred: tuple[float, float], t: float) -> Track:
        cfg = self.config
        dt = max(t - tr.updated_s, 1e-3)
        rx, ry = c.center_xy_m[0] - pred[0], c.center_xy_m[1] - pred[1]
        px, py = pred[0] + cfg.alpha * rx, pred[1] + cfg.alpha * ry
        vx = tr.velocity_xy_m_s[0] + cfg.beta * rx / dt
        vy = tr.velocity_xy_m_s[1] + cfg.beta * ry / dt
        moving = tr.hits >= 2 and math.hypot(vx, vy) > cfg.moving_speed_m_s
        streak = tr.moving_streak + 1 if moving else 0
        seen_moving = tr.seen_moving or streak >= cfg.moving_confirm_updates
        # the apparent size grows as more of the object is seen; keep the largest extent (bounded smoothing)
        width = max(c.width_m, 0.8 * tr.width_m + 0.2 * c.width_m)
        if seen_moving:
            kind = ObstacleKind.PERSON
        else:
            kind = ObstacleKind.PERSON_SIZED if width <= cfg.person_max_width_m else ObstacleKind.OBJECT
        return replace(tr, position_xy_m=(px, py), velocity_xy_m_s=(vx, vy), radius_m=0.5 * width, width_m=width,
                       last_seen_s=t, updated_s=t, hits=tr.hits + 1, misses=0, moving_streak=streak,
                       seen_moving=seen_moving, kind=kind, static_since_s=t if moving else tr.static_since_s,
                       seen_streak=tr.seen_streak + 1,
                       confirmed=tr.confirmed or tr.seen_streak + 1 >= cfg.confirm_scans)

    def _unseen(self, tr: Track, scan: PlacedScan, pred: tuple[float, float]) -> Track | None:
        cfg, t = self.config, scan.time_s
        if t - tr.last_seen_s > cfg.memory_s:
            return None
        miss = in_view_miss(scan, pred, tr.radius_m, cfg.miss_margin_m)
        misses = tr.misses + 1 if miss else tr.misses
        if misses >= cfg.expire_misses:
            return None
        if miss is not None and tr.seen_streak:  # in view and not seen: the count starts again
            tr = replace(tr, seen_streak=0)
        if t - tr.last_seen_s >= cfg.coast_s:  # stop extrapolating: hold it where it was last expected
            return replace(tr, position_xy_m=pred, velocity_xy_m_s=(0.0, 0.0), updated_s=t, misses=misses)
        return replace(tr, misses=misses)
