"""Safety geometry of design section 5 (docs/design.md): how far the vehicle centre keeps from everything."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SafetyProfile:
    """Clearances and speed limit of one perception profile.

    The vehicle centre keeps at least ``clearance_m`` (vehicle radius + buffer) from every obstacle
    surface, the walls and the ceiling, and cruises no lower than ``floor_m`` above the floor.
    """

    name: str = "normal"
    vehicle_radius_m: float = 0.25
    buffer_m: float = 0.10
    floor_m: float = 0.2
    v_max_m_s: float = 1.0
    a_max_m_s2: float = 1.0
    tilt_max_deg: float = 25.0

    @property
    def clearance_m(self) -> float:
        return self.vehicle_radius_m + self.buffer_m


NORMAL = SafetyProfile()
# The seed's low-light experiments: perception is worse, so the map is less certain. A larger buffer
# absorbs map error and a lower speed gives the vehicle time to react.
LOW_LIGHT = SafetyProfile(name="low-light", buffer_m=0.25, v_max_m_s=0.5, a_max_m_s2=0.6)

PROFILES = {p.name: p for p in (NORMAL, LOW_LIGHT)}
