"""People crossing the drone's path: random crossings on the shipped apartment, flown end to end.

Each crossing is one mission (SITL + ``companion fly --clock autopilot`` + the independent watcher, the
campaign's runner): dock -> a random place -> dock, with one person who walks once across the outbound path
at a random point of it (25-75 % of its length), a random angle to it (45-90 degrees, either side), a random
speed (1.0-1.4 m/s) and a random timing (reaching the crossing point 3 s before to 3 s after the drone's
passage, counted from the vehicle's takeoff on the SITL's clock and measured on one flight per place with
nobody there before the crossings; ``--no-calibrate``: from the planned time along the leg, which starts
3.9 s after the takeoff), then stands at the end of the walk (1.8-2.5 m from the path, in free space). The
report's "timing as flown" says how close the walks came to the vehicle's actual passage, which comes later
when it slowed or waited for the person.
Reported per crossing and in all:

- contacts (the watcher's unsafe-by-person verdict; target 0) and the outcome table;
- the least distance from the vehicle's centre to the person's surface (the watcher's own account);
- the companion's reaction latency: wall ms from the arrival of the scan a braking onset was decided on to
  the decision (``summary.json`` sensing.reaction_latency_ms_*; the setpoint follows at the next 20 Hz tick);
- with ``--baseline N``: the mission-time cost of sensing when nobody interferes (N flights per place with
  sensing on and N with it off, no person; target <= 5 %).

    .venv/bin/python bench/crossings.py --crossings 200 --workers 2 [--sensor lidar360] [--speedup 1]
        [--baseline 2] [--seed 1] [--only 4,8,10] [--no-calibrate] [--work /tmp/crossings] [--out bench/results]

Ctrl-C or SIGTERM stops it cleanly: the missions in the air finish, the rest are dropped, and the report of
what was flown is written as ``...-stopped-after-N``.

Runs at ``--speedup 1`` by default: the reaction latency is a wall-clock fact and counts ``speedup`` times over
in simulated time. Instances 170+ (ports by PX4's arithmetic, see companion/campaign/runner.py).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.campaign.draw import Mission, PersonWalk  # noqa: E402
from companion.campaign.homes import Home  # noqa: E402
from companion.campaign.runner import MissionRecord, run_mission  # noqa: E402
from companion.campaign.watcher import takeoff_s  # noqa: E402
from mission.planner import PlannerConfig, plan_path  # noqa: E402
from mission.roommap import RoomMap, load_map  # noqa: E402

MAP = ROOT / "config" / "rooms" / "apartment.yaml"
INSTANCE0 = 170
PERSON_RADIUS_M = 0.25
PERSON_HEIGHT_M = 1.7
# The walks start on the SITL's takeoff clock (world ``start_after: takeoff``): how long the companion takes
# to start, plan and arm varies by 15 s of simulated time at speedup 2 on a loaded machine, and walks timed
# from the SITL's boot came a median 10 s before the vehicle (17 Dec). Takeoff to the outbound leg's first
# metre is steady: 3.84-3.96 s on the four places' flights (watcher tracks, 17 Dec), used with --no-calibrate.
# By default each place is flown once with nobody there first and the walks are timed from the vehicle's
# measured passage after its takeoff (Calibration).
TAKEOFF_TO_OUTBOUND_S = 3.9
TAKEOFF_RISE_M = 0.02  # the watcher's track says the vehicle took off once it is this far above where it stood


def airborne_track(folder: Path) -> np.ndarray | None:
    """The watcher's samples of a flight while armed and above 0.3 m: (N, 5) boot s, x, y, z, armed; None
    when there are none."""
    try:
        rows = np.loadtxt(folder / "watcher-samples.csv", delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError):
        return None
    air = rows[(rows[:, 4] > 0) & (rows[:, 3] > 0.3)] if len(rows) else rows
    return air if len(air) else None


def track_takeoff_s(rows: np.ndarray) -> float | None:
    """The first sample (boot s) at which the watcher's track (N, 5) rose TAKEOFF_RISE_M above its first
    point; the SITL's own takeoff, which starts the walks, comes within one 40 ms sample before it."""
    if not len(rows):
        return None
    up = np.flatnonzero(rows[:, 3] > rows[0, 3] + TAKEOFF_RISE_M)
    return float(rows[up[0], 0]) if len(up) else None


