"""The local pool: W missions at once, each on its own instance, results streamed (no sockets: the
mission itself is replaced by a recording stand-in through ``run_pool(fly=...)``)."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from companion.campaign.draw import draw_mission
from companion.campaign.pool import PoolError, run_pool
from companion.campaign.runner import MissionRecord


def test_workers_fly_at_once_on_their_own_instances(tmp_path: Path) -> None:
    lock = threading.Lock()
    in_use: set[int] = set()
    seen: list[int] = []
    both_running = threading.Barrier(2, timeout=10)  # the first two missions must overlap

    def fly(seed: int, instance: int, out_dir: Path, speedup: float, timeout_s: float,
            stop: threading.Event | None) -> MissionRecord:
        with lock:
            assert instance not in in_use, instance
            in_use.add(instance)
            seen.append(instance)
        if seed < 2:
            both_running.wait()
        with lock:
            in_use.remove(instance)
        return MissionRecord(seed, f"home-{seed}", "completed", "completed", 0.5, None, 1.0, "p", (), False, 0.0,
                             str(out_dir / f"m-{seed}"), f"companion campaign replay {seed}")

    records = list(run_pool(list(range(7)), tmp_path, 2, 170, 1.0, 10.0, fly=fly))
    assert sorted(r.seed for r in records) == list(range(7))
    assert set(seen) == {170, 171}
    assert len(seen) == 7


def test_more_than_40_workers_or_instances_past_999_are_refused(tmp_path: Path) -> None:
    with pytest.raises(PoolError, match="--workers: must be 1..40"):
        list(run_pool([1], tmp_path, 41, 300, 1.0, 10.0))
    with pytest.raises(PoolError, match="instances 995..1004"):
        list(run_pool([1], tmp_path, 10, 995, 1.0, 10.0))


def test_missions_with_a_person_fly_at_their_own_speed_up(tmp_path: Path) -> None:
    flown: dict[int, float] = {}

    def fly(seed: int, instance: int, out_dir: Path, speedup: float, timeout_s: float,
            stop: threading.Event | None) -> MissionRecord:
        flown[seed] = speedup
        return MissionRecord(seed, f"home-{seed}", "completed", "completed", 0.5, None, 1.0, "p", (), False, 0.0,
                             str(out_dir / f"m-{seed}"), f"companion campaign replay {seed}")

    seeds = list(range(12))
    people = {s for s in seeds if draw_mission(s).person is not None}
    assert people and people != set(seeds)  # the draw has both kinds among these seeds
    list(run_pool(seeds, tmp_path, 2, 170, 10.0, 10.0, fly=fly, person_speedup=2.0))
    assert flown == {s: (2.0 if s in people else 10.0) for s in seeds}
    list(run_pool(seeds, tmp_path, 2, 170, 10.0, 10.0, fly=fly))  # without it: one speed-up for all
    assert set(flown.values()) == {10.0}
