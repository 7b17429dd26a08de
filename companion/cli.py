"""``companion``: fly one mission, run the daemon, attach the console, read a flight report.

::

  companion fly --config FILE --map MAP --to PLACE|X,Y,Z [--connect URL] [--dialect px4|ardupilot]
                [--origin X,Y,Z] [--summary FILE] [--console]
  companion run --config FILE [--map MAP]
  companion console [--socket PATH]
  companion report LOG_DIR
  companion teach NAME [--z-m Z] [--replace] [--socket PATH]
  companion frame check [--landmark NAME] [--tolerance-m M] [--socket PATH]
  companion token [--config FILE] [--rotate]
  companion campaign [--homes N] [--seed S] [--workers W] [--json FILE] [--report DIR] | replay SEED

Exit status of ``fly``: 0 completed, 1 aborted by a failsafe (or the operator), 2 bad input or refused
before arming (nothing armed). Every error is one line on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
import threading
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any

from companion import sdnotify
from companion.autopilot_clock import AutopilotClock
from companion.clock import Clock, MonotonicClock
from companion.command_gate import GatedHandler, TokenBucket
from companion.config import Config, ConfigError, load_config
from companion.control import ControlError, ControlServer
from companion.dialects import DialectError, detect_dialect, make_dialect
from companion.executor import EXIT_BAD_INPUT, Executor, Outcome
from companion.flightlog import EventLog, flight_dir_name, write_json
from companion.link import MavLink, connect, load_signing_key
from companion.mqtt.bridge import MqttBridge, MqttError, start_for_daemon
from companion.summary_table import print_summary, summary_file_rows
from companion.supervisor import MISSION_STALL_S, supervise
from companion.telemetry import Telemetry
from companion.transport import LinkError
from companion.web.auth import TokenError
from companion.web.errors import WebError
from mission.errors import MapError, MissionError
from mission.roommap import load_map

log = logging.getLogger("companion")
DEFAULT_CONFIG = "config/companion.yaml"


class UsageError(Exception):
    pass


def _parse_xyz(text: str, what: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise UsageError(f"{what}: expected X,Y,Z in metres (got {text!r})") from None
    if len(values) != 3:
        raise UsageError(f"{what}: expected X,Y,Z in metres (got {text!r})")
    return values  # type: ignore[return-value]


CLOCKS = ("wall", "autopilot")
CLOCK_HELP = ("time line of every rate, deadline and failsafe timer: wall (default; the only choice on a real "
              "flight controller) or autopilot (the FC's time_boot_ms: a SITL at --speedup N; "
              "docs/simulated-time.md)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="companion", description="Indoor assistant-drone companion daemon")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)
    fly = sub.add_parser("fly", help="fly one mission: dock -> place -> dock")
    fly.add_argument("--config", default=DEFAULT_CONFIG)
    fly.add_argument("--map", required=True)
    fly.add_argument("--to", required=True, metavar="PLACE|X,Y,Z")
    fly.add_argument("--connect", metavar="URL")
    fly.add_argument("--dialect", choices=("px4", "ardupilot"))
    fly.add_argument("--origin", metavar="X,Y,Z", help="pin the room position of the FC's local origin")
    fly.add_argument("--summary", metavar="FILE")
    fly.add_argument("--console", action="store_true", help="draw the mission console while flying")
    fly.add_argument("--clock", choices=CLOCKS, default="wall", help=CLOCK_HELP)
    run = sub.add_parser("run", help="the daemon: connect, serve the control socket, fly goto requests")
    run.add_argument("--config", default=DEFAULT_CONFIG)
    run.add_argument("--map", help="room map (default: mission.map in the config)")
    run.add_argument("--clock", choices=CLOCKS, default="wall", help=CLOCK_HELP)
    con = sub.add_parser("console", help="attach the console to a running daemon", add_help=False)
    con.add_argument("rest", nargs=argparse.REMAINDER)
    rep = sub.add_parser("report", help="flight report of a log folder", add_help=False)
    rep.add_argument("rest", nargs=argparse.REMAINDER)
    for name, text in (("teach", "store where the drone is now as a place (daemon)"),
                       ("frame", "frame check: is the map where the drone says it is (daemon)"),
                       ("campaign", "random missions in random homes against the SITL (docs/campaign.md)")):
        sub.add_parser(name, help=text, add_help=False).add_argument("rest", nargs=argparse.REMAINDER)
    tok = sub.add_parser("token", help="print the household token of the web page (docs/web.md)")
    tok.add_argument("--config", default=DEFAULT_CONFIG)
    tok.add_argument("--rotate", action="store_true", help="replace it: the old token stops working at once")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("console", "report"):
        module = _optional_module(f"companion.{argv[0]}")
        if module is None:
            print(f"companion {argv[0]}: the companion.{argv[0]} module is not installed", file=sys.stderr)
            return EXIT_BAD_INPUT
        return int(module.main(argv[1:]))
    if argv and argv[0] == "campaign":
        from companion.campaign.cli import main as campaign_main

        return campaign_main(argv[1:])
    if argv and argv[0] in ("teach", "frame"):
        from companion.ground_cli import main as ground_main

        return ground_main(argv)
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        if args.command == "fly":
            return _fly(args)
        if args.command == "token":
            from companion.web.daemon import print_token

            return print_token(load_config(args.config), args.rotate)
        return _run(args)
    except (ConfigError, MapError, MissionError, LinkError, DialectError, ControlError, UsageError,
            TokenError, WebError, MqttError) as exc:
        print(f"companion {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _optional_module(name: str) -> ModuleType | None:
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:
            return None
        raise


def _configure(args: argparse.Namespace) -> Config:
    cfg = load_config(args.config)
    link = cfg.link
    if getattr(args, "connect", None):
        link = replace(link, connect=args.connect)
    if getattr(args, "dialect", None):
        link = replace(link, dialect=args.dialect)
    return replace(cfg, link=link)


class _Session:
    """A connected link + telemetry + dialect + executor + control socket (shared by fly and run)."""

    def __init__(self, cfg: Config, map_path: str, origin: tuple[float, float, float] | None,
                 clock: str = "wall"):
        self.cfg = cfg
        # the interpreter lock changes hands at least this often: a setpoint due while the mission, link or
        # web thread runs Python waits for it at most about this long (docs/companion.md, config keys)
        sys.setswitchinterval(cfg.setpoints.gil_switch_interval_ms / 1000.0)
        autopilot_clock = AutopilotClock() if clock == "autopilot" else None
        self.clock: Clock = autopilot_clock or MonotonicClock()
        self.stop = threading.Event()
        self.room_map = load_map(map_path, cfg.safety.safety_profile)
        self.map_path = map_path
        key = load_signing_key(cfg.link.signing_key) if cfg.link.signing_key else None
        self.link: MavLink = connect(cfg.link.connect, clock=self.clock, signing_key=key,
                                     system_id=cfg.link.system_id, component_id=cfg.link.component_id)
        if autopilot_clock is not None:
            self.link.add_listener(autopilot_clock.on_link_message)
        self.events = EventLog(self.clock)
        self.telemetry = Telemetry(self.link)
        self.origin = origin
        self.executor: Executor | None = None
        self.server: ControlServer | None = None
        self.sensor_link: MavLink | None = None
        # commands per source (control socket, web page, MQTT: command_gate), on the wall clock whatever the
        # flight's clock: the people and programs that send them live in real time, also beside a fast SITL
        self.limiter = TokenBucket(MonotonicClock())
        self.web: Any = None  # companion.web.server.WebServer while `run` serves the page
        self.mqtt: MqttBridge | None = None

    def open(self) -> None:
        self.link.start()
        self.events.emit("link", f"listening on {self.cfg.link.connect}")
        if not self.link.wait_heartbeat(self.cfg.link.connect_timeout_s):
            stats = self.link.stats()
            extra = f" ({stats.last_error})" if stats.last_error else ""
            raise LinkError(f"{self.cfg.link.connect}: no autopilot heartbeat within "
                            f"{self.cfg.link.connect_timeout_s:g} s{extra}")
        if self.cfg.link.dialect == "auto":
            dialect = detect_dialect(self.link.autopilot)
        else:
            dialect = make_dialect(self.cfg.link.dialect)
            if self.link.autopilot not in (None, dialect.autopilot_id):
                self.events.emit("link", f"warning: dialect {dialect.name} but the HEARTBEAT says autopilot "
                                 f"{self.link.autopilot}")
        self.telemetry.mode_namer = dialect.mode_name
        self.events.emit("link", f"connected to system {self.link.target_system} ({dialect.name})",
                         dialect=dialect.name, autopilot=self.link.autopilot)
        def rerequest() -> None:
            self.events.emit("link", "heartbeat back: re-requesting streams")
            dialect.request_streams(self.link)
            if self.executor is not None:  # a rebooted flight controller has a new local origin
                self.executor.forget_alignment()

        self.link.on_reconnect(rerequest)
        self.executor = Executor(self.cfg, self.link, self.telemetry, dialect, self.room_map, self.map_path,
                                 self.events, self.clock, stop=self.stop, origin_m=self.origin,
                                 notify=sdnotify.status)
        self._wire_sensing(self.executor)
        self.server = ControlServer(self.cfg.control_socket_path(),
                                    GatedHandler(self.executor, "control", self.limiter, self.events))
        self.server.start()
        self.events.emit("link", f"control socket {self.server.path}")

    def _wire_sensing(self, executor: Executor) -> None:
        """Sensing on: every autopilot message to the perception; the optional extra sensor input too,
        its sensor messages forwarded to the flight controller."""
        rt = executor.sensing
        if rt is None:
            return
        self.telemetry.add_listener(rt.on_message)
        url = self.cfg.sensing.connect
        if url is None:
            self.events.emit("sensing", "sensing on: obstacle scans from the autopilot link")
            return
        self.sensor_link = connect(url, clock=self.clock, system_id=self.cfg.link.system_id,
                                   component_id=self.cfg.link.component_id)
        self.sensor_link.add_listener(rt.on_input_message)
        rt.forward_to(self.link.send)
        self.sensor_link.start()
        forward = "forwarded to the flight controller" if self.cfg.sensing.forward else "not forwarded"
        self.events.emit("sensing", f"sensing on: obstacle scans from the autopilot link and {url} ({forward})")

    def open_web(self) -> None:
        """The household's page (``web.listen``; off when null), behind its own gate on the same limiter."""
        from companion.web.daemon import start_web

        executor = self.executor
        assert executor is not None
        self.web = start_web(self.cfg, executor, lambda: executor.room_map, self.limiter, self.events)
        if self.web is not None:
            self.events.emit("link", f"web page {self.web.url}")

    def start_flight_logs(self, place: str) -> Path:
        log_dir = Path(self.cfg.logs.dir) / flight_dir_name(self.room_map.name, place)
        log_dir.mkdir(parents=True, exist_ok=True)
        self.events.open(log_dir / "events.jsonl")
        self.link.set_tlog(log_dir / "flight.tlog")
        return log_dir

    def close(self) -> None:
        if self.mqtt is not None:
            self.mqtt.close()
        if self.web is not None:
            self.web.close()
        if self.server is not None:
            self.server.close()
        if self.executor is not None:
            self.executor.streamer.stop()
        if self.sensor_link is not None:
            self.sensor_link.close()
        self.link.close()
        self.events.close()