def first_metre_s(track: np.ndarray) -> float | None:
    """The time (column 0) at which a track (N, 3+: t, x, y, ...) is first 1 m from its first point."""
    far = np.flatnonzero(np.hypot(track[:, 1] - track[0, 1], track[:, 2] - track[0, 2]) > 1.0)
    return float(track[far[0], 0]) if len(far) else None


def start_lag_s(folder: Path, place: str, calibration: Calibration | None) -> float | None:
    """How much later than its place's calibration flight this flight was 1 m along its way, counted from
    the takeoff (the walks' clock): near 0 when the walk met the vehicle as drawn; None without the data."""
    took_off = folder_takeoff_s(folder)
    air = airborne_track(folder)
    cal = None if calibration is None else calibration.first_metre_s(place)
    if took_off is None or air is None or cal is None:
        return None
    mine = first_metre_s(air)
    return None if mine is None else round(mine - took_off - cal, 2)


def folder_takeoff_s(folder: Path) -> float | None:
    """The SITL's takeoff (boot s) from its STATUSTEXT in the watcher's texts; None without one."""
    try:
        return takeoff_s((folder / "watcher-texts.txt").read_text().splitlines())
    except OSError:
        return None


class Calibration:
    """When the vehicle passes each point of the way out to each place, from one flight per place with nobody
    there (sensing on, the same speed-up): the watcher's airborne track up to its first arrival at the place."""

    def __init__(self, tracks: dict[str, np.ndarray]):
        self.tracks = tracks  # place -> (N, 3): s since the takeoff, x, y of the way out

    @classmethod
    def from_folders(cls, folders: dict[str, Path], room: RoomMap) -> Calibration:
        tracks = {}
        for place, folder in folders.items():
            air = airborne_track(folder)
            try:
                rows = np.loadtxt(folder / "watcher-samples.csv", delimiter=",", skiprows=1, ndmin=2)
            except (OSError, ValueError):
                continue
            took_off = track_takeoff_s(rows)
            if air is None or took_off is None:
                continue
            air = air.copy()
            air[:, 0] -= took_off
            goal = np.asarray(room.places[place][:2], dtype=float)
            there = np.flatnonzero(np.hypot(air[:, 1] - goal[0], air[:, 2] - goal[1]) < 0.3)
            if len(there):
                tracks[place] = air[: int(there[0]) + 1, :3]
        return cls(tracks)

    def first_metre_s(self, place: str) -> float | None:
        """Seconds from the takeoff to the vehicle's first metre along the way out to ``place``."""
        track = self.tracks.get(place)
        return None if track is None else first_metre_s(track)

    def passage_s(self, place: str, point_xy: np.ndarray) -> float | None:
        track = self.tracks.get(place)
        if track is None or not len(track):
            return None
        k = int(np.argmin(np.hypot(track[:, 1] - point_xy[0], track[:, 2] - point_xy[1])))
        return float(track[k, 0])


@dataclass(frozen=True)
class Crossing:
    index: int
    seed: int
    place: str
    fraction: float  # where along the outbound path (0..1 of its length)
    angle_deg: float  # to the path's direction there
    speed_m_s: float
    offset_s: float  # the person reaches the crossing point this long after the drone's planned passage
    person: PersonWalk
    point_xy_m: tuple[float, float]  # the crossing point


def home_of(path: Path) -> Home:
    text = path.read_text()
    return Home(yaml.safe_load(text), text, load_map(path), (), 1)


def outbound_plans(room: RoomMap) -> dict[str, Any]:
    """One planned outbound trajectory per place (the companion plans its own; the crossing point only
    needs to lie on the way it takes, and the planner's routes through this flat differ by centimetres)."""
    plans = {}
    for place in room.places:
        if place == "dock":
            continue
        r = plan_path(room, room.dock, room.places[place], PlannerConfig(iterations=150, seed=3))
        if r.feasible:
            plans[place] = r.trajectory
    return plans


