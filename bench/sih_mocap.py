"""A motion-capture stand-in for PX4 SIH: SIH's ground truth sent back to PX4 as external vision.

An indoor drone flies on vision or motion capture, not on GPS: its estimate is good to centimetres, where PX4
SIH's GPS-fed estimate wanders 0.2-0.4 m (docs/px4-sih.md). SIH publishes its ground truth as
HIL_STATE_QUATERNION; this bridge requests it (SET_MESSAGE_INTERVAL, 50 Hz), turns it into the pose a motion-
capture system would report (local NED from the first sample, the attitude as Euler angles, Gaussian noise
of ``--noise`` metres from an explicit seeded generator) and sends it to PX4 as VISION_POSITION_ESTIMATE,
which PX4's EKF2 fuses as external vision when started with

    PX4_PARAM_EKF2_EV_CTRL=11 PX4_PARAM_EKF2_GPS_CTRL=0 PX4_PARAM_EKF2_HGT_REF=3 PX4_PARAM_EKF2_MAG_TYPE=5 \\
    PX4_PARAM_EKF2_BARO_CTRL=0

(horizontal and vertical position and yaw from vision; no GPS, barometer or magnetometer), and it sets EKF2's
global origin (SET_GPS_GLOBAL_ORIGIN at SIH's home) so that PX4 arms in HOLD. It talks to PX4's
ground-station link (PX4 sends it to 14550), so the companion keeps the API link (14540) to itself:

    .venv/bin/python bench/sih_mocap.py --connect udpin:0.0.0.0:14550 --noise 0.005

Bench tooling, outside the product: a real installation has its own motion-capture or vision pipeline. Prints
one line per second (samples in, poses out). Stops on SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time

import numpy as np
from pymavlink import mavutil

HIL_STATE_QUATERNION_ID = 115
EARTH_RADIUS_M = 6378137.0


def euler_from_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, aerospace ZYX) of a unit quaternion (w, x, y, z), body FRD to NED."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


class LocalFrame:
    """North-east-down metres from the first global position seen (flat earth, fine over a room)."""

    def __init__(self) -> None:
        self.origin: tuple[float, float, float] | None = None

    def ned_m(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        if self.origin is None:
            self.origin = (lat_deg, lon_deg, alt_m)
        lat0, lon0, alt0 = self.origin
        north = math.radians(lat_deg - lat0) * EARTH_RADIUS_M
        east = math.radians(lon_deg - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
        return north, east, -(alt_m - alt0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--connect", default="udpin:0.0.0.0:14550", help="PX4's ground-station link")
    ap.add_argument("--noise", type=float, default=0.005, help="position noise std (m), like motion capture")
    ap.add_argument("--rate", type=float, default=50.0, help="truth stream requested from PX4 (Hz)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if not (args.noise >= 0.0 and math.isfinite(args.noise)):
        print(f"sih_mocap: --noise: must be a finite number >= 0 (got {args.noise})", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    stop = False

    def on_signal(_sig: int, _frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    # as a vision system on the vehicle: system 1, MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY
    conn = mavutil.mavlink_connection(args.connect, source_system=1, source_component=197)
    while not stop and conn.wait_heartbeat(timeout=1.0) is None:
        print("sih_mocap: waiting for PX4's heartbeat", flush=True)
    frame = LocalFrame()
    got = sent = 0
    last_ask = last_print = 0.0
    covariance = [math.nan] + [0.0] * 20  # unknown: EKF2 uses EKF2_EVP_NOISE / EKF2_EVA_NOISE
    while not stop:
        now = time.monotonic()
        if conn.target_system and now - last_ask > 2.0:  # ask (again) until the truth flows
            if got == 0 or now - last_print > 5.0:
                conn.mav.command_long_send(conn.target_system, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                           HIL_STATE_QUATERNION_ID, 1e6 / args.rate, 0, 0, 0, 0, 0)
            last_ask = now
        msg = conn.recv_match(blocking=True, timeout=0.2)
        if msg is not None and msg.get_type() == "HIL_STATE_QUATERNION":
            got += 1
            if frame.origin is None or (got < 150 and got % 50 == 1):  # the EKF's origin, in the first 3 s
                # Without GPS, EKF2 has no global origin, hence no global position, and PX4 will not arm in
                # the modes that need one (HOLD): an indoor system sets the origin, as PX4 documents for EV.
                conn.mav.set_gps_global_origin_send(conn.target_system, msg.lat, msg.lon, msg.alt,
                                                    int(msg.time_usec))
            n, e, d = frame.ned_m(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
            q = msg.attitude_quaternion
            roll, pitch, yaw = euler_from_quaternion(q[0], q[1], q[2], q[3])
            noise = rng.normal(0.0, args.noise, 3) if args.noise > 0 else np.zeros(3)
            conn.mav.vision_position_estimate_send(int(msg.time_usec), n + noise[0], e + noise[1], d + noise[2],
                                                   roll, pitch, yaw, covariance, 0)
            sent += 1
        if now - last_print >= 1.0:
            print(f"sih_mocap: truth samples {got}, poses sent {sent}", flush=True)
            last_print = now
    conn.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
