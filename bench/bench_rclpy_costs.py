#!/usr/bin/env python3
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
What rclpy costs the experiment, without a profiler (cProfile inflates Python calls).

Each callback's own CPU in one experiment case, the rest being the executor (take,
deserialise, dispatch, the spin loop), per sim second:

    ./run.sh python bench/bench_rclpy_costs.py --callbacks [--duration 10] [--no-images]

wraps every subscription and timer callback the nodes create, and each ``publish``, in a
``time.thread_time`` clock (the executor's thread: CPU, not the wait for a core), and runs
the ``adaptive`` case as ``experiment.run_case`` does (in this process, one executor). Also
prints the thread's wall, CPU and run-queue wait (``/proc/thread-self/schedstat``: how long
it was ready but another job had the core) per sim second.

The price of one message in isolation (two nodes in one process, one executor):

    ./run.sh python bench/bench_rclpy_costs.py [--messages 3000]

prints (1) serialise and deserialise (the take's conversion to Python) per message type the
system publishes; (2) publish + take + dispatch per message against the number of
subscriptions, typed and raw; (3) the same for each executor with 0 and 6 extra nodes in it
(each node brings ~6 parameter services, parameter events, rosout, type description): the
SingleThreadedExecutor rebuilds its wait set from every entity on each spin, the
EventsExecutor does not; (4) a ping-pong of two nodes in ``spin_once`` calls against
``runner.spin_until``'s ``wake`` (the executor's own loop between checks); (5) a node's
input typed against ``messages.subscribe_fields``; (6) one lockstep period's rclpy skeleton
(/clock, a sim-time timer, a torque back) per executor.
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from thread_cpu import from_first_spin, ThreadCpu  # noqa: E402


def thread_clock() -> tuple[float, float]:
    """Return this thread's (CPU s, run-queue wait s) from the kernel's schedstat."""
    with open("/proc/thread-self/schedstat") as f:
        cpu_ns, wait_ns, _slices = f.read().split()
    return int(cpu_ns) * 1e-9, int(wait_ns) * 1e-9


# The parts of the heavy callbacks (``--parts``): "module:qualname", each under its own clock
# (inclusive: a part's time includes the parts it calls).
PARTS = (
    "visionpf_ros.core.vision.detector_input:FrameInput.measure",
    "visionpf_ros.core.vision.feature_pipeline:FeaturePipeline.decode",
    "visionpf_ros.core.vision.feature_pipeline:FeaturePipeline.line",
    "visionpf_ros.core.vision.detector_input:FrameInput.debug_canvas",
    "visionpf_ros.core.vision.drawing:draw_detection",
    "visionpf_ros.nodes.line_detector:LineDetectorNode._publish",
    "visionpf_ros.core.vision.feature_pipeline:FeaturePipeline.tape_path",
    "visionpf_ros.nodes.messages:tape_path_msg",
    "visionpf_ros.core.vision.detector_input:FrameInput.curve",
    "visionpf_ros.nodes.messages:curve_features_msg",
    "visionpf_ros.core.monitoring.health:DetectorHealth.frame",
    "visionpf_ros.core.vision.feature_pipeline:FeaturePipeline.camera_height_hint",
    "visionpf_ros.nodes.diagnostics:Warnings.warn",
    "visionpf_ros.core.control.supervisor:ControllerSupervisor.step",
    "visionpf_ros.core.control.controller:PathFollowingController.step",
    "visionpf_ros.nodes.controller:ControllerNode._emit",
    "visionpf_ros.nodes.messages:state_msg",
    "visionpf_ros.nodes.messages:torques_msg",
    "visionpf_ros.core.monitoring.health:ControllerHealth.tick",
    "visionpf_ros.nodes.controller:ControllerNode._on_tape_path",
    "visionpf_ros.nodes.messages:tape_path_of",
    "visionpf_ros.nodes.visualizer:VisualizerNode.scene",
    "visionpf_ros.core.viz.scene:scene_shapes",
    "visionpf_ros.nodes.messages:marker_msg",
    "visionpf_ros.core.viz.scene:ConvertedTrace.of",
    "visionpf_ros.core.control.supervisor:ControllerSupervisor.on_tape_path",
    "visionpf_ros.nodes.cdr_messages:tape_path_cdr",
    "visionpf_ros.nodes.cdr_messages:tape_path_of_cdr",
    "visionpf_ros.nodes.cdr_messages:image_cdr",
    "visionpf_ros.nodes.cdr_messages:StateCdr.serialize",
    "visionpf_ros.nodes.cdr_messages:line_features_cdr",
    "visionpf_ros.nodes.cdr_messages:tape_end_cdr",
    "visionpf_ros.nodes.messages:line_features_msg",
    "visionpf_ros.nodes.messages:tape_end_msg",
    "visionpf_ros.nodes.messages:image_header",
    "visionpf_ros.recording.cdr_fields:image",
    "visionpf_ros.recording.cdr_fields:camera_info",
)


