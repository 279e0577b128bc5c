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
CPU time per label on the calling thread's clock, for the benches that wrap callbacks.

``bench_rclpy_costs.py --callbacks`` and ``bench_profile.py --parts`` wrap callbacks and
functions with :meth:`ThreadCpu.timed` and count from the experiment's first spin
(:func:`from_first_spin`).
"""
from __future__ import annotations

import collections
import time
from typing import Any, Callable


class ThreadCpu:
    """Seconds of ``time.thread_time()`` and calls per label, each call inclusive."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = collections.defaultdict(float)
        self.calls: collections.Counter = collections.Counter()

    def timed(self, label: str, function: Callable) -> Callable:
        """Return ``function`` with its calls' CPU time added to ``label``."""
        spent, calls = self.spent, self.calls

        def call(*args: Any, **kwargs: Any) -> Any:
            start = time.thread_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent[label] += time.thread_time() - start
                calls[label] += 1
        return call

    def clear(self) -> None:
        """Forget what was counted (start-up)."""
        self.spent.clear()
        self.calls.clear()


def from_first_spin(duration: float, tally: ThreadCpu, clock: Callable[[], Any]) -> Any:
    """
    Return an experiment progress that clears ``tally`` at the first spin.

    Its ``at`` is then (``time.perf_counter()``, ``clock()``): where the loop's wall and
    thread clocks start.
    """
    from visionpf_ros.experiment import run as experiment

    class FirstSpin(experiment.Progress):
        def __init__(self) -> None:
            super().__init__(duration, enabled=False)
            self.at = None

        def advance_to(self, done: float) -> None:
            if self.at is None:
                self.at = time.perf_counter(), clock()
                tally.clear()

    return FirstSpin()