def _walk_free(room: RoomMap, a: np.ndarray, b: np.ndarray) -> bool:
    """The person's walk stays in free space (never through furniture or walls) with 5 cm to spare."""
    pts = np.linspace(a, b, 40)
    pts3 = np.column_stack([pts, np.full(len(pts), 1.0)])
    return bool(np.all(room.surface_distance(pts3) > PERSON_RADIUS_M + 0.05))


def draw_crossing(index: int, seed: int, room: RoomMap, plans: dict[str, Any],
                  calibration: Calibration | None = None) -> Crossing:
    rng = np.random.default_rng([seed, index])
    places = sorted(plans)
    while True:
        place = places[int(rng.integers(len(places)))]
        traj = plans[place]
        fraction = float(rng.uniform(0.25, 0.75))
        s_target = fraction * float(traj.s_m[-1])
        i = int(np.searchsorted(traj.s_m, s_target))
        point = np.asarray(traj.position_m[i, :2], dtype=float)
        tangent = np.asarray(traj.tangent[i, :2], dtype=float)
        tangent /= max(float(np.linalg.norm(tangent)), 1e-9)
        angle = float(rng.uniform(45.0, 90.0)) * (1 if rng.random() < 0.5 else -1)
        a = math.radians(angle)
        direction = np.array([tangent[0] * math.cos(a) - tangent[1] * math.sin(a),
                              tangent[0] * math.sin(a) + tangent[1] * math.cos(a)])
        before, after = float(rng.uniform(1.8, 2.5)), float(rng.uniform(1.8, 2.5))
        start, end = point - before * direction, point + after * direction
        if not _walk_free(room, start, end):
            continue  # a walk through the sofa or a wall: draw again
        speed = round(float(rng.uniform(1.0, 1.4)), 2)
        offset = round(float(rng.uniform(-3.0, 3.0)), 2)
        measured = None if calibration is None else calibration.passage_s(place, point)
        passage_s = measured if measured is not None else TAKEOFF_TO_OUTBOUND_S + float(traj.time_s[i])
        start_s = max(0.0, passage_s + offset - before / speed)  # after the takeoff
        person = PersonWalk((round(float(start[0]), 3), round(float(start[1]), 3)),
                            (round(float(end[0]), 3), round(float(end[1]), 3)), speed, round(start_s, 2),
                            PERSON_RADIUS_M, PERSON_HEIGHT_M, loop=False, start_after="takeoff")
        return Crossing(index, int(rng.integers(2**31 - 1)), place, round(fraction, 3), round(angle, 1), speed,
                        offset, person, (round(float(point[0]), 3), round(float(point[1]), 3)))


def _latency(folder: Path) -> tuple[int, float | None, float | None]:
    try:
        s = json.loads((folder / "summary.json").read_text()).get("sensing") or {}
    except (OSError, ValueError):
        return 0, None, None
    return int(s.get("reactions_timed") or 0), s.get("reaction_latency_ms_p50"), s.get("reaction_latency_ms_max")


def realised_offset_s(c: Crossing, folder: Path, point_xy: np.ndarray) -> float | None:
    """When the person reached the crossing point minus when the vehicle passed closest to it (simulated s,
    from the watcher's track); None without an airborne track."""
    air = airborne_track(folder)
    took_off = folder_takeoff_s(folder) if c.person.start_after == "takeoff" else 0.0
    if air is None or took_off is None:
        return None
    k = int(np.argmin(np.hypot(air[:, 1] - point_xy[0], air[:, 2] - point_xy[1])))
    a = np.asarray(c.person.a_xy_m)
    at_point_s = took_off + c.person.start_s + float(np.linalg.norm(point_xy - a)) / c.person.speed_m_s
    return round(at_point_s - float(air[k, 0]), 2)


