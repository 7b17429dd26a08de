"""Seeded dense maps on which a corridor exists (planner tests and bench/planner_dense.py).

Every obstacle is a full-height cylinder (floor to ceiling: the vehicle cannot fly over it), so the
independent reference of ``bench/planner_reference.py`` gives the exact shortest safe length. Kinds:

- ``hall``: a 12 x 8 x 3 m hall of 60 pillars (radius 0.12-0.20 m) on a jittered 10 x 6 grid, start on the
  west wall, goal on the east wall.
- ``forest50`` / ``forest70``: paper-35's 10 x 10 x 3 m room and ends, 50 or 70 trees (radius 0.10-0.25 m)
  placed uniformly without overlap and clear of the ends.
- ``weave``: a 12 x 6 x 3 m room crossed by 8 rows of pillars (radius 0.15 m, gaps of 0.6 m: too narrow for
  the 0.7 m the NORMAL clearance needs) with one opening of 0.75-0.85 m per row at a random place: the
  route has to zigzag through the openings.

A layout is drawn from ``numpy.random.default_rng([kind number, seed, attempt])``; attempts go on until
the reference finds a path (so a corridor exists); the first attempt that has one is the map. The same
(kind, seed) always gives the same map.

Usage: .venv/bin/python bench/make_dense_maps.py --kinds hall,forest50,forest70,weave --seeds 0-4 --out out/dense
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from planner_reference import reference_path  # noqa: E402

from mission.roommap import RoomMap, parse_map  # noqa: E402

KINDS = ("hall", "forest50", "forest70", "weave")
HEIGHT_M = 3.0


def _cyl(x: float, y: float, r: float) -> dict[str, Any]:
    return {"shape": "cylinder", "center": [round(float(x), 3), round(float(y), 3)], "radius": round(float(r), 3),
            "height": HEIGHT_M}


def _hall(rng: np.random.Generator) -> dict[str, Any]:
    size, start, goal = (12.0, 8.0), [0.5, float(rng.uniform(2.0, 6.0)), 1.0], [11.5, float(rng.uniform(2.0, 6.0)), 1.6]
    obstacles = []
    for i in range(10):
        for j in range(6):
            r = rng.uniform(0.12, 0.20)
            x = 1.5 + i * 1.0 + rng.uniform(-0.25, 0.25)
            y = 0.9 + j * 1.24 + rng.uniform(-0.25, 0.25)
            obstacles.append(_cyl(x, y, r))
    return {"name": "hall", "room": {"size": [*size, HEIGHT_M]}, "start": start, "goal": goal,
            "obstacles": obstacles}


def _forest(rng: np.random.Generator, count: int) -> dict[str, Any]:
    start, goal = np.array([1.0, 2.0, 0.6]), np.array([8.5, 8.1, 1.1])
    placed: list[tuple[float, float, float]] = []
    while len(placed) < count:
        r = float(rng.uniform(0.10, 0.25))
        x, y = rng.uniform(0.3, 9.7, 2)
        if any(np.hypot(x - e[0], y - e[1]) < r + 0.35 + 0.15 for e in (start, goal)):
            continue
        if any(np.hypot(x - px, y - py) < r + pr + 0.05 for px, py, pr in placed):
            continue
        placed.append((float(x), float(y), r))
    return {"name": f"forest{count}", "room": {"size": [10.0, 10.0, HEIGHT_M]}, "start": start.tolist(),
            "goal": goal.tolist(), "obstacles": [_cyl(*p) for p in placed]}


def _weave(rng: np.random.Generator) -> dict[str, Any]:
    width, r = 6.0, 0.15
    obstacles = []
    for i in range(8):
        x = 1.4 + i * 1.3 + rng.uniform(-0.1, 0.1)
        opening = float(rng.uniform(1.0, width - 1.0))
        gap = float(rng.uniform(0.75, 0.85))
        y = opening - gap / 2 - r
        while y > 0.5:  # pillars below the opening, 0.6 m apart (surface to surface)
            obstacles.append(_cyl(x, y, r))
            y -= 2 * r + 0.6
        obstacles.append(_cyl(x, max(y, 0.35), r))
        y = opening + gap / 2 + r
        while y < width - 0.5:
            obstacles.append(_cyl(x, y, r))
            y += 2 * r + 0.6
        obstacles.append(_cyl(x, min(y, width - 0.35), r))
    return {"name": "weave", "room": {"size": [12.0, width, HEIGHT_M]},
            "start": [0.5, float(rng.uniform(1.0, 5.0)), 1.0], "goal": [11.5, float(rng.uniform(1.0, 5.0)), 1.5],
            "obstacles": obstacles}


def dense_map_data(kind: str, seed: int) -> dict[str, Any]:
    """The YAML data of map (kind, seed): the first seeded attempt with a corridor."""
    if kind not in KINDS:
        raise ValueError(f"kind: unknown {kind!r}; one of {', '.join(KINDS)}")
    for attempt in range(200):
        rng = np.random.default_rng([KINDS.index(kind), seed, attempt])
        data = _hall(rng) if kind == "hall" else _weave(rng) if kind == "weave" else _forest(rng, int(kind[6:]))
        data["name"] = f"{kind}-{seed}"
        data["description"] = f"bench/make_dense_maps.py {kind} seed {seed} (attempt {attempt})"
        try:
            room_map = parse_map(data, data["name"])
        except Exception:  # an end inside an inflated pillar: draw again
            continue
        if reference_path(room_map, room_map.start, room_map.goal) is not None:
            return data
    raise RuntimeError(f"{kind} seed {seed}: no layout with a corridor in 200 attempts")


def dense_map(kind: str, seed: int) -> RoomMap:
    data = dense_map_data(kind, seed)
    return parse_map(data, data["name"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--out", default="out/dense")
    a = ap.parse_args()
    lo, _, hi = a.seeds.partition("-")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for kind in a.kinds.split(","):
        for seed in range(int(lo), int(hi or lo) + 1):
            path = out / f"{kind}-{seed}.yaml"
            path.write_text(yaml.safe_dump(dense_map_data(kind, seed), sort_keys=False))
            print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
