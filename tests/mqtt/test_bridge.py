"""The bridge against a real Mosquitto broker, with a stand-in Handler (no SITL): discovery, buttons, places
that change, notifications, availability, and the login."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import pytest

from companion.clock import ManualClock
from companion.command_gate import HOUSEHOLD_COMMANDS, GatedHandler, TokenBucket
from companion.commands import Abort, Goto, Land, Reply
from companion.control import Handler
from companion.mqtt.bridge import BridgeSettings, MqttBridge, MqttError
from companion.mqtt.topics import Topics, place_id
from companion.status import MissionStatus, VehicleStatus
from tests.companion.e2e import wait_until
from tests.mqtt import ha_schema
from tests.mqtt.broker import Broker, free_port, make_tls_files, retained, start_broker
from tests.mqtt.standins import MapBox, StandInHandler, room

pytestmark = pytest.mark.timeout(60)

T = Topics()


@contextmanager
def bridge(broker: Broker, handler: Handler, maps: MapBox, **login: str) -> Iterator[MqttBridge]:
    b = MqttBridge(BridgeSettings("127.0.0.1", broker.port, T, login.get("username"), login.get("password")),
                   handler, maps, period_s=0.1)
    b.start(timeout_s=10)
    try:
        yield b
    finally:
        b.close()


def configs(broker: Broker) -> dict[str, dict]:  # type: ignore[type-arg]
    return {t: json.loads(p) for t, p in retained(broker.port, "homeassistant/#").items() if p}


def test_discovery_and_state_are_retained_for_home_assistant(broker, listener):  # type: ignore[no-untyped-def]
    handler = StandInHandler()
    handler.now = MissionStatus(vehicle=VehicleStatus(battery_pct=87.2, position_m=(1.0, 2.0, 0.0)))
    with bridge(broker, handler, MapBox(room())):
        wait_until(lambda: listener.last("assistant_drone/battery") == "87", 10, "the battery value")
        got = configs(broker)
        assert len(got) == 10 + 2  # ten fixed entities, two places (shelf, near; the dock has "return")
        for topic, cfg in got.items():
            assert ha_schema.problems(topic, cfg) == [], topic
        state = retained(broker.port, "assistant_drone/#")
        assert state["assistant_drone/availability"] == "online"
        assert state["assistant_drone/state"] == "idle"
        assert state["assistant_drone/place"] == "dock"
        assert state["assistant_drone/in_flight"] == "OFF"
        assert state["assistant_drone/status"]  # the state in words (status_words.describe)
    assert retained(broker.port, "assistant_drone/availability") == {"assistant_drone/availability": "offline"}


def test_buttons_submit_typed_commands_through_the_handler(broker, listener):  # type: ignore[no-untyped-def]
    handler = StandInHandler()
    with bridge(broker, handler, MapBox(room({"Kitchen table": [3.0, 3.0, 1.0]}))):
        listener.publish("assistant_drone/command/goto/shelf", "PRESS")
        wait_until(lambda: handler.submitted == [Goto("shelf")], 10, "goto shelf")
        wait_until(lambda: listener.last("assistant_drone/last_command") == "goto shelf: accepted", 10, "reply")
        listener.publish(f"assistant_drone/command/goto/{place_id('Kitchen table')}", "PRESS")
        listener.publish("assistant_drone/command/return", "PRESS")
        listener.publish("assistant_drone/command/land", "PRESS")
        wait_until(lambda: len(handler.submitted) == 4, 10, "three more commands")
        assert handler.submitted[1:] == [Goto("Kitchen table"), Abort(), Land()]
        handler.reply = Reply.refused("land: no mission in progress")
        listener.publish("assistant_drone/command/land", "PRESS")
        wait_until(lambda: listener.last("assistant_drone/last_command") == "land: refused: land: no mission in "
                   "progress", 10, "the refusal")
        listener.publish("assistant_drone/command/goto/attic", "PRESS")  # no such place: never submitted
        wait_until(lambda: listener.last("assistant_drone/last_command") == "goto attic: refused: no such place in "
                   "the map", 10, "the unknown place")
        listener.publish("assistant_drone/command/land", "please")  # not a button press
        listener.publish("assistant_drone/command/goto/near", "PRESS")
        wait_until(lambda: len(handler.submitted) == 6, 10, "goto near")
        assert handler.submitted[4:] == [Land(), Goto("near")]


def test_a_taught_place_becomes_a_button_and_a_gone_one_is_removed(broker, tmp_path):  # type: ignore[no-untyped-def]
    maps = MapBox(room())
    goto = "homeassistant/button/assistant_drone/goto_{}/config"
    with bridge(broker, StandInHandler(), maps):
        wait_until(lambda: goto.format("shelf") in configs(broker), 10, "the shelf button")
        maps.room_map = room({"sofa": [2.0, 1.0, 1.0]}, drop=("shelf",))  # taught sofa, shelf went away
        wait_until(lambda: goto.format("sofa") in configs(broker), 10, "the sofa button")
        got = configs(broker)
        assert goto.format("shelf") not in got and goto.format("near") in got
        assert got[goto.format("sofa")]["command_topic"] == "assistant_drone/command/goto/sofa"
    # the map changes while the daemon is down: the next start removes the stale button it finds retained
    maps.room_map = room(drop=("near",))
    with bridge(broker, StandInHandler(), maps):
        wait_until(lambda: goto.format("near") not in configs(broker), 10, "the stale near button removed")
        assert {goto.format("shelf"), goto.format("sofa")} & set(configs(broker)) == {goto.format("shelf")}


def test_flight_log_records_become_notification_events(broker, listener):  # type: ignore[no-untyped-def]
    handler = StandInHandler()
    with bridge(broker, handler, MapBox(room())):
        handler.now = MissionStatus(state="outbound", target="shelf",
                                    vehicle=VehicleStatus(armed=True, landed_state="IN_AIR", position_m=(3, 2, 1)))
        wait_until(lambda: listener.last("assistant_drone/in_flight") == "ON", 10, "in flight")
        handler.events.emit("state", "hovering at shelf", state="hover")
        wait_until(lambda: listener.messages("assistant_drone/event"), 10, "the delivered event")
        handler.events.emit("failsafe", "battery_low: 10.5 V -> land", reason="battery_low", action="land")
        wait_until(lambda: len(listener.messages("assistant_drone/event")) == 2, 10, "battery low")
        handler.now = MissionStatus(state="aborted", target="shelf",  # landed 2 m from the dock, disarmed
                                    vehicle=VehicleStatus(landed_state="ON_GROUND", position_m=(3.0, 2.0, 0.0)))
        wait_until(lambda: len(listener.messages("assistant_drone/event")) == 3, 10, "landed away")
        handler.events.emit("summary", "aborted: battery_low", result="aborted", exit_reason="battery_low")
        wait_until(lambda: len(listener.messages("assistant_drone/event")) == 4, 10, "aborted")
        events = listener.events("assistant_drone/event")
        assert [e["event_type"] for e in events] == ["delivered", "battery_low", "landed_away", "aborted"]
        assert all(e["place"] == "shelf" for e in events)
        assert not any(h.retain for h in listener.messages("assistant_drone/event"))
        wait_until(lambda: listener.last("assistant_drone/last_result") == "aborted: battery_low", 10, "last result")


def test_login_with_the_password_works_and_a_wrong_one_is_one_clear_line(tmp_path):  # type: ignore[no-untyped-def]
    with start_broker(tmp_path / "auth", users={"drone": "s3cret"}) as b:
        handler, maps = StandInHandler(), MapBox(room())
        with bridge(b, handler, maps, username="drone", password="s3cret") as ok:
            assert ok.connected
            wait_until(lambda: retained(b.port, "assistant_drone/availability", 0.3, username="drone",
                                        password="s3cret") == {"assistant_drone/availability": "online"}, 10, "online")
        for login in ({"username": "drone", "password": "wrong"}, {}):
            with pytest.raises(MqttError) as err:
                with bridge(b, handler, maps, **login):
                    pass
            text = str(err.value)
            assert "\n" not in text and f"mqtt 127.0.0.1:{b.port}: the broker refused the connection" in text, text
            assert ("user 'drone'" in text) == bool(login)


def test_an_unreachable_broker_is_retried_in_the_background(tmp_path):  # type: ignore[no-untyped-def]
    port = free_port()
    b = MqttBridge(BridgeSettings("127.0.0.1", port, T), StandInHandler(), MapBox(room()), period_s=0.1)
    b.start(timeout_s=0.5)  # nothing listens yet: a warning, not an error
    try:
        assert not b.connected
        with start_broker(tmp_path / "late", port=port) as late:
            wait_until(lambda: b.connected, 20, "the bridge to reconnect")
            wait_until(lambda: retained(late.port, "assistant_drone/availability", settle_s=0.3) == {
                "assistant_drone/availability": "online"}, 10, "online")
    finally:
        b.close()


def test_tls_with_the_brokers_ca_and_a_refusal_without_it(tmp_path):  # type: ignore[no-untyped-def]
    ca, cert, key = make_tls_files(tmp_path / "tls")
    with start_broker(tmp_path / "tls-broker", users={"drone": "pw"}, tls=(ca, cert, key)) as b:
        handler = StandInHandler()
        settings = BridgeSettings("127.0.0.1", b.port, T, "drone", "pw", tls=True, ca_file=str(ca))
        good = MqttBridge(settings, handler, MapBox(room()), period_s=0.1)
        good.start(timeout_s=10)
        try:
            assert good.connected
        finally:
            good.close()
        # the system CA store does not know this broker's CA: the handshake fails, nothing connects, and
        # the start says so in one line instead of retrying in the background for ever
        plain_ca = MqttBridge(replace(settings, ca_file=None), handler, MapBox(room()), period_s=0.1)
        with pytest.raises(MqttError) as refused:
            plain_ca.start(timeout_s=2)
        assert not plain_ca.connected
        text = str(refused.value)
        assert "\n" not in text and "certificate does not verify" in text and "mqtt.ca_file" in text, text


def test_presses_take_the_command_gate_a_flood_is_rate_limited(broker, listener):  # type: ignore[no-untyped-def]
    inner = StandInHandler()
    clock = ManualClock()  # no refill while the test runs: exactly the burst gets through
    gate = GatedHandler(inner, "mqtt", TokenBucket(clock, rate_per_s=1.0, burst=3), inner.events,
                        allowed=HOUSEHOLD_COMMANDS)
    records: list[dict] = []  # type: ignore[type-arg]
    inner.events.subscribe(records.append)
    with bridge(broker, gate, MapBox(room())):
        for _ in range(5):
            listener.publish("assistant_drone/command/land", "PRESS")
        wait_until(lambda: sum(r["kind"] == "command" for r in records) == 5, 10, "five command records")
        assert inner.submitted == [Land()] * 3
        assert [r["verdict"] for r in records if r["kind"] == "command"] == ["accepted"] * 3 + ["rate_limited"] * 2
        assert all(r["source"] == "mqtt" for r in records if r["kind"] == "command")
        wait_until(lambda: (listener.last("assistant_drone/last_command") or "").startswith(
            "land: refused: land: too many commands from mqtt"), 10, "the refusal in Last command")
