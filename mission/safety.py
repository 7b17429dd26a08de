"""Safety geometry of design section 5 (docs/design.md): how far the vehicle centre keeps from everything.

Trading margin for speed (docs/maps.md, "Night"): a profile with ``tight_buffer_m`` may pass closer than
its clearance, down to ``vehicle_radius_m + tight_buffer_m``, if it slows down there. The speed allowed at
a point whose nearest surface is ``d`` metres away grows linearly from ``tight_speed_m_s`` at the tight
clearance to ``v_max_m_s`` at the full clearance (:meth:`SafetyProfile.speed_for_clearance`); closer than
the tight clearance nothing is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class SafetyProfile:
    """Clearances and speed limit of one perception profile.

    The vehicle centre keeps at least ``clearance_m`` (vehicle radius + buffer) from every obstacle
    surface, the walls and the ceiling, and cruises no lower than ``floor_m`` above the floor.
    ``tight_buffer_m`` (metres, None: no trade) and ``tight_speed_m_s``: see the module docstring.
    """

    name: str = "normal"
    vehicle_radius_m: float = 0.25
    buffer_m: float = 0.10
    floor_m: float = 0.2
    v_max_m_s: float = 1.0
    a_max_m_s2: float = 1.0
    tilt_max_deg: float = 25.0
    tight_buffer_m: float | None = None
    tight_speed_m_s: float = 0.2

    @property
    def clearance_m(self) -> float:
        return self.vehicle_radius_m + self.buffer_m

    @property
    def trades_margin(self) -> bool:
        """Whether this profile may pass closer than its clearance when slow (a tight buffer below its own)."""
        return self.tight_buffer_m is not None and self.tight_buffer_m < self.buffer_m

    @property
    def tight_clearance_m(self) -> float:
        """The least clearance this profile accepts when slow (its clearance when it trades nothing)."""
        if not self.trades_margin:
            return self.clearance_m
        return self.vehicle_radius_m + max(float(self.tight_buffer_m or 0.0), 0.0)

    def speed_for_clearance(self, distance_m: ArrayLike) -> NDArray[np.float64]:
        """The speed (m/s) allowed where the nearest surface is ``distance_m`` away (the vehicle centre's
        distance): ``v_max`` from the full clearance on, falling linearly to ``tight_speed_m_s`` at the
        tight clearance, 0 closer than that."""
        d = np.asarray(distance_m, dtype=float)
        lo, hi = self.tight_clearance_m, self.clearance_m
        if hi <= lo:
            return np.where(d >= hi, self.v_max_m_s, 0.0)
        slow = min(self.tight_speed_m_s, self.v_max_m_s)
        fraction = np.clip((d - lo) / (hi - lo), 0.0, 1.0)
        v = slow + (self.v_max_m_s - slow) * fraction
        return np.where(d >= lo, v, 0.0)

    def tight(self) -> SafetyProfile:
        """This profile with its tight buffer as its buffer: the geometry a margin-for-speed plan keeps."""
        if not self.trades_margin:
            return self
        return replace(self, buffer_m=max(float(self.tight_buffer_m or 0.0), 0.0), tight_buffer_m=None)


NORMAL = SafetyProfile()
# The seed's low-light experiments: perception is worse, so the map is less certain. A larger buffer
# absorbs map error and a lower speed gives the vehicle time to react. Where the full buffer does not fit
# (a 0.8 m door), it may keep the normal buffer if it slows down to 0.2 m/s there.
LOW_LIGHT = SafetyProfile(name="low-light", buffer_m=0.25, v_max_m_s=0.5, a_max_m_s2=0.6, tight_buffer_m=0.10,
                          tight_speed_m_s=0.2)

PROFILES = {p.name: p for p in (NORMAL, LOW_LIGHT)}
