"""Characterise a MAVLink autopilot's closed-loop response to OFFBOARD position+velocity setpoints.

Usage (inside the network namespace that runs the autopilot)::

    python bench/autopilot_response.py --connect udpin:0.0.0.0:14540 --label px4-default \\
        [--height 1.0] [--takeoff-speed 0.5] [--line 3.0] [--speed 1.0] [--accel 1.0] [--hover 10] \\
        [--param NAME=VALUE ...] [--out bench/results/autopilot-response/px4-default.json]
    python bench/autopilot_response.py --plot A.json B.json ... --png docs/img/px4-response.png

Works against PX4 (SIH or any other simulator) and against our ``sitl-sim`` (PX4 dialect). The flight is
the companion's: setpoints of ``companion.setpoints.LineTrajectory`` streamed at ``--rate`` Hz as
SET_POSITION_TARGET_LOCAL_NED with the companion's PX4 type mask (position + velocity + acceleration +
yaw), armed in AUTO.LOITER, then OFFBOARD:

1. takeoff: a ramp from the ground to ``--height`` m at ``--takeoff-speed`` m/s, then hold for ``--hover`` s.
   Measured on LOCAL_POSITION_NED (the autopilot's estimate): overshoot above the target height (m) and the
   settle time (s, from the end of the ramp until the height stays within 5 cm of the target).
2. hover: the estimate's wander around the held setpoint (m), and where the autopilot sends
   HIL_STATE_QUATERNION (PX4 sends ground truth there), the drift of the estimate against the truth (m).
3. line: ``--line`` m ``--direction`` (east) at ``--speed`` m/s (accel ``--accel`` m/s^2), then hold 5 s.
   Along-track lag, cross-track error and the largest error (m) of the estimate against the autopilot's own
   POSITION_TARGET_LOCAL_NED (or the sent setpoint when the autopilot sends none).
4. land (AUTO.LAND), wait until landed, disarm.

Writes one JSON file (the metrics and every sample). ``--plot`` draws one column per result file.
Times are the autopilot's (time_boot_ms of the latest message): the setpoint trajectory runs on that
clock, so a simulator slowed by CPU load sees the same trajectory as an unloaded one.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from companion.dialects.px4 import Px4Dialect, px4_custom_mode  # noqa: E402
from companion.setpoints import LineTrajectory  # noqa: E402

OUT_DIR = Path(__file__).resolve().parents[1] / "bench" / "results" / "autopilot-response"
SETTLE_BAND_M = 0.05
DIRECTIONS_NED = {"north": (1.0, 0.0, 0.0), "east": (0.0, 1.0, 0.0)}
STREAMS_HZ = {mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
              mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 50.0,
              mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
              mavlink.MAVLINK_MSG_ID_HIL_STATE_QUATERNION: 50.0}


@dataclass(frozen=True)
class Metrics:
    """Everything in metres and seconds; None where the flight gave no data for it."""

    takeoff_target_m: float
    takeoff_overshoot_m: float
    takeoff_settle_s: float | None
    hover_wander_m: float
    hover_truth_drift_m: float | None
    line_lag_mean_m: float
    line_lag_max_m: float
    line_cross_max_m: float
    line_error_max_m: float
    line_end_overshoot_m: float
    line_settle_s: float | None


# ---------------------------------------------------------------------------------------------- analysis

def settle_time_s(t_s: np.ndarray, err_m: np.ndarray, t0_s: float, band_m: float = SETTLE_BAND_M) -> float | None:
    """Seconds after ``t0_s`` from which ``|err_m|`` stays within ``band_m``; None if it never does."""
    after = t_s >= t0_s
    if not np.any(after):
        return None
    t, e = t_s[after], np.abs(err_m[after])
    outside = np.nonzero(e > band_m)[0]
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(e) - 1:
        return None
    return float(t[outside[-1] + 1] - t0_s)


def along_cross(error_ned_m: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split (N, 3) target-minus-estimate errors into along-track (signed, + = behind) and cross-track (>= 0)."""
    along = error_ned_m @ direction
    cross = np.linalg.norm(error_ned_m - np.outer(along, direction), axis=1)
    return along, cross


def target_at(t_s: np.ndarray, target_t_s: np.ndarray, target_m: np.ndarray) -> np.ndarray:
    """The last target (N, 3) received at or before each time of ``t_s`` (the first one before it)."""
    idx = np.clip(np.searchsorted(target_t_s, t_s, side="right") - 1, 0, len(target_t_s) - 1)
    return target_m[idx]


