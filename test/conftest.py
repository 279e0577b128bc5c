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
Shared pytest set-up for visionpf_ros (see docs/development.md).

- The repository root is importable, so tests see the source tree under plain pytest,
  ./run.sh test and colcon test alike.
- DDS isolation, the one mechanism for ./run.sh test, plain pytest and colcon test alike, set
  before anything imports rclpy: localhost-only discovery and, unless the caller gave one, a
  ROS domain in 1..100 that no other running test session (or experiment) holds (a lock file
  per domain, held until this process exits: visionpf_ros.bringup.domains). Both are
  announced on stderr.
- ``ros_context`` gives a test its own rclpy Context (init on entry, shutdown on exit);
  ``make_executor(context)`` builds a SingleThreadedExecutor bound to it, and the
  ``ros_executor`` fixture is one on ``ros_context`` that destroys its nodes afterwards;
  ``spin_until(executor, done, timeout)`` spins it until ``done()`` with a deadline
  (``_polling.poll``: the tests' one polling helper; no fixed sleeps in tests).
"""
from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import IO, TYPE_CHECKING, Callable, Iterator

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

# Property tests on a shared, loaded machine: no per-example deadline; in CI the examples
# are derived from the test names (derandomize), so a red CI run can be repeated exactly.
from hypothesis import settings as _hypothesis_settings  # noqa: E402

_hypothesis_settings.register_profile("visionpf", deadline=None)
_hypothesis_settings.register_profile("visionpf-ci", deadline=None, derandomize=True)
_hypothesis_settings.load_profile("visionpf-ci" if os.environ.get("CI") else "visionpf")

# The lock-file scheme shared with the experiment (plain Python, no rclpy).
from visionpf_ros.bringup.domains import claim_ros_domain  # noqa: E402

# Must happen before rclpy is imported: rmw reads these when a context is initialised.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
_DOMAIN_LOCK: IO[str] | None = None  # held open until this process exits
if "ROS_DOMAIN_ID" in os.environ:
    _DOMAIN_SOURCE = "given"
else:
    _domain, _DOMAIN_LOCK = claim_ros_domain()
    os.environ["ROS_DOMAIN_ID"] = str(_domain)
    _DOMAIN_SOURCE = ("WARNING: every domain 1..100 is held by another test run; sharing this "
                      "one, tests may hear each other" if _DOMAIN_LOCK is None
                      else "free, locked for this run")


def pytest_configure(config: pytest.Config) -> None:
    # Output capture is not active yet: this goes to the terminal.
    print(f"conftest: ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']} "
          f"({_DOMAIN_SOURCE})", file=sys.stderr, flush=True)


if TYPE_CHECKING:
    import rclpy.context
    import rclpy.executors


def make_executor(context: "rclpy.context.Context") -> "rclpy.executors.SingleThreadedExecutor":
    """Make a SingleThreadedExecutor on ``context``; the caller adds nodes, calls shutdown()."""
    from visionpf_ros.nodes import runner

    return runner.make_executor("single", context)


def spin_until(executor: "rclpy.executors.Executor", done: Callable[[], bool],
               timeout: float = 10.0) -> bool:
    """
    Spin ``executor`` until ``done()`` (True) or ``timeout`` wall seconds (False).

    ``_polling.poll`` on the executor; it stops when the executor's context shuts down.
    """
    from _polling import poll

    return poll(done, timeout, spin=executor, period=0.05,
                abort=lambda: not executor.context.ok())


@pytest.fixture
def ros_context() -> Iterator["rclpy.context.Context"]:
    """
    Give one test a fresh, initialised rclpy Context; shut down afterwards.

    Create nodes with ``Node(name, context=ros_context)`` and spin them with
    ``make_executor(ros_context)``; nothing touches the global default context.
    """
    with initialised_context() as context:
        yield context


@pytest.fixture(scope="module")
def ros_module_context() -> Iterator["rclpy.context.Context"]:
    """Like ``ros_context`` but shared by every test of one module (cheaper node start-up)."""
    with initialised_context() as context:
        yield context


@contextlib.contextmanager
def initialised_context() -> Iterator["rclpy.context.Context"]:
    """
    Yield a fresh rclpy Context, shut down on exit (also on an error).

    Both context fixtures are made of this.
    """
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def ros_executor(
        ros_context: "rclpy.context.Context",
) -> Iterator["rclpy.executors.SingleThreadedExecutor"]:
    """Give a SingleThreadedExecutor on ``ros_context``; its nodes are destroyed afterwards."""
    executor = make_executor(ros_context)
    try:
        yield executor
    finally:
        nodes = list(executor.get_nodes())
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()


@pytest.fixture(autouse=True)
def _fresh_rendered_noise() -> Iterator[None]:
    """
    Start each test with new cached renderers (``_detector_helpers``).

    A renderer's noise generator goes on from frame to frame, so a cached renderer shared across
    tests made a test's frames depend on the tests that ran before it.
    """
    helpers = sys.modules.get("_detector_helpers")
    if helpers is not None:
        helpers.clear_renderers()
    yield
