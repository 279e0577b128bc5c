"""Shared pytest set-up for visionpf_ros (see docs/development.md).

- The repository root is importable, so tests see the source tree under plain pytest,
  ./run.sh test and colcon test alike.
- DDS isolation defaults are set before anything imports rclpy: localhost-only discovery
  and, if the caller gave none, a domain id derived from the process id (./run.sh test
  picks a random one per run).
- ``ros_context`` gives a test its own rclpy Context (init on entry, shutdown on exit);
  ``make_executor(context)`` builds a SingleThreadedExecutor bound to it, and the
  ``ros_executor`` fixture is one on ``ros_context`` that destroys its nodes afterwards.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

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

# Must happen before rclpy is imported: rmw reads these when a context is initialised.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 100 + 1))  # 1..100, never 0

if TYPE_CHECKING:
    import rclpy.context
    import rclpy.executors


def make_executor(context: "rclpy.context.Context") -> "rclpy.executors.SingleThreadedExecutor":
    """A SingleThreadedExecutor on ``context``; the caller adds nodes and calls shutdown()."""
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


@pytest.fixture
def ros_context() -> Iterator["rclpy.context.Context"]:
    """A fresh, initialised rclpy Context for one test; shut down afterwards.

    Create nodes with ``Node(name, context=ros_context)`` and spin them with
    ``make_executor(ros_context)``; nothing touches the global default context.
    """
    yield from _initialised_context()


@pytest.fixture(scope="module")
def ros_module_context() -> Iterator["rclpy.context.Context"]:
    """Like ``ros_context`` but shared by every test of one module (cheaper node start-up)."""
    yield from _initialised_context()


def _initialised_context() -> Iterator["rclpy.context.Context"]:
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def ros_executor(ros_context: "rclpy.context.Context") -> Iterator["rclpy.executors.SingleThreadedExecutor"]:
    """A SingleThreadedExecutor on ``ros_context``; its nodes are destroyed afterwards."""
    executor = make_executor(ros_context)
    try:
        yield executor
    finally:
        nodes = list(executor.get_nodes())
        executor.shutdown(timeout_sec=1.0)
        for node in nodes:
            node.destroy_node()