def wrap_parts(timed: Callable[[str, Callable], Callable], parts: tuple[str, ...]) -> None:
    """Put each of ``parts`` under ``timed``, wherever the package's modules hold it."""
    import importlib

    for spec in parts:
        module_name, qualname = spec.split(":")
        *path, name = qualname.split(".")
        try:  # an older tree may not have it
            owner: Any = importlib.import_module(module_name)
            for attr in path:
                owner = getattr(owner, attr)
            original = getattr(owner, name)
        except (ImportError, AttributeError):
            continue
        wrapped = timed(f"  part {qualname}", original)
        setattr(owner, name, wrapped)
        if not path:  # a function: also where it was imported by name
            for module in list(sys.modules.values()):
                if getattr(module, "__name__", "").startswith("visionpf_ros") and \
                        getattr(module, name, None) is original:
                    setattr(module, name, wrapped)


def callbacks(duration: float, images: bool, parts: bool = False) -> int:
    """Run one case with every callback and publish under a CPU clock; print the split."""
    import rclpy.node
    import rclpy.publisher

    tally = ThreadCpu()
    spent, calls, timed = tally.spent, tally.calls, tally.timed

    subscribe, timer, publish = (rclpy.node.Node.create_subscription,
                                 rclpy.node.Node.create_timer, rclpy.publisher.Publisher.publish)

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        return subscribe(self, msg_type, topic,
                         timed(f"take  {self.get_name()} <- {topic}", callback), *args, **kwargs)

    def create_timer(self, period, callback, *args, **kwargs):
        name = getattr(callback, "__qualname__", "timer")
        return timer(self, period, timed(f"timer {self.get_name()} {name} ({period:g} s)",
                                         callback), *args, **kwargs)

    def timed_publish(self, msg):
        return timed(f"  publish {self.topic_name} (inside its caller)", publish)(self, msg)

    rclpy.node.Node.create_subscription = create_subscription
    rclpy.node.Node.create_timer = create_timer
    rclpy.publisher.Publisher.publish = timed_publish
    from visionpf_ros.bringup import params as paramfile
    from visionpf_ros.bringup.system import default_params_file
    from visionpf_ros.experiment import run as experiment
    if parts:
        wrap_parts(timed, PARTS)

    from visionpf_ros.bringup.domains import claim_ros_domain

    base = paramfile.load_parameter_file(default_params_file())
    domain, _lock = claim_ros_domain()  # a domain of its own, as the experiment takes
    with tempfile.TemporaryDirectory() as tmp:
        start = from_first_spin(duration, tally, thread_clock)
        experiment.run_case(experiment.CASES["adaptive"], base, Path(tmp), duration, 0, None,
                            start, 0.0, 30 + 20 * duration, record_images=images,
                            domain_id=domain)
        wall = time.perf_counter() - start.at[0]
        cpu, wait = (b - a for a, b in zip(start.at[1], thread_clock()))
    per = 1e3 / duration
    in_callbacks = sum(v for k, v in spent.items() if not k.startswith(" "))
    print(f"adaptive case, {duration:g} sim s, images {'on' if images else 'off'}, load average "
          f"{os.getloadavg()[0]:.1f}; the executor's thread, ms per sim s:")
    print(f"  wall {wall * per:.0f}, CPU {cpu * per:.0f}, waiting for a core {wait * per:.0f}, "
          f"blocked or idle {(wall - cpu - wait) * per:.0f}")
    print(f"  in callbacks {in_callbacks * per:.1f}; the rest (executor: take, deserialise, "
          f"dispatch, spin loop) {(cpu - in_callbacks) * per:.1f}; "
          f"{sum(v for k, v in calls.items() if not k.startswith(' ')) / duration:.0f} "
          "callbacks per sim s")
    print(f"{'ms/sim s':>9}{'per sim s':>10}{'us each':>9}  callback")
    for key, value in sorted(spent.items(), key=lambda kv: -kv[1]):
        print(f"{value * per:9.1f}{calls[key] / duration:10.1f}"
              f"{1e6 * value / max(calls[key], 1):9.1f}  {key}")
    return 0


