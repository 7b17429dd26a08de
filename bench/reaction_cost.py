"""What one tick of the reaction rules costs the companion: ``decide()`` in-process, per kind of decision.

The reaction latency (scan arrival to the braking decision, bench/crossings.py) is compute plus waiting for
the CPU; this measures the compute alone, on the shipped apartment, for the situations of a crossing:

- ``retreat``: a walker coming straight at a hovering vehicle (every retreat candidate is checked);
- ``retreat moving``: the same with the vehicle still flying at 1 m/s (its braking point and the shifted moves
  are checked too);
- ``hold``: someone standing 1 m ahead on the path (the governor);
- ``clear``: nobody there.

    .venv/bin/python bench/reaction_cost.py [--repeat 200] [--rounds 5]

Prints the median over ``--rounds`` of the mean of ``--repeat`` calls, in ms, per situation. A shared,
noisy machine moves these figures: compare situations (and before/after a change) within one run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.perception import ObstacleKind, ReactionState, SensingConfig, Situation, Track, decide  # noqa: E402
from mission.roommap import load_map  # noqa: E402
from mission.safety import NORMAL  # noqa: E402
from tests.companion.perception_helpers import placed_scan  # noqa: E402

T = 100.0
HERE = (3.96, 4.17, 1.0)  # the living room of the apartment, on the return leg
PATH = np.array([HERE, (2.0, 5.5, 1.0), (0.9, 7.5, 1.0)])


def person(x: float, y: float, vx: float, vy: float) -> Track:
    return Track(1, (x, y), (vx, vy), 0.25, 0.5, T - 5.0, T, T, 10, seen_moving=True, kind=ObstacleKind.PERSON,
                 static_since_s=T - 0.5)


def situations() -> dict[str, Situation]:
    scan = placed_scan(HERE, 0.0, T)
    walker = person(3.9, 3.3, 0.0, 1.4)
    return {
        "retreat": Situation(T, HERE, (0.0, 0.0, 0.0), None, 1.0, (walker,), scan, T),
        "retreat moving": Situation(T, HERE, (-0.6, 0.75, 0.0), PATH, 1.0, (walker,), scan, T),
        "hold": Situation(T, HERE, (0.0, 0.0, 0.0), PATH, 1.0, (person(3.3, 4.6, 0.0, 0.0),), scan, T),
        "clear": Situation(T, HERE, (0.0, 0.0, 0.0), PATH, 1.0, (), scan, T),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repeat", type=int, default=200)
    p.add_argument("--rounds", type=int, default=5)
    args = p.parse_args()
    room_map = load_map(ROOT / "config" / "rooms" / "apartment.yaml")
    cfg = SensingConfig()
    for name, sit in situations().items():
        decision, _ = decide(ReactionState(), sit, cfg, NORMAL, room_map)  # warm
        means = []
        for _ in range(args.rounds):
            t0 = time.perf_counter()
            for _ in range(args.repeat):
                decide(ReactionState(), sit, cfg, NORMAL, room_map)
            means.append((time.perf_counter() - t0) / args.repeat * 1e3)
        print(f"{name:15s} {decision.action.value:8s} {statistics.median(means):6.2f} ms "
              f"(rounds: {', '.join(f'{m:.2f}' for m in means)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
