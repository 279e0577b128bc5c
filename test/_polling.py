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
The tests' one way to wait: poll a condition with a deadline (no fixed sleeps in tests).

- ``poll(done, timeout, spin=...)``: True once ``done()``, False after ``timeout`` wall seconds.
- ``wait_until(done, timeout, spin=..., what=...)``: the same, but a timeout (or ``abort``, for
  example ``exited(proc)``: a child process ended) fails the test with one line naming what
  was awaited.
- ``spin_for(executor, seconds)``: spin for a fixed time, only to see that nothing more arrives
  (an absence cannot be polled for).

``spin`` makes progress between two looks: an executor (``spin_once(timeout_sec=period)``), a
callable (called, then ``period`` s of sleep: publish one more message, step a loop), or None
(sleep ``period``: the condition moves by itself, in another process or thread).
"""
from __future__ import annotations

import time
from typing import Any, Callable, Optional, Union

Spin = Union[None, Callable[[], Any], Any]  # None, a callable, or an executor


def _stepper(spin: Spin, period: float) -> Callable[[], None]:
    if spin is None:
        return lambda: time.sleep(period)
    if hasattr(spin, "spin_once"):
        return lambda: spin.spin_once(timeout_sec=period)

    def call_then_sleep() -> None:
        spin()
        if period > 0:
            time.sleep(period)
    return call_then_sleep


def poll(done: Callable[[], Any], timeout: float, *, spin: Spin = None, period: float = 0.01,
         abort: Optional[Callable[[], Any]] = None) -> bool:
    """
    Look at ``done()`` until it is true (True) or ``timeout`` wall seconds pass (False).

    ``spin`` runs between two looks (see the module docstring); a true ``abort()`` stops early
    (False).
    """
    step = _stepper(spin, period)
    deadline = time.monotonic() + timeout
    while True:
        if done():
            return True
        if time.monotonic() >= deadline or (abort is not None and abort()):
            return bool(done())
        step()


def wait_until(done: Callable[[], Any], timeout: float, *, what: str, spin: Spin = None,
               period: float = 0.01, abort: Optional[Callable[[], Any]] = None,
               detail: Union[None, str, Callable[[], str]] = None) -> None:
    """
    Poll ``done()`` as ``poll`` does; fail the test when it never became true.

    The failure names ``what`` was awaited, the wall time, what ``abort()`` returned (a reason
    string reads best) and ``detail`` (a string, or a callable read at failure: a log tail).
    """
    reason: list[Any] = []

    def aborted() -> bool:
        if abort is None:
            return False
        value = abort()
        if value:
            reason.append(value)
        return bool(value)

    started = time.monotonic()
    if poll(done, timeout, spin=spin, period=period, abort=aborted):
        return
    waited = time.monotonic() - started
    why = f"stopped early ({reason[0]})" if reason else f"timed out after {waited:.1f} s"
    extra = detail() if callable(detail) else detail
    raise AssertionError(f"{why} waiting for {what}" + (f"\n{extra}" if extra else ""))


def spin_for(executor: Any, seconds: float, period: float = 0.005) -> None:
    """Spin ``executor`` for ``seconds`` wall seconds: let what is in flight arrive."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=period)


def exited(proc: Any) -> Callable[[], Optional[str]]:
    """Make an ``abort`` for ``wait_until``: the reason, once the child process ``proc`` ended."""
    return lambda: None if proc.poll() is None else f"process exited with {proc.returncode}"