def analyse(rec: dict[str, Any]) -> Metrics:
    """Metrics of one recorded flight (see the module docstring)."""
    est = {k: np.asarray(v, dtype=float) for k, v in rec["estimate"].items()}
    tgt = {k: np.asarray(v, dtype=float) for k, v in rec["target"].items()}
    ph = rec["phases"]
    t, p = est["t_s"], est["p_ned_m"]
    ground_z = rec["ground_ned_m"][2]
    target_z = ground_z - rec["config"]["height_m"]
    # takeoff: height error against the final target from the ramp's start until the line starts
    sel = (t >= ph["takeoff_start_s"]) & (t < ph["line_start_s"])
    up_err = -(p[sel, 2] - target_z)  # + = above the target
    overshoot = max(0.0, float(np.max(up_err)))
    settle = settle_time_s(t[sel], up_err, ph["takeoff_ramp_end_s"])
    # hover: estimate around the held setpoint after settling
    hsel = (t >= ph["hover_start_s"]) & (t < ph["line_start_s"])
    hold = np.array(rec["hold_ned_m"])
    wander = float(np.max(np.linalg.norm(p[hsel] - hold, axis=1))) if np.any(hsel) else math.nan
    drift = None
    truth = rec.get("truth") or {}
    if truth.get("t_s"):
        tt, tp = np.asarray(truth["t_s"]), np.asarray(truth["p_ned_m"])
        tsel = (tt >= ph["hover_start_s"]) & (tt < ph["line_start_s"])
        if np.count_nonzero(tsel) > 2 and np.any(hsel):
            est_at = target_at(tt[tsel], t, p)  # the estimate at the truth's times
            offset = est_at - tp[tsel]
            drift = float(np.max(np.linalg.norm(offset - offset[0], axis=1)))
    # line: estimate against the autopilot's target (or the sent setpoint)
    src = tgt if len(tgt.get("t_s", [])) > 10 else {k: np.asarray(v) for k, v in rec["sent"].items()}
    lsel = (t >= ph["line_start_s"]) & (t < ph["line_end_s"])
    direction = np.array(rec["line_direction_ned"])
    err = target_at(t[lsel], src["t_s"], src["p_ned_m"]) - p[lsel]
    along, cross = along_cross(err, direction)
    goal = np.array(rec["line_goal_ned_m"])
    asel = (t >= ph["line_ramp_end_s"]) & (t < ph["line_end_s"])
    past = (p[asel] - goal) @ direction
    goal_err = np.linalg.norm(p[asel] - goal, axis=1)
    return Metrics(
        takeoff_target_m=rec["config"]["height_m"], takeoff_overshoot_m=overshoot, takeoff_settle_s=settle,
        hover_wander_m=wander, hover_truth_drift_m=drift,
        line_lag_mean_m=float(np.mean(along)), line_lag_max_m=float(np.max(along)),
        line_cross_max_m=float(np.max(cross)), line_error_max_m=float(np.max(np.linalg.norm(err, axis=1))),
        line_end_overshoot_m=max(0.0, float(np.max(past))) if len(past) else math.nan,
        line_settle_s=settle_time_s(t[asel], goal_err, ph["line_ramp_end_s"], 0.10) if len(past) else None,
    )


# ---------------------------------------------------------------------------------------------- flight