def fly_crossing(c: Crossing, home: Home, instance: int, out: Path, speedup: float,
                 sitl_args: tuple[str, ...], point_xy: np.ndarray,
                 calibration: Calibration | None = None) -> dict[str, Any]:
    mission = Mission(c.seed, home, c.place, (), c.person)
    folder = out / f"crossing-{c.index:03d}"
    rec: MissionRecord = run_mission(mission, instance, folder, speedup=speedup, sitl_args=sitl_args)
    timed, p50, worst = _latency(folder)
    return {"crossing": {k: v for k, v in asdict(c).items() if k != "person"}, "person": asdict(c.person),
            "record": asdict(rec), "reactions_timed": timed, "latency_ms_p50": p50, "latency_ms_max": worst,
            "realised_offset_s": realised_offset_s(c, folder, point_xy),
            "start_lag_s": start_lag_s(folder, c.place, calibration)}


def fly_plain(place: str, k: int, home: Home, instance: int, out: Path, speedup: float, sensing: bool,
              sitl_args: tuple[str, ...]) -> dict[str, Any]:
    mission = Mission(1000 + k, home, place, (), None)
    folder = out / f"baseline-{place}-{'sensing' if sensing else 'plain'}-{k}"
    rec = run_mission(mission, instance, folder, speedup=speedup, sitl_args=sitl_args, sensing=sensing)
    return {"place": place, "sensing": sensing, "k": k, "record": asdict(rec)}


class Interrupted(Exception):
    """Ctrl-C or SIGTERM during :func:`run_pool`: ``done`` holds the missions that finished."""

    def __init__(self, done: list[dict[str, Any]]):
        super().__init__(f"interrupted after {len(done)} missions")
        self.done = done


def run_pool(jobs: list[Any], workers: int, instance0: int = INSTANCE0) -> list[dict[str, Any]]:
    """Each job is ``fn(instance)``; worker w flies on instance ``instance0`` + w, one mission at a time.

    Interrupted (Ctrl-C, SIGTERM), it lets the missions in the air finish (their SITL and companion are
    stopped by the runner as usual, so nothing is left running), drops the ones not started, and raises
    :class:`Interrupted` with every finished result, in job order."""
    from queue import Queue

    free: Queue[int] = Queue()
    for w in range(workers):
        free.put(instance0 + w)

    def one(job: Any) -> dict[str, Any]:
        instance = free.get()
        try:
            return dict(job(instance))
        finally:
            free.put(instance)

    pool = ThreadPoolExecutor(workers)
    futures = [pool.submit(one, job) for job in jobs]
    try:
        for i, fut in enumerate(futures):
            fut.result()
            print(f"  {i + 1}/{len(jobs)}", flush=True)
    except KeyboardInterrupt:
        print("  interrupted: the missions in the air finish, the others are dropped", flush=True)
        pool.shutdown(wait=True, cancel_futures=True)
        raise Interrupted([f.result() for f in futures
                           if f.done() and not f.cancelled() and f.exception() is None]) from None
    pool.shutdown()
    return [f.result() for f in futures]


def _spread(crossings: list[dict[str, Any]], key: str, within_s: float, title: str, tail: str) -> list[str]:
    """One report line: p5, median and p95 of ``key`` over the crossings that have it, and how many lie
    within +-``within_s``; no line when none has it."""
    v = np.array([r[key] for r in crossings if r.get(key) is not None], dtype=float)
    if not len(v):
        return []
    q = np.percentile(v, [5, 50, 95])
    return [f"{title}: p5 {q[0]:+.2f}, median {q[1]:+.2f}, p95 {q[2]:+.2f}; within +-{within_s:g} s: "
            f"{int(np.sum(np.abs(v) <= within_s))} of {len(v)}{tail}"]


