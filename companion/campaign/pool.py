"""A local pool of workers, one SITL instance each, flying a campaign's missions; results stream back.

Worker k owns instance ``base_instance + k`` (its ports: :mod:`.runner`) for the whole campaign, so two
missions never share a port. An instance's API stream (to 14540+N) would reach another instance's API bind
(14580+M) if M = N - 40, so at most 40 workers run at once. A mission whose SITL does not start (or whose
files or ports are refused) is tried once more; if it fails again it is reported ``unsafe`` with the
reason ``not flown: ...`` (it needs a look). Threads, not processes: each mission's work is in its own
``sitl-sim`` and ``companion`` processes.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from pathlib import Path

from .draw import draw_mission
from .runner import MissionRecord, replay_command, run_mission

MAX_WORKERS = 40  # instances 40 apart must not run at once (see the module docstring)
MAX_INSTANCE = 999


class PoolError(ValueError):
    """Bad pool settings (one line)."""


def check_instances(base_instance: int, workers: int) -> None:
    if workers < 1 or workers > MAX_WORKERS:
        raise PoolError(f"--workers: must be 1..{MAX_WORKERS} (instances 40 apart cannot run at once) "
                        f"(got {workers})")
    if base_instance < 0 or base_instance + workers - 1 > MAX_INSTANCE:
        raise PoolError(f"--base-instance: instances {base_instance}..{base_instance + workers - 1} must lie "
                        f"within 0..{MAX_INSTANCE} (got {base_instance})")


def speedup_for(seed: int, speedup: float, person_speedup: float | None) -> float:
    """The SITL speed-up of the mission of ``seed``: ``person_speedup`` when a person walks in it (and one is
    given), else ``speedup``. The companion's reaction to a person is computed in wall time, so at a speed-up
    of S its latency counts S times over in simulated time: missions with people may need a slower SITL than
    the rest to be judged fairly."""
    if person_speedup is None:
        return speedup
    return person_speedup if draw_mission(seed).person is not None else speedup


def fly_one(seed: int, instance: int, out_dir: Path, speedup: float, timeout_s: float,
            stop: threading.Event | None = None) -> MissionRecord:
    """Draw and fly the mission of ``seed`` in ``out_dir / f"m-{seed}"``; a SITL that does not start is
    retried once, then reported."""
    mission = draw_mission(seed)
    folder = out_dir / f"m-{seed}"
    error = ""
    for _attempt in range(2):
        try:
            return run_mission(mission, instance, folder, speedup, timeout_s, stop)
        except (RuntimeError, OSError) as exc:  # the SITL did not start, or a port or file was refused
            error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return MissionRecord(seed, mission.home.room_map.name, "unsafe", f"not flown: {error}", None, None, 0.0,
                         mission.place, mission.faults, mission.person is not None, 0.0, str(folder),
                         replay_command(seed, speedup))


def run_pool(seeds: Sequence[int], out_dir: Path, workers: int, base_instance: int, speedup: float,
             timeout_s: float, stop: threading.Event | None = None,
             fly: Callable[..., MissionRecord] = fly_one,
             person_speedup: float | None = None) -> Iterator[MissionRecord]:
    """Fly every seed's mission on ``workers`` instances (at :func:`speedup_for`); yields each record as it
    finishes."""
    check_instances(base_instance, workers)
    free: queue.Queue[int] = queue.Queue()
    for k in range(workers):
        free.put(base_instance + k)

    def task(seed: int) -> MissionRecord:
        instance = free.get()
        try:
            return fly(seed, instance, out_dir, speedup_for(seed, speedup, person_speedup), timeout_s, stop)
        finally:
            free.put(instance)

    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="campaign") as pool:
        futures: list[Future[MissionRecord]] = [pool.submit(task, s) for s in seeds]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for f in futures:
                f.cancel()
