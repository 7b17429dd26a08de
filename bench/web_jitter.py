"""What the household's page costs the setpoint stream: jitter and CPU while flying, with and without clients.

One ``companion run`` daemon (its page on) flies the SITL (sitl_sim, PX4 dialect, speedup 1) dock -> place
-> dock several times. Flights alternate between two arms, in the same run:

- ``none``: nobody connected to the page;
- ``web``: two WebSocket clients on ``/ws`` (status at 5 Hz and on every state change, every event record),
  one of them doing what the page's script does: ``/api/map`` once, ``/api/plan`` at every state change.

Per flight it takes the streamer's own interval statistics from the flight's ``summary.json``
(|interval - period| p50 and p99) and the daemon's CPU from ``/proc`` between the start of the outbound
leg and the landing. It prints both arms side by side, their medians, the p99 difference and the ratios.

A p99 of one flight (about 600 intervals) moves by milliseconds between flights of the same arm, far more
than the 0.5 ms the target is about. So the bench also pools each arm's intervals over all its flights, from
the flights' .tlog files (every SET_POSITION_TARGET_LOCAL_NED the daemon sent, stamped in microseconds as
it was written to the socket), and gives the pooled p99 difference with a 90 % bootstrap interval that
resamples whole flights of each arm (a flight's intervals are not independent of each other).

    .venv/bin/python bench/web_jitter.py [--rounds 3] [--place armchair] [--instance 110] [--json out.json]
        [--isolate] [--gil-ms 1.0] [--flights-per-sitl 20] [--work DIR]

The SITL's pack does not charge on the dock, so the SITL and the daemon are started afresh every
``--flights-per-sitl`` flights (whole rounds). A flight the daemon refuses (its pre-flight checks) ends the
run there, and what was flown before it is reported.

With ``--isolate`` the daemon runs alone on the first CPU and the SITL and the clients on the others. On a real
drone the phones are elsewhere; on this machine the clients' own Python (their asyncio loop, JSON parsing)
otherwise competes with the daemon for the same two cores, and the bench then measures the clients' CPU as
much as the server's.

Instance 110 (tests/helpers/sitl.py's port arithmetic): UDP 14650, 14690, 18680, 24660, the page on 28110.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.control import request  # noqa: E402

APARTMENT = ROOT / "config" / "rooms" / "apartment.yaml"


def _proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait(cond: Any, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.1)


def _status(sock: str) -> dict[str, Any]:
    try:
        return dict(request(sock, {"cmd": "status"}, 2.0)["status"])
    except (OSError, ValueError, KeyError):
        return {}


def _state(sock: str) -> str:
    return str(_status(sock).get("state", "?"))


class Refused(RuntimeError):
    """The daemon would not fly (its pre-flight checks: a drained pack, a failsafe left active)."""


def _outbound_or_refused(sock: str) -> bool:
    status = _status(sock)
    message = str(status.get("message", ""))
    if status.get("state") == "idle" and message.startswith("refused"):
        raise Refused(message)
    return status.get("state") == "outbound"


class Clients:
    """Two WebSocket clients and a poller, in a thread with its own event loop (a phone and a tablet)."""

    def __init__(self, url: str, token: str):
        self.url = url
        self.token = token
        self.messages = 0
        self.polls = 0
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread = threading.Thread(target=self._main, daemon=True)
        self._ready = threading.Event()

    def __enter__(self) -> Clients:
        self._thread.start()
        self._ready.wait(10)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)

    def _main(self) -> None:
        asyncio.run(self._run())

    async def _run(self) -> None:
        import aiohttp

        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        headers = {"Authorization": f"Bearer {self.token}"}
        async with aiohttp.ClientSession(headers=headers) as session:
            async def listen(page: bool) -> None:
                last_state = None
                async with session.ws_connect(self.url + "ws") as ws:
                    async for msg in ws:
                        self.messages += 1
                        data = json.loads(msg.data)
                        if page and data["type"] == "status" and data["status"]["state"] != last_state:
                            last_state = data["status"]["state"]
                            async with session.get(self.url + "api/plan") as r:  # what app.js does
                                await r.read()
                            self.polls += 1

            async with session.get(self.url + "api/map") as r:  # the page's first load
                await r.read()
            tasks = [asyncio.create_task(listen(True)), asyncio.create_task(listen(False))]
            self._ready.set()
            await self._stop.wait()
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)


PERIOD_S = 0.05  # the daemon's default 20 Hz stream
# The SITL's pack does not charge on the dock: after 22 flights to the armchair it was at 22 % and the daemon
# refused the 23rd (the mission's energy above the 20 % reserve). Twenty flights per pack, then a fresh SITL.
FLIGHTS_PER_PACK = 20
STREAM_GAP_S = 0.5  # a longer gap between two sends is the stream stopped and started again, not an interval


def tlog_interval_errors_ms(tlog: Path) -> list[float]:
    """|interval - period| (ms) between the setpoints the daemon sent, from their .tlog write stamps."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tlog))
    stamps: list[float] = []
    while True:
        msg = log.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=False)
        if msg is None:
            break
        stamps.append(float(msg._timestamp))
    log.close()
    out = []
    for a, b in zip(stamps, stamps[1:], strict=False):
        if b - a <= STREAM_GAP_S:
            out.append(abs(b - a - PERIOD_S) * 1e3)
    return out


