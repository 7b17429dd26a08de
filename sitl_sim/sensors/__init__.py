"""Simulated proximity sensors of the SITL: ray casting (pure), scans and MAVLink messages, the shell.

- :mod:`.raycast`: exact ray/primitive distances in the horizontal plane and straight up/down (pure numpy).
- :mod:`.model`: sensor configurations, noisy quantised scans, ``OBSTACLE_DISTANCE``/``DISTANCE_SENSOR``.
- :mod:`.suite`: the per-step shell the endpoint calls: actor contacts, schedules, latency, faults.
- :mod:`.options`: the ``sitl-sim`` options (``--world``, ``--sensor`` ...).
"""