def report(crossings: list[dict[str, Any]], baseline: list[dict[str, Any]], args: argparse.Namespace,
           wall_s: float) -> str:
    outcomes: dict[str, int] = {}
    for r in crossings:
        outcomes[r["record"]["outcome"]] = outcomes.get(r["record"]["outcome"], 0) + 1
    contacts = [r for r in crossings if r["record"]["outcome"] == "unsafe" and "person" in r["record"]["reason"]]
    dists = np.array([r["record"]["min_person_distance_m"] for r in crossings
                      if r["record"]["min_person_distance_m"] is not None], dtype=float)
    lat_max = np.array([r["latency_ms_max"] for r in crossings if r["latency_ms_max"] is not None], dtype=float)
    lat_p50 = np.array([r["latency_ms_p50"] for r in crossings if r["latency_ms_p50"] is not None], dtype=float)
    lines = [f"crossings: {len(crossings)} on {MAP.stem} (sensor {args.sensor}, speedup {args.speedup:g}, "
             f"seed {args.seed}), {wall_s / 60:.1f} min wall",
             "outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())),
             f"contacts with the person: {len(contacts)}"]
    for r in contacts:
        lines.append(f"  crossing {r['crossing']['index']}: {r['record']['reason']} ({r['record']['folder']})")
    if len(dists):
        q = np.percentile(dists, [0, 5, 25, 50])
        lines.append(f"least distance, vehicle centre to the person's surface (m): min {q[0]:.2f}, p5 {q[1]:.2f}, "
                     f"p25 {q[2]:.2f}, median {q[3]:.2f} (n {len(dists)})")
    lines += _spread(crossings, "realised_offset_s", 2.0, "timing as flown (person at the crossing point minus "
                     "the vehicle's closest passage, s)", "")
    lines += _spread(crossings, "start_lag_s", 0.5, "the walks' clock: 1 m along the way after the takeoff, "
                     "against the calibration flight (s)", " (later: slowed for the person already)")
    if len(lat_max):
        lines.append(f"reaction latency (scan arrival to braking decision, wall ms) over {len(lat_max)} crossings "
                     f"with a braking onset: median of medians {np.median(lat_p50):.1f}, p95 of maxima "
                     f"{np.percentile(lat_max, 95):.1f}, worst {lat_max.max():.1f}")
    if baseline:
        for place in sorted({b["place"] for b in baseline}):
            on = [b["record"]["duration_s"] for b in baseline if b["place"] == place and b["sensing"]
                  and b["record"]["outcome"] == "completed"]
            off = [b["record"]["duration_s"] for b in baseline if b["place"] == place and not b["sensing"]
                   and b["record"]["outcome"] == "completed"]
            if on and off:
                lines.append(f"nobody there, {place}: {np.mean(on):.2f} s with sensing, {np.mean(off):.2f} s "
                             f"without ({100 * (np.mean(on) / np.mean(off) - 1):+.1f} %, n {len(on)}/{len(off)})")
            else:
                lines.append(f"nobody there, {place}: not all flights completed ({len(on)} with, {len(off)} without)")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--crossings", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--speedup", type=float, default=1.0)
    p.add_argument("--sensor", choices=("depth", "lidar360"), default="depth")
    p.add_argument("--baseline", type=int, default=0, help="flights per place with and without sensing, nobody there")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--instance0", type=int, default=INSTANCE0,
                   help="worker w flies on SITL instance instance0 + w (two benches at once: 170 and 180)")
    p.add_argument("--start", type=int, default=0,
                   help="the first index of the draw: --crossings 100 --start 100 flies indices 100-199 (one "
                        "half of a 200-crossing run on a second bench; --merge reports the halves together)")
    p.add_argument("--calibrate", action=argparse.BooleanOptionalAction, default=True,
                   help="first fly each place once with nobody there and time the walks from the measured passage")
    p.add_argument("--only", default="", help="fly only these crossing indices of the draw (e.g. 4,8,10: a replay)")
    p.add_argument("--merge", type=Path, nargs="+", default=None,
                   help="fly nothing: report the crossings of these result .json files together (wall time: "
                        "the sum of theirs)")
    p.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "crossings",
                   help="the missions' folders (logs, tracks)")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results", help="where the report goes")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.merge:
        return merge(args)
    args.work.mkdir(parents=True, exist_ok=True)
    home = home_of(MAP)
    plans = outbound_plans(home.room_map)
    # always named: without a world (the baseline flights, nobody there) the SITL's default is no sensor at all
    sitl_args = ("--sensor", args.sensor)
    indices = [int(i) for i in args.only.split(",") if i.strip()] or list(range(args.start,
                                                                                args.start + args.crossings))
    calibration = None
    if args.calibrate:
        cal_jobs: list[Any] = [lambda inst, pl=pl: fly_plain(pl, 0, home, inst, args.work / "calibration",
                                                            args.speedup, True, sitl_args) for pl in sorted(plans)]
        run_pool(cal_jobs, args.workers, args.instance0)
        calibration = Calibration.from_folders(
            {pl: args.work / "calibration" / f"baseline-{pl}-sensing-0" for pl in plans}, home.room_map)
        print(f"  calibrated: {', '.join(sorted(calibration.tracks))} (of {', '.join(sorted(plans))})", flush=True)
    drawn = [draw_crossing(i, args.seed, home.room_map, plans, calibration) for i in indices]
    t0 = time.monotonic()
    stem = (f"crossings-{args.sensor}-s{args.seed}-n{args.crossings}" if not args.only
            else f"crossings-{args.sensor}-s{args.seed}-only-{'-'.join(map(str, indices))}")
    if args.start and not args.only:
        stem += f"-from{args.start}"

    def on_sigterm(*_: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_sigterm)
    jobs: list[Any] = [lambda inst, c=c: fly_crossing(c, home, inst, args.work, args.speedup, sitl_args,
                                                     np.asarray(c.point_xy_m), calibration)
                       for c in drawn]
    try:
        crossings = run_pool(jobs, args.workers, args.instance0)
    except Interrupted as stopped:  # the report of what was flown, named for it; no baseline
        args.crossings = len(stopped.done)
        write_result(args, f"{stem}-stopped-after-{len(stopped.done)}", stopped.done, [], time.monotonic() - t0)
        return 130
    base_jobs: list[Any] = [lambda inst, pl=pl, k=k, on=on: fly_plain(pl, k, home, inst, args.work, args.speedup,
                                                                       on, sitl_args)
                            for pl in sorted(plans) for k in range(args.baseline) for on in (True, False)]
    baseline = run_pool(base_jobs, args.workers, args.instance0) if base_jobs else []
    wall = time.monotonic() - t0
    write_result(args, stem, crossings, baseline, wall)
    return 0