def _install_signals(stop: threading.Event) -> None:
    def handler(signum: int, _frame: Any) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGHUP: the terminal was closed
        signal.signal(sig, handler)


def _fly(args: argparse.Namespace) -> int:
    cfg = _configure(args)
    origin = _parse_xyz(args.origin, "--origin") if args.origin else None
    console = _optional_module("companion.console") if args.console else None
    if args.console and console is None:
        raise UsageError("--console: the companion.console module is not installed")
    session = _Session(cfg, args.map, origin, args.clock)
    session.room_map.resolve(args.to)  # bad place -> one line, exit 2, before any connection
    _install_signals(session.stop)
    try:
        log_dir = session.start_flight_logs(args.to)
        session.events.emit("state", f"companion fly --map {args.map} --to {args.to}", state="connecting")
        try:
            session.open()
        except (LinkError, DialectError, ControlError) as exc:  # refused before anything was armed
            session.events.emit("error", f"refused: {exc}")
            refused = {"result": "refused", "exit_reason": str(exc), "exit_code": EXIT_BAD_INPUT,
                       "map": session.room_map.name, "map_path": args.map, "place": args.to,
                       "dialect": cfg.link.dialect, "log_dir": str(log_dir)}
            write_json(log_dir / "summary.json", refused)
            if args.summary:
                write_json(args.summary, refused)
            raise
        assert session.executor is not None
        executor = session.executor
        result: list[Outcome] = []
        worker = threading.Thread(target=lambda: result.append(executor.fly(args.to, log_dir)),
                                  name="mission", daemon=True)
        worker.start()
        if console is not None and session.server is not None:
            done = threading.Event()

            def watch() -> None:
                worker.join()
                done.set()

            threading.Thread(target=watch, daemon=True).start()
            console.run_attached(session.server.path, done)
        while worker.is_alive():
            worker.join(timeout=0.5)
        if not result:
            print(f"companion fly: mission thread died (see {log_dir}/events.jsonl)", file=sys.stderr)
            return 1
        outcome = result[0]
        summary = dict(outcome.summary)
        summary["log_dir"] = str(log_dir)
        write_json(log_dir / "summary.json", summary)
        if args.summary:
            write_json(args.summary, summary)
        stream = sys.stdout if outcome.exit_code == 0 else sys.stderr
        if console is None:  # the console already showed the mission; a plain run ends with the table
            print_summary(summary_file_rows(summary), f"flight {log_dir.name}", file=sys.stdout)
        print(f"companion fly: {outcome.result.value}: {outcome.reason} (logs {log_dir})", file=stream)
        return outcome.exit_code
    finally:
        session.close()