def cpu_per_call(call: Callable[[], Any], n: int) -> float:
    """Return the thread CPU [us] of one ``call()`` (mean of ``n`` after a warm-up)."""
    call()
    start = time.thread_time()
    for _ in range(n):
        call()
    return 1e6 * (time.thread_time() - start) / n


def message_prices(n: int) -> None:
    """Serialise / deserialise per message type of the system."""
    import numpy as np
    from geometry_msgs.msg import PointStamped, PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray, Header

    from visionpf_ros.nodes import messages
    from visionpf_ros.nodes.controller import STATE_NAMES

    state = messages.state_msg(Clock().clock, STATE_NAMES, {k: 1.0 for k in STATE_NAMES})
    path = messages.tape_path_msg(Header(), np.column_stack([np.linspace(0, 1, 10),
                                                             np.zeros(10), np.zeros(10)]))
    print(f"(1) one message, CPU us: {'bytes':>6}{'serialise':>10}{'deserialise':>12}")
    for label, msg in (("controller/state (JointState, %d names)" % len(STATE_NAMES), state),
                       ("odom (Odometry)", Odometry()), ("pose (PoseStamped)", PoseStamped()),
                       ("features (PointStamped)", PointStamped()),
                       ("wheel_torques (Float64MultiArray)", Float64MultiArray(data=[1.0, 2.0])),
                       ("/clock (Clock)", Clock()), ("tape_path (Path, 10 poses)", path)):
        data = serialize_message(msg)
        print(f"  {label:<40}{len(data):>6}{cpu_per_call(lambda: serialize_message(msg), n):10.1f}"
              f"{cpu_per_call(lambda: deserialize_message(data, type(msg)), n):12.1f}")


