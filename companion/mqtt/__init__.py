"""Home Assistant over MQTT discovery: one device with buttons, sensors and notification events.

- :mod:`companion.mqtt.topics`: the topic layout under ``base_topic`` and the place names as topic-safe ids.
- :mod:`companion.mqtt.discovery`: the discovery config payloads (pure).
- :mod:`companion.mqtt.values`: mission status -> sensor values, log records -> notifications (pure).
- :mod:`companion.mqtt.bridge`: the paho-mqtt client in its own thread; it only talks to a
  :class:`companion.control.Handler`.

docs/home-assistant.md describes the entities, the topics and an automation that forwards the events.
"""