def pooled_p99_difference(rows: list[dict[str, Any]], draws: int = 2000, seed: int = 1) -> dict[str, float]:
    """The web arm's pooled p99 minus the none arm's, and a 90 % bootstrap interval over whole flights."""
    import numpy as np

    flights = {arm: [np.asarray(r["interval_errors_ms"]) for r in rows if r["arm"] == arm] for arm in ("none", "web")}

    def p99(fl: list[Any]) -> float:
        return float(np.percentile(np.concatenate(fl), 99))

    rng = np.random.default_rng(seed)
    diffs = [p99([flights["web"][i] for i in rng.integers(0, len(flights["web"]), len(flights["web"]))])
             - p99([flights["none"][i] for i in rng.integers(0, len(flights["none"]), len(flights["none"]))])
             for _ in range(draws)]
    lo, hi = np.percentile(diffs, [5, 95])
    return {"none_p99_ms": p99(flights["none"]), "web_p99_ms": p99(flights["web"]),
            "difference_ms": p99(flights["web"]) - p99(flights["none"]), "ci90_low_ms": float(lo),
            "ci90_high_ms": float(hi), "intervals_none": int(sum(len(f) for f in flights["none"])),
            "intervals_web": int(sum(len(f) for f in flights["web"]))}


def fly_once(sock: str, daemon_pid: int, logs: Path, place: str) -> dict[str, Any]:
    before = set(logs.iterdir()) if logs.exists() else set()
    reply = request(sock, {"cmd": "goto", "place": place})
    if not reply.get("ok"):
        raise RuntimeError(f"goto refused: {reply}")
    _wait(lambda: _outbound_or_refused(sock), 300, "the outbound leg")
    t0, c0 = time.monotonic(), _proc_cpu_s(daemon_pid)
    _wait(lambda: _state(sock) in ("landing", "completed", "aborted", "failed", "idle"), 300, "the landing")
    t1, c1 = time.monotonic(), _proc_cpu_s(daemon_pid)
    _wait(lambda: _state(sock) == "idle", 120, "idle")
    (folder,) = set(logs.iterdir()) - before
    _wait(lambda: (folder / "summary.json").exists(), 30, "summary.json")
    s = json.loads((folder / "summary.json").read_text())
    return {"result": s["result"], "exit_reason": s.get("exit_reason"), "folder": str(folder),
            "p50_ms": s["setpoints"]["interval_error_p50_ms"],
            "p99_ms": s["setpoints"]["interval_error_p99_ms"], "sent": s["setpoints"]["sent"],
            "cpu_pct_of_one_core_while_flying": 100.0 * (c1 - c0) / (t1 - t0), "flying_s": t1 - t0,
            "interval_errors_ms": tlog_interval_errors_ms(folder / "flight.tlog")}


