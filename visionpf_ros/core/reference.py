"""Desired-speed profile v_d(t) for the path-following laws. ROS-free.

- ``constant``: v_d(t) = v_d, v_d_dot = 0 (the paper's section 4).
- ``ramp``: from a start speed v_0 (0 at start-up, the measured speed when the controller
  resumes after a stop) towards v_d with |v_d_dot| = accel_limit, then constant. The
  laws get v_d_dot, so the feed-forward matches the ramp.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from .laws import Reference
from .validation import require_finite, require_non_negative, require_positive


class ProfileKind(str, Enum):
    CONSTANT = "constant"
    RAMP = "ramp"

    @classmethod
    def parse(cls, name: str) -> "ProfileKind":
        try:
            return cls(name)
        except ValueError:
            raise ValueError(f"profile must be one of {[k.value for k in cls]}, got {name!r}") from None


@dataclass(frozen=True)
class SpeedProfile:
    v_d: float = 0.5               # target forward speed [m/s]
    kind: ProfileKind = ProfileKind.CONSTANT
    accel_limit: float = 0.5       # ramp slope [m/s^2]

    def __post_init__(self) -> None:
        require_finite(v_d=self.v_d)
        require_positive(accel_limit=self.accel_limit)
        if not isinstance(self.kind, ProfileKind):
            object.__setattr__(self, "kind", ProfileKind.parse(self.kind))

    def reference(self, elapsed: float, v_start: float = 0.0) -> Reference:
        """Reference at ``elapsed`` [s] since the profile started from speed ``v_start`` [m/s]."""
        require_non_negative(elapsed=elapsed)
        require_finite(v_start=v_start)
        if self.kind is ProfileKind.CONSTANT:
            return Reference(self.v_d)
        gap = self.v_d - v_start
        if abs(gap) <= self.accel_limit * elapsed:
            return Reference(self.v_d)
        slope = self.accel_limit if gap > 0.0 else -self.accel_limit
        return Reference(v_start + slope * elapsed, slope)

    def ramp_duration(self, v_start: float = 0.0) -> float:
        """Time [s] to reach v_d from ``v_start`` (0 for the constant profile)."""
        if self.kind is ProfileKind.CONSTANT:
            return 0.0
        return abs(self.v_d - v_start) / self.accel_limit
