# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Desired-speed profile v_d(t) for the path-following laws.

ROS-free.

- ``constant``: v_d(t) = v_d, v_d_dot = 0 (the paper's section 4).
- ``ramp``: from a start speed v_0 (0 at start-up, the measured speed when the controller
  resumes after a stop) towards v_d with |v_d_dot| = accel_limit, then constant. The
  laws get v_d_dot, so the feed-forward matches the ramp.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, Mapping

from .laws import Reference
from ..parameters import ParameterSet, ParamSpec
from ..validation import require_finite, require_non_negative, require_positive


class ProfileKind(str, Enum):
    CONSTANT = "constant"
    RAMP = "ramp"

    @classmethod
    def parse(cls, name: str) -> "ProfileKind":
        try:
            return cls(name)
        except ValueError:
            raise ValueError(f"profile must be one of {[k.value for k in cls]}, "
                             f"got {name!r}") from None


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
        """Return the reference ``elapsed`` [s] after the profile started at ``v_start`` [m/s]."""
        require_non_negative(elapsed=elapsed)
        require_finite(v_start=v_start)
        if self.kind is ProfileKind.CONSTANT:
            return Reference(self.v_d)
        gap = self.v_d - v_start
        if abs(gap) <= self.accel_limit * elapsed:
            return Reference(self.v_d)
        slope = self.accel_limit if gap > 0.0 else -self.accel_limit
        return Reference(v_start + slope * elapsed, slope)


def build_speed_profile(values: Mapping[str, Any]) -> SpeedProfile:
    """Build the SpeedProfile from the values of :data:`PROFILE_PARAMETERS`."""
    return SpeedProfile(v_d=values["v_d"], kind=ProfileKind.parse(values["profile"]),
                        accel_limit=values["accel_limit"])


PROFILE_PARAMETERS: ParameterSet[SpeedProfile] = ParameterSet((
    ParamSpec("v_d", 0.5, "desired forward speed (negative: backwards)", "m/s", -5.0, 5.0),
    ParamSpec("profile", ProfileKind.CONSTANT.value, "v_d profile: constant, or ramp (from the "
              "current speed at accel_limit)", choices=tuple(k.value for k in ProfileKind)),
    ParamSpec("accel_limit", 0.5, "ramp slope (the size of v_d_dot) of the ramp profile",
              "m/s^2", 1e-3, 20.0),
), build_speed_profile)