def fly_session(args: argparse.Namespace, tmp: Path, flights: list[tuple[int, str]],
                pin: Any) -> tuple[list[dict[str, Any]], str | None]:
    """One SITL (a full pack) and one daemon; fly ``flights`` (round, arm) in order; stop both. Returns the
    flights flown and, when the daemon refused one (its pre-flight checks), why; the rest are not flown."""
    n = args.instance
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    tmp.mkdir(parents=True, exist_ok=True)
    port = 28000 + n
    cfg = {"link": {"connect": f"udpin:127.0.0.1:{14540 + n}"}, "control": {"socket": str(tmp / "c.sock")},
           "logs": {"dir": str(tmp / "logs")}, "mission": {"hover_s": 1.0},
           "web": {"listen": f"127.0.0.1:{port}", "token_file": str(tmp / "web-token")}}
    if args.gil_ms is not None:
        cfg["setpoints"] = {"gil_switch_interval_ms": args.gil_ms}
    (tmp / "c.yaml").write_text(yaml.safe_dump(cfg))
    sitl_log = open(tmp / "sitl.log", "wb")  # noqa: SIM115
    sitl = subprocess.Popen([sys.executable, "-m", "sitl_sim", "--map", str(APARTMENT), "--instance", str(n),
                             "--gcs-port", str(24550 + n)], stdout=sitl_log, stderr=sitl_log, cwd=ROOT, env=env,
                            start_new_session=True)
    daemon_out = open(tmp / "daemon.out", "wb")  # noqa: SIM115
    daemon = subprocess.Popen([sys.executable, "-m", "companion", "run", "--config", str(tmp / "c.yaml"), "--map",
                               str(APARTMENT)], stdout=daemon_out, stderr=subprocess.STDOUT, cwd=ROOT, env=env,
                              start_new_session=True, preexec_fn=pin)
    rows: list[dict[str, Any]] = []
    refused: str | None = None
    try:
        sock = str(tmp / "c.sock")
        _wait(lambda: os.path.exists(sock) and (tmp / "web-token").exists(), 90, "the daemon")
        _wait(lambda: request(sock, {"cmd": "status"})["status"]["link"]["connected"], 60, "the link")
        token = (tmp / "web-token").read_text().strip()
        url = f"http://127.0.0.1:{port}/"
        for i, arm in flights:
            if arm == "web":
                with Clients(url, token) as clients:
                    row = fly_once(sock, daemon.pid, tmp / "logs", args.place)
                row["ws_messages"], row["polls"] = clients.messages, clients.polls
            else:
                row = fly_once(sock, daemon.pid, tmp / "logs", args.place)
            row["arm"], row["round"] = arm, i
            rows.append(row)
            reason = "" if row["result"] == "completed" else f" ({row['exit_reason']})"
            print(f"round {i} {arm:4s}: {row['result']:9s}{reason} p50 {row['p50_ms']:.3f} ms"
                  f"  p99 {row['p99_ms']:.3f} ms"
                  f"  CPU {row['cpu_pct_of_one_core_while_flying']:.1f} %"
                  + (f"  ({row['ws_messages']} WebSocket messages, {row['polls']} plan requests)"
                     if arm == "web" else ""), flush=True)
    except Refused as exc:
        refused = str(exc)
    finally:
        for p in (daemon, sitl):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in (daemon, sitl):
            try:
                p.wait(60)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        sitl_log.close()
        daemon_out.close()
    return rows, refused


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="flights per arm (alternating)")
    ap.add_argument("--place", default="armchair")
    ap.add_argument("--instance", type=int, default=110)
    ap.add_argument("--json")
    ap.add_argument("--gil-ms", type=float, default=None,
                    help="the daemon's setpoints.gil_switch_interval_ms (default: the product's)")
    ap.add_argument("--isolate", action="store_true",
                    help="the daemon alone on CPU 0; the SITL and the clients (this process) on the others: on a "
                         "real drone the phones are elsewhere, and what is measured is the page's server")
    ap.add_argument("--flights-per-sitl", type=int, default=FLIGHTS_PER_PACK,
                    help="restart the SITL (a full pack) and the daemon after this many flights")
    ap.add_argument("--work", type=Path, default=None,
                    help="keep the daemon's logs and the flights' folders here (default: a temporary folder)")
    args = ap.parse_args()
    # a SIGTERM (kill, timeout) unwinds like Ctrl-C, through the finally below that stops the SITL and daemon
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    daemon_cpus: set[int] | None = None
    if args.isolate:
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) < 2:
            print("web_jitter: --isolate needs two CPUs or more", file=sys.stderr)
            return 2
        daemon_cpus = {cpus[0]}
        os.sched_setaffinity(0, set(cpus[1:]))  # this process (the clients) and the SITL it starts

    def pin() -> None:
        assert daemon_cpus is not None
        os.sched_setaffinity(0, daemon_cpus)

    flights = [(i, arm) for i in range(args.rounds) for arm in (("none", "web") if i % 2 == 0 else ("web", "none"))]
    per_sitl = max(2, args.flights_per_sitl - args.flights_per_sitl % 2)  # whole rounds: the arms stay balanced
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp_text:
        work = Path(tmp_text) if args.work is None else args.work
        for k in range(0, len(flights), per_sitl):
            tmp = work / f"sitl-{k // per_sitl}" if len(flights) > per_sitl else work
            flown, refused = fly_session(args, tmp, flights[k:k + per_sitl], None if daemon_cpus is None else pin)
            rows += flown
            if refused is not None:
                print(f"web_jitter: the daemon refused a flight ({refused}); reporting the {len(rows)} flown "
                      "before it", file=sys.stderr)
                break
    if not all(any(r["arm"] == arm for r in rows) for arm in ("none", "web")):
        print("web_jitter: no flight of one of the arms: nothing to compare", file=sys.stderr)
        return 1

    def med(arm: str, key: str) -> float:
        return statistics.median(r[key] for r in rows if r["arm"] == arm)

    out = {k: {arm: med(arm, k) for arm in ("none", "web")}
           for k in ("p50_ms", "p99_ms", "cpu_pct_of_one_core_while_flying")}
    d99 = out["p99_ms"]["web"] - out["p99_ms"]["none"]
    cpu = out["cpu_pct_of_one_core_while_flying"]
    print(f"median p99: none {out['p99_ms']['none']:.3f} ms, web {out['p99_ms']['web']:.3f} ms "
          f"(difference {d99:+.3f} ms, ratio {out['p99_ms']['web'] / out['p99_ms']['none']:.2f}); "
          f"CPU while flying: none {cpu['none']:.1f} %, web {cpu['web']:.1f} % (ratio {cpu['web'] / cpu['none']:.2f})")
    pooled = pooled_p99_difference(rows)
    print(f"pooled over the flights (.tlog): p99 none {pooled['none_p99_ms']:.3f} ms "
          f"({pooled['intervals_none']} intervals), web {pooled['web_p99_ms']:.3f} ms ({pooled['intervals_web']}); "
          f"difference {pooled['difference_ms']:+.3f} ms, 90 % interval [{pooled['ci90_low_ms']:+.3f}, "
          f"{pooled['ci90_high_ms']:+.3f}] ms")
    met = "met" if pooled["difference_ms"] <= 0.5 else "NOT met"
    print(f"target: the page moves p99 by at most 0.5 ms: pooled {met}"
          f" (the interval's upper end {'within' if pooled['ci90_high_ms'] <= 0.5 else 'beyond'} it); "
          f"median of flights {'met' if d99 <= 0.5 else 'NOT met'}")
    if args.json:
        slim = [{k: v for k, v in r.items() if k != "interval_errors_ms"} for r in rows]
        Path(args.json).write_text(json.dumps({"flights": slim, "medians": out, "p99_difference_ms": d99,
                                               "pooled": pooled}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