class Flight:
    """One characterisation flight on a pymavlink connection (system 1, component 1)."""

    def __init__(self, conn: Any, args: argparse.Namespace):
        self.conn = conn
        self.args = args
        self.rec: dict[str, Any] = {
            "estimate": {"t_s": [], "p_ned_m": [], "v_ned_m_s": []},
            "target": {"t_s": [], "p_ned_m": [], "v_ned_m_s": []},
            "sent": {"t_s": [], "p_ned_m": [], "v_ned_m_s": []},
            "truth": {"t_s": [], "p_ned_m": []}, "landed": {"t_s": [], "state": []},
            "phases": {}, "statustexts": [], "params_set": {},
        }
        self._truth0: tuple[float, float, float] | None = None
        self.mode = (0, 0)
        self.landed_state = 0
        self.armed = False
        self.position: np.ndarray | None = None
        self._next_sp = 0.0
        self.sp: tuple[np.ndarray, np.ndarray] | None = None
        self.params_seen: dict[str, tuple[float, int]] = {}
        self.ap_time_s = 0.0

    def now(self) -> float:
        """The autopilot's clock (s): the latest time_boot_ms received. Under CPU load a simulator runs
        slower than the wall clock; timing the setpoints and the samples on its clock keeps them consistent."""
        return self.ap_time_s

    def pump(self, until_s: float) -> None:
        """Receive (and stream the current setpoint at the rate) until ``until_s`` on the autopilot's clock."""
        host_deadline = time.monotonic() + 10.0 + 5.0 * max(until_s - self.now(), 0.0)
        while True:
            if time.monotonic() > host_deadline:
                raise SystemExit("autopilot_response: the autopilot's clock stopped (no time_boot_ms)")
            now = self.now()
            if self.sp is not None and now >= self._next_sp:
                self._send_setpoint(now)
                self._next_sp = max(self._next_sp + 1.0 / self.args.rate, now)
            if now >= until_s:
                return
            msg = self.conn.recv_match(blocking=True, timeout=min(0.01, max(until_s - now, 0.001)))
            while msg is not None:
                self._on(msg)
                msg = self.conn.recv_match(blocking=False)

    def _on(self, msg: Any) -> None:
        if msg.get_srcSystem() != 1:
            return
        boot_ms = getattr(msg, "time_boot_ms", None)
        if boot_ms is not None and boot_ms / 1000.0 > self.ap_time_s:
            self.ap_time_s = boot_ms / 1000.0
        now = self.ap_time_s
        name = msg.get_type()
        r = self.rec
        if name == "LOCAL_POSITION_NED":
            self.position = np.array([msg.x, msg.y, msg.z])
            r["estimate"]["t_s"].append(now)
            r["estimate"]["p_ned_m"].append([msg.x, msg.y, msg.z])
            r["estimate"]["v_ned_m_s"].append([msg.vx, msg.vy, msg.vz])
        elif name == "POSITION_TARGET_LOCAL_NED":
            r["target"]["t_s"].append(now)
            r["target"]["p_ned_m"].append([msg.x, msg.y, msg.z])
            r["target"]["v_ned_m_s"].append([msg.vx, msg.vy, msg.vz])
        elif name == "HIL_STATE_QUATERNION":
            lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3
            if self._truth0 is None:
                self._truth0 = (lat, lon, alt)
            la0, lo0, al0 = self._truth0
            north = math.radians(lat - la0) * 6378137.0
            east = math.radians(lon - lo0) * 6378137.0 * math.cos(math.radians(la0))
            r["truth"]["t_s"].append(now)
            r["truth"]["p_ned_m"].append([north, east, -(alt - al0)])
        elif name == "HEARTBEAT" and msg.get_srcComponent() == 1:
            self.mode = ((msg.custom_mode >> 16) & 0xFF, (msg.custom_mode >> 24) & 0xFF)
            self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        elif name == "EXTENDED_SYS_STATE":
            self.landed_state = int(msg.landed_state)
            r["landed"]["t_s"].append(now)
            r["landed"]["state"].append(self.landed_state)
        elif name == "PARAM_VALUE":
            self.params_seen[str(msg.param_id).rstrip("\x00")] = (float(msg.param_value), int(msg.param_type))
        elif name == "STATUSTEXT":
            r["statustexts"].append([round(now, 3), str(msg.text).rstrip("\x00")])

    def _send_setpoint(self, now: float) -> None:
        assert self.sp is not None
        p, v = self.sp
        self.conn.mav.set_position_target_local_ned_send(
            int(now * 1000) & 0xFFFFFFFF, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, self.args.type_mask,
            *(float(c) for c in p), *(float(c) for c in v), 0.0, 0.0, 0.0, 0.0, 0.0)
        self.rec["sent"]["t_s"].append(now)
        self.rec["sent"]["p_ned_m"].append([float(c) for c in p])
        self.rec["sent"]["v_ned_m_s"].append([float(c) for c in v])

    def wait(self, what: str, cond: Any, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if time.monotonic() > deadline:
                raise SystemExit(f"autopilot_response: timed out waiting for {what}")
            self.pump(self.now() + 0.05)

    def set_param(self, name: str, text: str) -> None:
        """PARAM_SET with PX4's bytewise encoding: an integer literal is sent as INT32, anything else as
        REAL32; the autopilot's PARAM_VALUE echo must confirm the value (else exit)."""
        integer = "." not in text and "e" not in text.lower()
        if integer:
            wire = struct.unpack("<f", struct.pack("<i", int(text)))[0]
            kind = mavlink.MAV_PARAM_TYPE_INT32
        else:
            wire, kind = float(text), mavlink.MAV_PARAM_TYPE_REAL32
        for _ in range(10):
            self.params_seen.pop(name, None)
            self.conn.mav.param_set_send(1, 1, name.encode(), wire, kind)
            self.pump(self.now() + 0.5)
            if name in self.params_seen:
                got = self.params_seen[name]
                if got[1] != kind or got[0] != wire:
                    raise SystemExit(f"autopilot_response: --param {name}={text}: the autopilot kept {got}")
                self.rec["params_set"][name] = text
                return
        raise SystemExit(f"autopilot_response: --param {name}={text}: no PARAM_VALUE echo")

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)

    def set_mode(self, main: int, sub: int) -> None:
        for _ in range(40):
            if self.mode == (main, sub):
                return
            self.command(mavlink.MAV_CMD_DO_SET_MODE, float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                         float(main), float(sub))
            self.pump(self.now() + 0.5)
        raise SystemExit(f"autopilot_response: mode {main}/{sub} refused (custom_mode {px4_custom_mode(main, sub)})")

    def follow(self, line: LineTrajectory, hold_after_s: float) -> tuple[float, float]:
        """Stream ``line`` then hold its end; returns (start, ramp end) times."""
        start = self.now()
        while self.now() - start < line.duration_s:
            s = line.sample(self.now() - start)
            self.sp = (np.asarray(s.position_m), np.asarray(s.velocity_m_s))
            self.pump(self.now() + 0.005)
        end = self.now()
        self.sp = (line.goal, np.zeros(3))
        self.pump(end + hold_after_s)
        return start, end

    def run(self) -> dict[str, Any]:
        a = self.args
        for msg_id, hz in STREAMS_HZ.items():
            self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)
        for spec in a.param:
            self.set_param(*spec.split("=", 1))
        if a.param:
            self.pump(self.now() + a.param_wait)  # the estimator switches its sources
        self.wait("a position estimate", lambda: self.position is not None, 60)
        self.pump(self.now() + 1.0)
        assert self.position is not None
        ground = self.position.copy()
        self.rec["ground_ned_m"] = ground.tolist()
        self.sp = (ground.copy(), np.zeros(3))
        self.pump(self.now() + 1.0)
        self.set_mode(4, 3)  # AUTO.LOITER, then arm, then OFFBOARD (as the companion does on PX4)
        deadline = time.monotonic() + 60
        while not self.armed:
            if time.monotonic() > deadline:
                raise SystemExit("autopilot_response: arming refused for 60 s")
            self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            self.pump(self.now() + 1.0)
        self.set_mode(6, 0)
        top = ground + np.array([0.0, 0.0, -a.height])
        ph = self.rec["phases"]
        climb = LineTrajectory(tuple(ground), tuple(top), a.takeoff_speed, a.accel)
        ph["takeoff_start_s"], ph["takeoff_ramp_end_s"] = self.follow(climb, 0.0)
        self.pump(self.now() + 4.0)
        ph["hover_start_s"] = self.now()
        self.rec["hold_ned_m"] = top.tolist()
        self.pump(self.now() + a.hover)
        direction = np.array(DIRECTIONS_NED[a.direction])
        goal = top + a.line * direction
        self.rec["line_goal_ned_m"] = goal.tolist()
        self.rec["line_direction_ned"] = direction.tolist()
        line = LineTrajectory(tuple(top), tuple(goal), a.speed, a.accel)
        ph["line_start_s"], ph["line_ramp_end_s"] = self.follow(line, 5.0)
        ph["line_end_s"] = self.now()
        self.sp = None
        self.set_mode(4, 6)  # AUTO.LAND
        self.wait("landing", lambda: self.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND, 60)
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
        self.pump(self.now() + 1.0)
        return self.rec