def write_result(args: argparse.Namespace, stem: str, crossings: list[dict[str, Any]],
                 baseline: list[dict[str, Any]], wall_s: float) -> None:
    text = report(crossings, baseline, args, wall_s)
    (args.out / f"{stem}.json").write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                                         "wall_s": wall_s, "crossings": crossings,
                                                         "baseline": baseline}, indent=1))
    (args.out / f"{stem}.txt").write_text(text)
    print(text, end="")


def merge(args: argparse.Namespace) -> int:
    """One report over the crossings of several runs of the same draw (seed, sensor and speed-up must
    agree; an index flown twice is an error)."""
    runs = [json.loads(path.read_text()) for path in args.merge]
    for key in ("seed", "sensor", "speedup"):
        values = {r["args"][key] for r in runs}
        if len(values) != 1:
            print(f"crossings.py: --merge: the runs differ in {key}: {sorted(values)}", file=sys.stderr)
            return 2
        setattr(args, key, type(getattr(args, key))(values.pop()))
    crossings = [c for r in runs for c in r["crossings"]]
    indices = [c["crossing"]["index"] for c in crossings]
    if len(set(indices)) != len(indices):
        print("crossings.py: --merge: a crossing index appears in more than one run", file=sys.stderr)
        return 2
    crossings.sort(key=lambda c: c["crossing"]["index"])
    wall = sum(float(r.get("wall_s", 0.0)) for r in runs)
    args.crossings = len(crossings)
    write_result(args, f"crossings-{args.sensor}-s{args.seed}-n{len(crossings)}", crossings,
                 [b for r in runs for b in r["baseline"]], wall)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