def delivery(n: int, subscriptions: int, extra_nodes: int, raw: bool, msg_type: type,
             kind: str = "events", fields: bool = False,
             msg: Any = None) -> tuple[float, float]:
    """
    Return CPU us per message of publish + every take and dispatch, and of publish alone.

    ``fields``: the subscriptions are ``messages.subscribe_fields`` (raw, read fast).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from visionpf_ros.bringup.domains import claim_ros_domain
    from visionpf_ros.nodes.messages import subscribe_fields
    from visionpf_ros.nodes.runner import make_executor

    domain, lock = claim_ros_domain()
    with lock:
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        nodes = [rclpy.create_node(f"node{i}", context=context)
                 for i in range(1 + subscriptions + extra_nodes)]
        publisher = nodes[0].create_publisher(msg_type, "/price", qos)
        got = [0]

        def count(_msg: Any) -> None:
            got[0] += 1

        for node in nodes[1:1 + subscriptions]:
            if fields:
                subscribe_fields(node, msg_type, "/price", count, qos)
            else:
                node.create_subscription(msg_type, "/price", count, qos, raw=raw)
        executor = make_executor(kind, context)
        for node in nodes:
            executor.add_node(node)
        while publisher.get_subscription_count() < subscriptions:
            executor.spin_once(timeout_sec=0.05)
        msg, publishing = msg_type() if msg is None else msg, 0.0
        start = time.thread_time()
        for i in range(n):
            before = time.thread_time()
            publisher.publish(msg)
            publishing += time.thread_time() - before
            while got[0] < (i + 1) * subscriptions:
                executor.spin_once(timeout_sec=0.1)
        total = time.thread_time() - start
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return 1e6 * total / n, 1e6 * publishing / n


def ping_pong(n: int) -> None:
    """Two nodes answering each other: spin_once calls against the wake future's bursts."""
    import rclpy
    from rclpy.context import Context
    from rclpy.task import Future
    from std_msgs.msg import Float64MultiArray

    from visionpf_ros.bringup.domains import claim_ros_domain
    from visionpf_ros.nodes.runner import make_executor, spin_until

    domain, lock = claim_ros_domain()
    with lock:
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        a, b = (rclpy.create_node(name, context=context) for name in ("a", "b"))
        to_b = a.create_publisher(Float64MultiArray, "/ping", 10)
        to_a = b.create_publisher(Float64MultiArray, "/pong", 10)
        trips, finished = [0], [Future()]

        def on_pong(msg: Float64MultiArray) -> None:
            trips[0] += 1
            if trips[0] >= n:
                finished[0].set_result(True)
            else:
                to_b.publish(msg)

        b.create_subscription(Float64MultiArray, "/ping", to_a.publish, 10)
        a.create_subscription(Float64MultiArray, "/pong", on_pong, 10)
        executor = make_executor("events", context)
        executor.add_node(a)
        executor.add_node(b)
        while to_b.get_subscription_count() < 1 or to_a.get_subscription_count() < 1:
            executor.spin_once(timeout_sec=0.05)
        results: dict[str, list[float]] = collections.defaultdict(list)
        for _ in range(3):
            for mode in ("spin_once calls", "wake future"):
                trips[0], finished[0] = 0, Future()
                start = time.thread_time()
                to_b.publish(Float64MultiArray(data=[1.0, 2.0]))
                spin_until(executor, lambda: trips[0] >= n, context=context,
                           on_spin=lambda: None,
                           wake=finished[0] if mode == "wake future" else None)
                results[mode].append(1e6 * (time.thread_time() - start) / (2 * n))
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    print("(4) ping-pong, CPU us per event (2 per round trip; runner.spin_until with an "
          "on_spin, as the experiment), 3 runs:")
    for mode, values in results.items():
        print(f"  {mode:<16} " + " ".join(f"{v:.1f}" for v in values))


