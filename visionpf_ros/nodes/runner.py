"""What every node's ``main()`` does the same way: init, build, spin, stop cleanly."""
from __future__ import annotations

import signal
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

CONFIGURATION_ERRORS = (ValueError, InvalidParameterValueException, InvalidParameterTypeException)


def run_node(make_node: Callable[[], Node], name: str, args: Optional[Sequence[str]] = None,
             spin: Optional[Callable[[Node], Optional[int]]] = None,
             configuration_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Run one node until Ctrl-C, SIGTERM or shutdown; returns the process exit code.

    A node that cannot be built from its parameters logs why and returns 1 (no traceback).
    ``spin(node)`` defaults to ``rclpy.spin``; it may return an exit code.
    """
    # A shell without job control starts background jobs with SIGINT ignored, and rclpy
    # keeps it ignored: Ctrl-C / kill -INT must still stop the node cleanly.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    rclpy.init(args=None if args is None else list(args))
    node: Optional[Node] = None
    code: Optional[int] = 0
    try:
        try:
            node = make_node()
        except CONFIGURATION_ERRORS + tuple(configuration_errors) as exc:
            rclpy.logging.get_logger(name).error(f"bad parameters: {exc}")
            return 1
        code = (spin or rclpy.spin)(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001
        if rclpy.ok():
            raise
        # The signal shut the context down while the executor was building its wait set;
        # rclpy then raises RCLError (or a pybind11 conversion error): a requested stop.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code or 0