GATE_RECORD_WAIT_S = 2.0  # the command gate writes its record right after the executor took the goto


def _warm_up_planner(session: _Session) -> None:
    """Load the planner's compiled kernels now, not when the first mission plans (daemon only)."""
    from companion.planning import warm_up

    took = warm_up(session.room_map, session.cfg.planner, session.cfg.safety.safety_profile)
    if took is not None:
        session.events.emit("plan", f"planner ready (compiled kernels loaded in {took:.2f} s)")


def _run(args: argparse.Namespace) -> int:
    cfg = _configure(args)
    map_path = args.map or cfg.mission.map
    if not map_path:
        raise UsageError(f"{args.config}: mission.map: a room map is required for `companion run`")
    session = _Session(cfg, map_path, None, args.clock)
    _install_signals(session.stop)
    # systemd's watchdog runs from the start; connecting may wait up to connect_timeout_s for a heartbeat
    grace_s = cfg.link.connect_timeout_s + 15.0
    watchdog = sdnotify.Watchdog(startup_grace_s=grace_s).start()
    try:
        session.open()
        session.open_web()
        assert session.executor is not None
        executor = session.executor
        session.mqtt = start_for_daemon(cfg.mqtt, executor, lambda: executor.room_map, session.limiter,
                                        session.events)
        threading.Thread(target=_warm_up_planner, args=(session,), name="planner-warm-up", daemon=True).start()
        sdnotify.ready()
        while not session.stop.is_set():
            watchdog.kick()
            goto = executor.next_goto(0.5)
            if goto is None:
                continue
            place, asked = goto.place, goto.source
            if goto.logged is not None:  # the gate's record of this goto goes to the idle log, before this one
                goto.logged.wait(GATE_RECORD_WAIT_S)
            log_dir = session.start_flight_logs(place)
            if asked is not None:
                session.events.emit("command", f"mission asked by {asked}: goto {place}", source=asked, cmd="goto")
            result: list[Outcome] = []
            worker = threading.Thread(target=lambda p=place, d=log_dir, r=result: r.append(executor.fly(p, d)),
                                      name="mission", daemon=True)
            worker.start()
            # feed the watchdog only while the mission's own loop makes progress: a stalled mission
            # thread stops the pings and systemd restarts the service
            supervise(worker, executor.liveness, watchdog, stall_s=MISSION_STALL_S)
            if result:
                write_json(log_dir / "summary.json", {**result[0].summary, "log_dir": str(log_dir)})
            session.link.set_tlog(None)
            executor.idle()
        sdnotify.stopping()
        return 0
    finally:
        watchdog.stop()
        session.close()