# ---------------------------------------------------------------------------------------------- plots

def plot(paths: list[Path], png: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = [json.loads(p.read_text()) for p in paths]
    fig, axes = plt.subplots(2, len(recs), figsize=(4.2 * len(recs), 6.4), squeeze=False, sharey="row")
    for col, rec in enumerate(recs):
        est = {k: np.asarray(v) for k, v in rec["estimate"].items()}
        sent = {k: np.asarray(v) for k, v in rec["sent"].items()}
        tgt = {k: np.asarray(v) for k, v in rec["target"].items()}
        ph, m = rec["phases"], rec["metrics"]
        g = np.asarray(rec["ground_ned_m"])
        ax = axes[0][col]
        t0, t1 = ph["takeoff_start_s"], ph["line_start_s"]
        s = (est["t_s"] >= t0) & (est["t_s"] <= t1)
        ax.plot(est["t_s"][s] - t0, g[2] - est["p_ned_m"][s, 2], label="estimate (LOCAL_POSITION_NED)")
        ss = (sent["t_s"] >= t0) & (sent["t_s"] <= t1)
        ax.plot(sent["t_s"][ss] - t0, g[2] - sent["p_ned_m"][ss, 2], "--", label="setpoint sent")
        ax.set_title(f"{rec['label']}\ntakeoff: overshoot {m['takeoff_overshoot_m']:.2f} m", fontsize=9)
        ax.set_xlabel("s")
        ax.set_ylabel("height above start (m)")
        ax.legend(fontsize=7)
        ax = axes[1][col]
        t0, t1 = ph["line_start_s"], ph["line_end_s"]
        s = (est["t_s"] >= t0) & (est["t_s"] <= t1)
        d = np.asarray(rec["line_direction_ned"])
        c = np.array([-d[1], d[0], 0.0])
        ax.plot(est["t_s"][s] - t0, (est["p_ned_m"][s] - g) @ d, label="estimate along the line")
        src = tgt if len(tgt.get("t_s", [])) > 10 else sent
        st = (src["t_s"] >= t0) & (src["t_s"] <= t1)
        ax.plot(src["t_s"][st] - t0, (src["p_ned_m"][st] - g) @ d, "--",
                label="POSITION_TARGET_LOCAL_NED" if src is tgt else "setpoint sent")
        ax.plot(est["t_s"][s] - t0, (est["p_ned_m"][s] - g) @ c, label="estimate across (cross-track)")
        ax.set_title(f"1 m/s line: lag max {m['line_lag_max_m']:.2f} m, cross {m['line_cross_max_m']:.2f} m",
                     fontsize=9)
        ax.set_xlabel("s")
        ax.set_ylabel("m from start")
        ax.legend(fontsize=7)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=90)


