"""The same campaign on a Ray cluster (``--ray ADDRESS``; the optional extra ``ray``).

Each mission is one Ray task that owns one SITL instance for its run: at most ``workers`` tasks are in
flight, each with its own instance of ``base_instance .. base_instance + workers - 1`` (per node, its ports
on that node's loopback). Results stream back as tasks finish. A task whose worker dies (killed, out of
memory, node lost) is submitted once more on the same instance, after the new attempt has killed what the
dead one left running in the mission's folder (:func:`companion.campaign.runner.kill_leftovers`); the
record then says ``attempts: 2``. A second death is reported ``unsafe`` with the reason
``not flown: ...``. The mission folders lie on the node that flew them (one machine: ``--out`` as usual).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from .draw import draw_mission
from .pool import check_instances, fly_one, speedup_for
from .runner import MissionRecord, replay_command


class RayMissingError(RuntimeError):
    """The ``ray`` extra is not installed."""


def _ray() -> Any:
    try:
        import ray
    except ModuleNotFoundError as exc:
        if exc.name != "ray":
            raise
        raise RayMissingError("--ray: Ray is not installed (pip install 'assistant-drone-companion[ray]')") from None
    return ray


def _task(seed: int, instance: int, out_dir: str, speedup: float, timeout_s: float) -> dict[str, Any]:
    """One mission in a Ray worker; the worker's pid goes into the mission folder (tests kill it there)."""
    import os

    folder = Path(out_dir) / f"m-{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "worker.pid").write_text(f"{os.getpid()}\n")
    return fly_one(seed, instance, Path(out_dir), speedup, timeout_s).to_json()


def _record(doc: dict[str, Any], attempts: int) -> MissionRecord:
    doc = dict(doc)
    doc["faults"] = tuple(doc["faults"])
    doc["attempts"] = attempts
    return MissionRecord(**doc)


def run_ray(seeds: Sequence[int], out_dir: Path, address: str, workers: int, base_instance: int,
            speedup: float, timeout_s: float, person_speedup: float | None = None) -> Iterator[MissionRecord]:
    """Fly every seed's mission as Ray tasks on the cluster at ``address`` ("local": start one here)."""
    check_instances(base_instance, workers)
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(num_cpus=max(workers, 1), include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    remote = ray.remote(num_cpus=1, max_retries=0)(_task)
    pending = list(seeds)
    free = [base_instance + k for k in range(workers)]
    running: dict[Any, tuple[int, int, int]] = {}  # object ref -> (seed, instance, attempt)

    def submit(seed: int, instance: int, attempt: int) -> None:
        ref = remote.remote(seed, instance, str(out_dir), speedup_for(seed, speedup, person_speedup), timeout_s)
        running[ref] = (seed, instance, attempt)

    try:
        while pending or running:
            while pending and free:
                submit(pending.pop(0), free.pop(0), 1)
            done, _ = ray.wait(list(running), num_returns=1)
            ref = done[0]
            seed, instance, attempt = running.pop(ref)
            try:
                doc = ray.get(ref)
            except ray.exceptions.RayError as exc:
                if attempt == 1:
                    submit(seed, instance, 2)  # the same instance: the new attempt kills the dead one's leftovers
                    continue
                free.append(instance)
                yield _not_flown(seed, out_dir, speedup_for(seed, speedup, person_speedup),
                                 f"worker died twice: {type(exc).__name__}")
                continue
            free.append(instance)
            yield _record(doc, attempt)
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _not_flown(seed: int, out_dir: Path, speedup: float, why: str) -> MissionRecord:
    mission = draw_mission(seed)
    record = MissionRecord(seed, mission.home.room_map.name, "unsafe", f"not flown: {why}", None, None, 0.0,
                           mission.place, mission.faults, mission.person is not None, 0.0,
                           str(out_dir / f"m-{seed}"), replay_command(seed, speedup))
    return replace(record, attempts=2)
