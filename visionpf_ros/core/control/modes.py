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
The supervisor's modes and the table of the transitions between them, ROS-free.

Every control period the supervisor turns the watchdogs' verdicts into one
:class:`ModeEvent` and fires it; the clock watchdog fires ``CLOCK_LOST``. :data:`TRANSITIONS`
says, for every mode, where each event leads. ``START`` is only the mode before the first
period: no event leads back to it. A (mode, event) pair missing from the table is a
programming error and raises :class:`IllegalTransition`.

Docs: docs/controller.md ("Safety and bad input").
"""
from __future__ import annotations

from enum import Enum
from typing import Mapping


class SupervisorMode(str, Enum):
    """What a period publishes (compares equal to its value: ``mode == "brake"``)."""

    START = "start"      # no period yet
    CONTROL = "control"  # the law runs
    BRAKE = "brake"      # the controlled stop: brake to rest and hold
    ZERO = "zero"        # zero torque


class ModeEvent(Enum):
    """The verdict of one period's watchdogs (or of the clock watchdog)."""

    DATA_FRESH = "odometry and features usable"
    FEATURES_STALE = "features unusable, odometry fresh, stop_mode brake"
    UNSAFE = "odometry unusable, or features unusable with stop_mode zero_torque"
    CLOCK_LOST = "the node's clock stands still"


_S, _E = SupervisorMode, ModeEvent
# (mode, event) -> next mode. Every event can come in every mode (e.g. odometry before the
# first frame: START -> BRAKE, which holds the robot at rest; the clock lost while braking:
# BRAKE -> ZERO); no event leads to START.
TRANSITIONS: Mapping[tuple[SupervisorMode, ModeEvent], SupervisorMode] = {
    (_S.START, _E.DATA_FRESH): _S.CONTROL,
    (_S.START, _E.FEATURES_STALE): _S.BRAKE,
    (_S.START, _E.UNSAFE): _S.ZERO,
    (_S.START, _E.CLOCK_LOST): _S.ZERO,
    (_S.CONTROL, _E.DATA_FRESH): _S.CONTROL,
    (_S.CONTROL, _E.FEATURES_STALE): _S.BRAKE,
    (_S.CONTROL, _E.UNSAFE): _S.ZERO,
    (_S.CONTROL, _E.CLOCK_LOST): _S.ZERO,
    (_S.BRAKE, _E.DATA_FRESH): _S.CONTROL,
    (_S.BRAKE, _E.FEATURES_STALE): _S.BRAKE,
    (_S.BRAKE, _E.UNSAFE): _S.ZERO,
    (_S.BRAKE, _E.CLOCK_LOST): _S.ZERO,
    (_S.ZERO, _E.DATA_FRESH): _S.CONTROL,
    (_S.ZERO, _E.FEATURES_STALE): _S.BRAKE,
    (_S.ZERO, _E.UNSAFE): _S.ZERO,
    (_S.ZERO, _E.CLOCK_LOST): _S.ZERO,
}


class IllegalTransition(RuntimeError):
    """A mode change that :data:`TRANSITIONS` does not allow (a programming error)."""


class ModeMachine:
    """The supervisor's current mode, changed only along a transition table."""

    def __init__(self, table: Mapping[tuple[SupervisorMode, ModeEvent], SupervisorMode]
                 = TRANSITIONS, initial: SupervisorMode = SupervisorMode.START) -> None:
        self._table = table
        self._mode = initial

    @property
    def mode(self) -> SupervisorMode:
        return self._mode

    def fire(self, event: ModeEvent) -> bool:
        """Follow the table from the current mode on ``event``; True if the mode changed."""
        try:
            target = self._table[(self._mode, event)]
        except KeyError:
            raise IllegalTransition(f"no transition from mode {self._mode.value!r} on "
                                    f"{event!r}") from None
        changed, self._mode = target is not self._mode, target
        return changed