# ---------------------------------------------------------------------------------------------- CLI

def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--connect", default="udpin:0.0.0.0:14540")
    p.add_argument("--label", default="autopilot")
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--height", type=float, default=1.0, help="takeoff height above the start (m)")
    p.add_argument("--takeoff-speed", type=float, default=0.5, help="m/s (the companion's default)")
    p.add_argument("--line", type=float, default=3.0, help="line length (m)")
    p.add_argument("--direction", choices=sorted(DIRECTIONS_NED), default="east",
                   help="line direction (east: clear of the walls from the apartment map's dock)")
    p.add_argument("--speed", type=float, default=1.0, help="line cruise speed (m/s)")
    p.add_argument("--accel", type=float, default=1.0, help="ramp acceleration (m/s^2)")
    p.add_argument("--hover", type=float, default=10.0, help="hover before the line (s)")
    p.add_argument("--rate", type=float, default=20.0, help="setpoint rate (Hz)")
    p.add_argument("--type-mask", type=int, default=Px4Dialect.setpoint_type_mask)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="PARAM_SET before flying")
    p.add_argument("--param-wait", type=float, default=5.0, help="s to wait after setting --param")
    p.add_argument("--plot", type=Path, nargs="+", default=None, help="result JSON files to plot")
    p.add_argument("--png", type=Path, default=None)
    a = p.parse_args(argv)
    if a.plot:
        plot(a.plot, a.png or Path("autopilot-response.png"))
        return 0
    for spec in a.param:
        if "=" not in spec:
            p.error(f"--param {spec!r}: expected NAME=VALUE")
    conn = mavutil.mavlink_connection(a.connect, source_system=245, source_component=191, dialect="common")
    if conn.wait_heartbeat(timeout=60) is None:
        sys.stderr.write(f"autopilot_response: no heartbeat on {a.connect}\n")
        return 1
    flight = Flight(conn, a)
    rec = flight.run()
    rec["label"] = a.label
    rec["config"] = {"connect": a.connect, "height_m": a.height, "takeoff_speed_m_s": a.takeoff_speed,
                     "line_m": a.line, "speed_m_s": a.speed, "accel_m_s2": a.accel, "hover_s": a.hover,
                     "rate_hz": a.rate, "type_mask": a.type_mask, "params": a.param}
    metrics = analyse(rec)
    rec["metrics"] = asdict(metrics)
    out = a.out or OUT_DIR / f"{a.label}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rec))
    print(json.dumps({"label": a.label, **asdict(metrics)}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
