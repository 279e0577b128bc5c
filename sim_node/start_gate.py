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
What may hold the lockstep simulator's start besides its peers (no rclpy).

A tool that must see the run from its first message (the recorder matching every publisher,
the sweep's collector) gives the simulator a ``ready()`` check; the run starts once it holds,
or after ``timeout`` wall seconds with one warning: a gate never holds a run forever.
"""
from __future__ import annotations

import time
from typing import Callable, Optional

START_GATE_TIMEOUT_S = 10.0  # [s] wall time a start gate may hold a visible lockstep run


class StartGate:
    """A ``ready()`` check with a deadline that starts when the peers are first visible."""

    def __init__(self, ready: Callable[[], bool], timeout: float = START_GATE_TIMEOUT_S,
                 what: str = "start gate", clock: Callable[[], float] = time.monotonic) -> None:
        self._ready = ready
        self.timeout = timeout
        self.what = what
        self._clock = clock
        self._since: Optional[float] = None

    def open(self) -> tuple[bool, str]:
        """Return (may start, warning to log: '' or why it starts anyway)."""
        if self._ready():
            return True, ""
        now = self._clock()
        if self._since is None:
            self._since = now
        if now - self._since < self.timeout:
            return False, ""
        return True, f"lockstep: {self.what} not ready after {self.timeout} s: starting anyway"
