"""The one-command demo (``make demo`` = ``python -m companion.demo``).

Starts the bundled SITL with the apartment map on a free instance, flies dock -> armchair -> dock with
``companion fly ... --console`` (the console only when stdout is a terminal), prints the flight summary,
writes the report's plots and says where the logs and plots are. It stops everything it started, also
on Ctrl-C, ``kill`` (SIGTERM) and a closed terminal (SIGHUP): the first such signal asks the companion to
stop (it lands the vehicle), a second one or a deadline kills it; the SITL runs in its own process group and
is always killed at the end.

``--short`` (for tests and quick looks): a lighter planner budget, a short hover and a nearby target.
``--speedup S``: the SITL runs S times faster than real time and the companion on its clock (``--clock
autopilot``), so the same mission flies in 1/S of the wall time (the console shows simulated time).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MAP = ROOT / "config" / "rooms" / "apartment.yaml"
DEFAULT_CONFIG = ROOT / "config" / "companion.yaml"
SITL_READY = "sitl-sim: ready"
SHORT_TARGET = "0.9,5.8,1.0"  # 1.7 m south of the dock, in the open: a quick hop
SHORT_OVERRIDES: dict[str, dict[str, Any]] = {"planner": {"iterations": 150, "hs_iterations": 30},
                                              "mission": {"hover_s": 1.0}}


class DemoError(Exception):
    """Something the demo could not do; one line for the user."""


def ports(instance: int) -> tuple[int, ...]:
    """UDP ports an instance uses on 127.0.0.1: companion API 14540+N, SITL API 14580+N, SITL GCS 18570+N."""
    return 14540 + instance, 14580 + instance, 18570 + instance


def port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_instance(candidates: range) -> int:
    for n in candidates:
        if all(port_free(p) for p in ports(n)):
            return n
    raise DemoError(f"no free SITL instance in {candidates.start}..{candidates.stop - 1} (UDP ports busy)")


def demo_config(base: Path, overrides: dict[str, dict[str, Any]], out: Path) -> Path:
    """``base`` with ``overrides`` merged per section, written to ``out``."""
    data = yaml.safe_load(base.read_text()) or {}
    for section, values in overrides.items():
        data.setdefault(section, {}).update(values)
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


@dataclass
class Child:
    """A process we started; ``group`` when it leads its own process group."""

    name: str
    proc: subprocess.Popen[bytes]
    group: bool

    def alive(self) -> bool:
        return self.proc.poll() is None

    def signal(self, sig: int) -> None:
        try:
            if self.group:
                os.killpg(self.proc.pid, sig)
            else:
                self.proc.send_signal(sig)
        except (ProcessLookupError, PermissionError):
            pass

    def stop(self, grace_s: float = 5.0) -> None:
        if self.alive():
            self.signal(signal.SIGTERM)
            try:
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                pass
        if self.group or self.alive():
            self.signal(signal.SIGKILL)  # the whole group: no strays
        try:
            self.proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            pass


def start_sitl(map_path: Path, instance: int, log_path: Path, deadline_s: float = 30.0,
               extra: tuple[str, ...] = ()) -> Child:
    log_file = open(log_path, "wb")  # noqa: SIM115 - the child owns it; closed below
    try:
        proc = subprocess.Popen([sys.executable, "-m", "sitl_sim", "--map", str(map_path), "--instance",
                                 str(instance), *extra], cwd=ROOT, stdin=subprocess.DEVNULL,
                                stdout=log_file, stderr=subprocess.STDOUT, start_new_session=True)
    finally:
        log_file.close()
    child = Child("sitl", proc, group=True)
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if SITL_READY in log_path.read_text(errors="replace"):
            return child
        if not child.alive():
            tail = log_path.read_text(errors="replace").strip().splitlines()[-1:] or ["(no output)"]
            raise DemoError(f"the SITL exited with status {proc.returncode}: {tail[0]}")
        time.sleep(0.05)
    child.stop()
    raise DemoError(f"the SITL did not report ready within {deadline_s:g} s (log {log_path})")


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def say(text: str, *, err: bool = False) -> None:
    """Print a demo line; a terminal that was closed (SIGHUP, EIO) must not stop the clean-up."""
    try:
        print(text, file=sys.stderr if err else sys.stdout, flush=True)
    except (OSError, ValueError):
        pass


class Interrupts:
    """Counts SIGINT/SIGTERM/SIGHUP instead of dying (or raising KeyboardInterrupt) at random places."""

    def __init__(self) -> None:
        self.count = 0
        self._saved: dict[int, Any] = {}

    def _handler(self, signum: int, _frame: Any) -> None:
        self.count += 1

    def __enter__(self) -> Interrupts:
        for sig in STOP_SIGNALS:
            self._saved[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._saved.items():
            signal.signal(sig, handler)


def supervise(fly: Child, interrupts: Interrupts, timeout_s: float, land_grace_s: float = 60.0,
              term_grace_s: float = 5.0) -> int:
    """Wait for ``companion fly``; forward the first interrupt, kill it on a second or after a deadline."""
    end = time.monotonic() + timeout_s
    forwarded = 0
    kill_at: float | None = None
    while fly.alive():
        now = time.monotonic()
        if interrupts.count > forwarded:
            forwarded = interrupts.count
            if forwarded == 1:
                say("\ndemo: stopping; the companion lands the vehicle (Ctrl-C again to kill it)", err=True)
                fly.signal(signal.SIGINT)
                kill_at = now + land_grace_s
            else:
                kill_at = now
        if now > end and kill_at is None:
            say(f"demo: the flight took longer than {timeout_s:g} s; stopping it", err=True)
            fly.signal(signal.SIGINT)
            kill_at = now + 10.0
        if kill_at is not None and now >= kill_at:
            fly.stop(term_grace_s)
            break
        try:
            fly.proc.wait(0.2)
        except subprocess.TimeoutExpired:
            pass
    return fly.proc.returncode if fly.proc.returncode is not None else 1


@contextmanager
def _workdir() -> Iterator[Path]:
    """Scratch space for the run (config variant, control socket, summary), removed at the end."""
    with tempfile.TemporaryDirectory(prefix="companion-demo-") as d:
        yield Path(d)


def run(args: argparse.Namespace) -> int:
    map_path, config = Path(args.map).resolve(), Path(args.config).resolve()
    for what, p in (("map", map_path), ("config", config)):
        if not p.is_file():
            raise DemoError(f"{what} {p}: no such file")
    console = not args.no_console and sys.stdout.isatty() and sys.stdin.isatty()
    place = args.to or (SHORT_TARGET if args.short else "armchair")
    instance = args.instance if args.instance is not None else free_instance(range(0, 10))
    children: list[Child] = []
    with _workdir() as work, Interrupts() as interrupts:
        try:
            overrides: dict[str, dict[str, Any]] = {key: dict(v) for key, v in
                                                    (SHORT_OVERRIDES if args.short else {}).items()}
            control_socket = work / "control.sock"  # our own: demos side by side do not collide
            overrides["control"] = {"socket": str(control_socket)}
            if args.logs:
                overrides["logs"] = {"dir": str(Path(args.logs).resolve())}
            cfg = demo_config(config, overrides, work / "companion.yaml")
            say(f"demo: starting the SITL (apartment map, instance {instance}) ...")
            logs_root = Path(args.logs).resolve() if args.logs else ROOT / "logs"
            logs_root.mkdir(parents=True, exist_ok=True)
            sitl_log = logs_root / f"sitl-instance-{instance}.log"  # kept: it explains a failed start
            fast = args.speedup != 1.0
            sitl = start_sitl(map_path, instance, sitl_log, extra=("--speedup", f"{args.speedup:g}") if fast else ())
            children.append(sitl)
            summary_path = work / "summary.json"
            cmd = [sys.executable, "-m", "companion", "fly", "--config", str(cfg), "--map", str(map_path),
                   "--to", place, "--connect", f"udpin:127.0.0.1:{14540 + instance}",
                   "--summary", str(summary_path), "--clock", "autopilot" if fast else "wall"]
            if console:
                cmd.append("--console")
            say(f"demo: flying dock -> {place} -> dock" + (" (console: q detaches it)" if console else ""))
            say(f"demo: control socket {control_socket} (companion console --socket {control_socket})")
            # Same process group as us: it owns the terminal for the console and gets Ctrl-C itself.
            fly = Child("companion fly", subprocess.Popen(cmd, cwd=ROOT), group=False)
            children.append(fly)
            code = supervise(fly, interrupts, args.timeout)
            return _finish(code, summary_path, sitl_log, interrupts.count > 0)
        finally:
            for child in reversed(children):
                child.stop()


def _finish(code: int, summary_path: Path, sitl_log: Path, interrupted: bool) -> int:
    try:
        summary = json.loads(summary_path.read_text())
    except (OSError, json.JSONDecodeError):
        tail = sitl_log.read_text(errors="replace").strip().splitlines()[-3:]
        say(f"demo: the flight wrote no summary (companion fly exit {code})"
            + ("; interrupted" if interrupted else ""), err=True)
        for line in tail:
            say(f"  sitl: {line}", err=True)
        return code or 1
    log_dir = summary.get("log_dir")
    if log_dir:
        from . import report

        log_dir = ROOT / log_dir  # relative to where `companion fly` ran (absolute stays absolute)
        plots = log_dir / "plots"
        try:
            report.main([str(log_dir), "--out", str(plots)])
        except OSError:  # the terminal is gone (SIGHUP): the plots are written, the table could not be
            pass
        say(f"demo: logs in {log_dir}\ndemo: plots in {plots}")
        say(f"demo: again with `companion report {log_dir}`")
    else:
        say(json.dumps(summary, indent=2))
    say(f"demo: result {summary.get('result', '?')} (exit {code})")
    return code


def _speedup(text: str) -> float:
    """argparse type of ``--speedup``: a positive number, as the SITL takes it."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number: {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m companion.demo", description=__doc__.split("\n\n")[0])
    parser.add_argument("--short", action="store_true",
                        help=f"quick run: small planner budget, 1 s hover, target {SHORT_TARGET}")
    parser.add_argument("--to", default=None, help="place or X,Y,Z (default armchair)")
    parser.add_argument("--map", default=str(DEFAULT_MAP))
    parser.add_argument("--config", default=str(DEFAULT_CONFIG))
    parser.add_argument("--instance", type=int, default=None, help="SITL instance (default: first free 0..9)")
    parser.add_argument("--logs", default=None, help="flight log folder (default: logs.dir of the config)")
    parser.add_argument("--no-console", action="store_true", help="no live console even on a terminal")
    parser.add_argument("--timeout", type=float, default=600.0, help="give up on the flight after S s")
    parser.add_argument("--speedup", type=_speedup, default=1.0, metavar="S",
                        help="run the SITL S times faster than real time, the companion on its clock "
                             "(default 1: real time)")
    args = parser.parse_args(argv)
    try:
        return run(args)
    except DemoError as exc:
        say(f"demo: {exc}", err=True)
        return 2


if __name__ == "__main__":
    sys.exit(main())