def lockstep_skeleton(n: int) -> None:
    """One lockstep period's rclpy part alone: /clock, a sim-time timer, a torque back."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    from visionpf_ros.bringup.domains import claim_ros_domain
    from visionpf_ros.nodes.runner import make_executor

    print("(6) a lockstep period's skeleton (sim: torque in, /clock out; controller: a 10 ms "
          "timer on sim time, a torque out), us per period:")
    for kind in ("events", "single"):
        domain, lock = claim_ros_domain()
        with lock:
            context = Context()
            rclpy.init(context=context, domain_id=domain)
            sim = rclpy.create_node("sim", context=context)
            controller = rclpy.create_node("controller", context=context, parameter_overrides=[
                Parameter("use_sim_time", value=True)])
            clock = sim.create_publisher(Clock, "/clock", 10)
            torque = controller.create_publisher(Float64MultiArray, "/torque", 10)
            t_ns = [0]

            def publish_clock() -> None:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(t_ns[0], 1_000_000_000)
                clock.publish(msg)

            def on_torque(_msg: Any) -> None:
                if t_ns[0] < n * 10_000_000:
                    t_ns[0] += 10_000_000
                    publish_clock()

            sim.create_subscription(Float64MultiArray, "/torque", on_torque, 10)
            controller.create_timer(0.01, lambda: torque.publish(
                Float64MultiArray(data=[0.0, 0.0])))
            executor = make_executor(kind, context)
            executor.add_node(sim)
            executor.add_node(controller)
            while clock.get_subscription_count() < 1 or torque.get_subscription_count() < 1:
                executor.spin_once(timeout_sec=0.05)
            t_ns[0] = 10_000_000  # the first tick is due at 10 ms
            wall, (cpu, wait) = time.perf_counter(), thread_clock()
            publish_clock()
            while t_ns[0] < n * 10_000_000 and time.perf_counter() - wall < 60.0:
                executor.spin_once(timeout_sec=0.1)
            periods = t_ns[0] // 10_000_000 - 1
            wall = time.perf_counter() - wall
            cpu, wait = (b - a for a, b in zip((cpu, wait), thread_clock()))
            executor.shutdown()
            rclpy.try_shutdown(context=context)
        print(f"  {kind:<7} executor: wall {1e6 * wall / periods:.0f}, CPU "
              f"{1e6 * cpu / periods:.0f}, waiting for a core {1e6 * wait / periods:.0f}, "
              f"blocked {1e6 * (wall - cpu - wait) / periods:.0f} ({periods} periods)")


def prices(n: int) -> int:
    """Print what rclpy costs in isolation (see the module docstring)."""
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64MultiArray

    print(f"load average {os.getloadavg()[0]:.1f}")
    message_prices(n)
    print("(2) publish + take + dispatch, CPU us per message (publish alone):")
    for msg_type in (Float64MultiArray, Odometry):
        for subscriptions in (1, 3):
            for raw in (False, True):
                total, publish = delivery(n, subscriptions, 0, raw, msg_type)
                print(f"  {msg_type.__name__:<18} {subscriptions} subscription(s), "
                      f"{'raw  ' if raw else 'typed'}: {total:6.1f} ({publish:.1f})")
    print("(3) the same, Float64MultiArray, 1 subscription, with extra nodes in the executor:")
    for kind in ("events", "single"):
        for extra in (0, 6):
            total, _ = delivery(max(n // 3, 100), 1, extra, False, Float64MultiArray, kind)
            print(f"  {kind:<7} executor, {extra} extra nodes: {total:6.1f}")
    ping_pong(n)
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from visionpf_ros.nodes.controller import STATE_NAMES

    print("(5) a node's input, 1 subscription: typed take against subscribe_fields (raw take, "
          "read from the CDR bytes), CPU us per message, 3 runs:")
    state = JointState(name=list(STATE_NAMES), position=[1.0] * len(STATE_NAMES))
    for msg_type, msg in ((Odometry, None), (PoseStamped, None), (JointState, state)):
        for fields in (False, True):
            runs = [delivery(n, 1, 0, False, msg_type, fields=fields, msg=msg)[0]
                    for _ in range(3)]
            print(f"  {msg_type.__name__:<12} {'subscribe_fields' if fields else 'typed':<17}"
                  + " ".join(f"{v:6.1f}" for v in runs))
    lockstep_skeleton(max(n // 3, 100))
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--callbacks", action="store_true",
                        help="each callback's CPU in one experiment case")
    parser.add_argument("--duration", type=float, default=10.0, help="sim seconds (--callbacks)")
    parser.add_argument("--no-images", action="store_true", help="--callbacks without images")
    parser.add_argument("--parts", action="store_true",
                        help="--callbacks with the heavy callbacks' parts (PARTS) timed too")
    parser.add_argument("--messages", type=int, default=3000, help="messages per price")
    opts = parser.parse_args()
    if opts.callbacks:
        return callbacks(opts.duration, not opts.no_images, opts.parts)
    return prices(opts.messages)


if __name__ == "__main__":
    raise SystemExit(main())
