"""`companion run` with `mqtt:` against a real Mosquitto and the SITL: Home Assistant's view of the drone.

A button press flies the mission (the independent watcher sees the vehicle at the place); the events arrive;
the last will marks the drone unavailable when the daemon is killed; a battery fault lands it away from the
dock (battery_low, landed_away, aborted); a wrong password stops the daemon with one line and exit 2.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.companion.e2e import Flight, wait_until
from tests.companion.test_e2e_daemon import collect_events
from tests.helpers.sitl import REPO_ROOT
from tests.mqtt.broker import Broker, Listener, start_broker

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(240)]

APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
USERS = {"drone": "pa55-word"}
BASE = "assistant_drone"


def mqtt_config(broker: Broker, tmp: Path, password: str = USERS["drone"]) -> dict[str, Any]:
    pw = tmp / "mqtt.password"
    pw.write_text(password + "\n")
    pw.chmod(0o600)
    return {"mqtt": {"host": "127.0.0.1", "port": broker.port, "username": "drone", "password_file": str(pw)},
            "mission": {"hover_s": 1.0}, "planner": {"iterations": 300}}


@contextlib.contextmanager
def daemon(f: Flight) -> Iterator[subprocess.Popen[bytes]]:
    """``companion run`` in its own process group; killed (SIGKILL) on the way out if still running."""
    out = open(f.tmp / "daemon.out", "wb")  # noqa: SIM115 - the child keeps its own descriptor
    proc = subprocess.Popen(f.daemon_command(), cwd=REPO_ROOT, env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)),
                            stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    out.close()
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


def output(f: Flight) -> str:
    return (f.tmp / "daemon.out").read_text(errors="replace")


def event_types(listener: Listener) -> list[str]:
    return [e["event_type"] for e in listener.events(f"{BASE}/event")]


def press(listener: Listener, button: str) -> None:
    listener.publish(f"{BASE}/command/{button}", "PRESS")


def test_a_button_press_flies_the_mission_and_the_last_will_says_offline(flight_factory, tmp_path):  # type: ignore[no-untyped-def]
    with start_broker(tmp_path / "broker", users=USERS) as broker:
        f = flight_factory(APARTMENT, config=mqtt_config(broker, tmp_path)).start_sitl()
        listener = Listener(broker.port, username="drone", password=USERS["drone"]).start()
        try:
            with daemon(f) as proc:
                wait_until(lambda: listener.last(f"{BASE}/availability") == "online", 60,
                           f"the daemon online:\n{output(f)}")
                button = f"homeassistant/button/{BASE}/goto_armchair/config"
                wait_until(lambda: listener.messages(button), 10, "the armchair button")
                wait_until(lambda: listener.last(f"{BASE}/state") == "idle", 10, "idle")
                records: list[dict[str, Any]] = []
                threading.Thread(target=collect_events, args=(str(f.tmp / "control.sock"), records),
                                 daemon=True).start()
                wait_until(lambda: records, 10, "the control socket's event stream")
                press(listener, "goto/armchair")
                wait_until(lambda: listener.last(f"{BASE}/last_command") == "goto armchair: accepted", 10,
                           f"the command accepted: {listener.last(f'{BASE}/last_command')}")
                # one command path: the press went through the command gate, logged with its source
                wait_until(lambda: any(r.get("kind") == "command" and r.get("source") == "mqtt" for r in records),
                           10, "the gate's command record")
                wait_until(lambda: "delivered" in event_types(listener), 120, f"delivered:\n{output(f)}")
                wait_until(lambda: listener.last(f"{BASE}/last_result") == "completed: completed", 90,
                           f"the mission's end:\n{output(f)}")
                wait_until(lambda: listener.last(f"{BASE}/in_flight") == "OFF", 20, "on the ground")
                states = [h.payload for h in listener.messages(f"{BASE}/state")]
                assert {"outbound", "hover", "return", "landing"} <= set(states), states
                assert "ON" in [h.payload for h in listener.messages(f"{BASE}/in_flight")]
                assert event_types(listener) == ["delivered"]
                assert listener.last(f"{BASE}/place") == "dock"
                assert f.watcher is not None
                assert f.watcher.closest_approach_m(f.room_map.places["armchair"]) < 0.5
                assert listener.last(f"{BASE}/availability") == "online"
                os.killpg(proc.pid, signal.SIGKILL)  # the daemon dies without a word: the broker sends the will
                proc.wait(10)
                wait_until(lambda: listener.last(f"{BASE}/availability") == "offline", 10, "the last will")
        finally:
            listener.close()


def test_a_battery_fault_lands_away_and_notifies(flight_factory, tmp_path):  # type: ignore[no-untyped-def]
    with start_broker(tmp_path / "broker", users=USERS) as broker:
        config = mqtt_config(broker, tmp_path)
        config["safety"] = {"battery_min_v": 11.0}
        f = flight_factory(APARTMENT, "--fault-control", config=config).start_sitl()
        listener = Listener(broker.port, username="drone", password=USERS["drone"]).start()
        try:
            with daemon(f) as proc:
                wait_until(lambda: listener.last(f"{BASE}/availability") == "online", 60,
                           f"the daemon online:\n{output(f)}")
                wait_until(lambda: listener.last(f"{BASE}/state") == "idle", 10, "idle")
                press(listener, "goto/bedside")
                wait_until(lambda: listener.last(f"{BASE}/state") == "outbound", 90, f"outbound:\n{output(f)}")
                assert f.watcher is not None
                watcher, dock = f.watcher, f.room_map.dock
                wait_until(lambda: math.dist(watcher.final().position_m[:2], dock[:2]) > 1.5, 60,
                           "the vehicle 1.5 m from the dock")  # so that it lands away from it
                watcher.inject_fault("sag:2.5")
                wait_until(lambda: "aborted" in event_types(listener), 90, f"aborted:\n{output(f)}")
                assert event_types(listener) == ["battery_low", "landed_away", "aborted"], event_types(listener)
                away = listener.events(f"{BASE}/event")[1]
                assert away["place"] == "bedside" and away["message"].startswith("landed ")
                assert listener.last(f"{BASE}/last_result") == "aborted: battery_low"
                assert listener.last(f"{BASE}/in_flight") == "OFF"
                os.killpg(proc.pid, signal.SIGTERM)  # a clean stop says offline itself
                assert proc.wait(15) == 0, output(f)
                wait_until(lambda: listener.last(f"{BASE}/availability") == "offline", 10, "offline")
        finally:
            listener.close()


def test_a_wrong_password_stops_the_daemon_with_one_line(flight_factory, tmp_path):  # type: ignore[no-untyped-def]
    with start_broker(tmp_path / "broker", users=USERS) as broker:
        f = flight_factory(APARTMENT, config=mqtt_config(broker, tmp_path, password="not-it")).start_sitl()
        with daemon(f) as proc:
            rc = proc.wait(60)
        lines = [ln for ln in output(f).splitlines() if ln.startswith("companion run:")]
        assert rc == 2, output(f)
        assert lines == [f"companion run: mqtt 127.0.0.1:{broker.port}: the broker refused the connection: Not "
                         "authorized (user 'drone'; check mqtt.username and mqtt.password_file)"], output(f)
        assert "Traceback" not in output(f)
