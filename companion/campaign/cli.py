"""``companion campaign``: fly random missions in random homes; ``companion campaign replay SEED``: one again.

::

  companion campaign [--homes N] [--seed S] [--workers W] [--base-instance N] [--speedup S]
                     [--person-speedup S] [--mission-timeout S] [--out DIR] [--json FILE] [--report DIR]
                     [--ray ADDRESS]
  companion campaign replay SEED [--instance N] [--speedup S] [--mission-timeout S] [--out DIR] [--json FILE]

Exit status: 0 when no mission was unsafe, 1 when one was, 2 for bad input (one line on stderr).
docs/campaign.md describes the distribution, the outcomes and the report.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from .draw import mission_seed
from .pool import PoolError, check_instances, fly_one, run_pool
from .ray_pool import RayMissingError
from .report import CampaignInfo, write_json, write_report
from .runner import MissionRecord

EXIT_OK, EXIT_UNSAFE, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _whole(minimum: int) -> Callable[[str], int]:
    """An argparse type: a whole number >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number (got {text!r})") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum} (got {value})")
        return value

    return parse


_positive_int, _int = _whole(1), _whole(0)


def _speedup(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number (got {text!r})") from None
    if not 0.1 <= value <= 50.0:
        raise argparse.ArgumentTypeError(f"must be 0.1..50 (got {value:g})")
    return value


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speedup", type=_speedup, default=1.0, help="SITL simulated seconds per wall second")
    p.add_argument("--mission-timeout", type=_positive_int, default=300, metavar="S",
                   help="wall seconds one companion run may take (default 300)")
    p.add_argument("--out", metavar="DIR", help="mission folders (default: the report folder, else a temp dir)")
    p.add_argument("--json", metavar="FILE", help="write the results as JSON")


def _campaign_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="companion campaign", description="Random missions in random homes, flown against the "
                "SITL, classified completed / aborted_safe / unsafe (docs/campaign.md)")
    p.add_argument("--homes", type=_positive_int, default=10, help="missions (one home each)")
    p.add_argument("--seed", type=_int, default=0, help="campaign seed")
    p.add_argument("--workers", type=_positive_int, default=1, help="SITL instances flying at once")
    p.add_argument("--base-instance", type=_int, default=300, metavar="N", help="first SITL instance")
    p.add_argument("--report", metavar="DIR", help="write report.md and clearance.png here")
    p.add_argument("--ray", metavar="ADDRESS", help="run the missions as tasks of the Ray cluster at ADDRESS "
                   "('local': start one here); needs the ray extra")
    p.add_argument("--person-speedup", type=_speedup, default=None, metavar="S",
                   help="missions with a person fly at this speed-up instead of --speedup (the companion's "
                        "reaction takes wall time, which counts S times over in simulated time)")
    _common(p)
    return p


def _replay_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="companion campaign replay", description="Fly one campaign mission again from its seed")
    p.add_argument("seed", type=_int, help="the mission's seed (the report's seed column)")
    p.add_argument("--instance", type=_int, default=300, help="SITL instance")
    _common(p)
    return p


class UsageError(ValueError):
    pass


def _writable_file(path: str, option: str) -> Path:
    target = Path(path)
    try:
        with open(target, "a"):
            pass
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot write: {exc.strerror}") from None
    return target


def _folder(path: str, option: str) -> Path:
    target = Path(path)
    try:
        target.mkdir(parents=True, exist_ok=True)
        probe = target / ".campaign-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot write there: {exc.strerror}") from None
    return target


def _line(record: MissionRecord, done: int, total: int) -> str:
    clearance = "-" if record.min_clearance_m is None else f"{record.min_clearance_m:.2f} m"
    return (f"[{done}/{total}] {record.seed} {record.home} -> {record.place} "
            f"({' '.join(record.faults) or 'no fault'}{', person' if record.person else ''}): {record.outcome}: "
            f"{record.reason} (clearance {clearance}, {record.duration_s:.1f} s simulated, {record.wall_s:.0f} s)")


def main(argv: list[str]) -> int:
    try:
        if argv and argv[0] == "replay":
            args = _replay_parser().parse_args(argv[1:])
        else:
            args = _campaign_parser().parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or one line of bad input (2)
        return int(exc.code or 0)
    try:
        if argv and argv[0] == "replay":
            return _replay(args)
        return _campaign(args)
    except (UsageError, PoolError, RayMissingError) as exc:
        print(f"companion campaign: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("companion campaign: interrupted", file=sys.stderr)
        return 130


def _campaign(args: argparse.Namespace) -> int:
    check_instances(args.base_instance, args.workers)
    json_path = _writable_file(args.json, "--json") if args.json else None
    report_dir = _folder(args.report, "--report") if args.report else None
    out = _folder(args.out, "--out") if args.out else (report_dir / "missions" if report_dir else
                                                        Path(tempfile.mkdtemp(prefix="campaign-")))
    out.mkdir(parents=True, exist_ok=True)
    seeds = [mission_seed(args.seed, i) for i in range(args.homes)]
    people = "" if args.person_speedup is None else f" ({args.person_speedup:g} with a person)"
    print(f"companion campaign: {args.homes} missions, seed {args.seed}, {args.workers} workers from instance "
          f"{args.base_instance}, speed-up {args.speedup:g}{people}; mission folders in {out}", flush=True)
    started = time.monotonic()
    stop = threading.Event()
    records: list[MissionRecord] = []
    if args.ray is not None:
        from .ray_pool import run_ray

        stream = run_ray(seeds, out, args.ray, args.workers, args.base_instance, args.speedup,
                         float(args.mission_timeout), args.person_speedup)
    else:
        stream = run_pool(seeds, out, args.workers, args.base_instance, args.speedup, float(args.mission_timeout),
                          stop, person_speedup=args.person_speedup)
    try:
        for record in stream:
            records.append(record)
            print(_line(record, len(records), len(seeds)), flush=True)
    finally:
        stop.set()
    info = CampaignInfo("companion campaign " + shlex.join(sys.argv[2:] if sys.argv[1:2] == ["campaign"]
                                                           else sys.argv[1:]), args.seed, args.homes,
                        args.workers, args.speedup, time.monotonic() - started)
    return _finish(records, info, json_path, report_dir)


def _finish(records: list[MissionRecord], info: CampaignInfo, json_path: Path | None,
            report_dir: Path | None) -> int:
    if json_path is not None:
        write_json(json_path, records, info)
    if report_dir is not None:
        path = write_report(report_dir, records, info)
        print(f"companion campaign: report {path}")
    counts = {o: sum(r.outcome == o for r in records) for o in ("completed", "aborted_safe", "unsafe")}
    print(f"companion campaign: {len(records)} missions in {info.wall_s:.0f} s: " +
          ", ".join(f"{n} {o}" for o, n in counts.items()))
    return EXIT_UNSAFE if counts["unsafe"] else EXIT_OK


def _replay(args: argparse.Namespace) -> int:
    check_instances(args.instance, 1)
    json_path = _writable_file(args.json, "--json") if args.json else None
    out = _folder(args.out, "--out") if args.out else Path(tempfile.mkdtemp(prefix="campaign-replay-"))
    started = time.monotonic()
    record = fly_one(args.seed, args.instance, out, args.speedup, float(args.mission_timeout))
    print(_line(record, 1, 1), flush=True)
    print(f"companion campaign replay: mission folder {record.folder}")
    info = CampaignInfo(f"companion campaign replay {args.seed} --speedup {args.speedup:g}", args.seed, 1, 1,
                        args.speedup, time.monotonic() - started)
    return _finish([record], info, json_path, None)
