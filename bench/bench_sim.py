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
Simulator speed, side by side in one run.

    ROS_DOMAIN_ID=<id> ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python bench/bench_sim.py [--sim-seconds 20]

Prints the real-time factor (sim seconds per wall second) of
  * the pymunk physics alone (1 ms steps, torques changed every 10 ms),
  * lockstep with the full message flow in one process: sim + torque echo, and sim +
    the real LineDetectorNode + ControllerNode (when they import), each with rclpy's
    SingleThreadedExecutor and its EventsExecutor,
  * lockstep across processes (sim in this process, the peers in a child process),
and the render cost per 640 x 480 frame (median / p99). Targets: physics >= 150x,
lockstep sim + detector + controller >= 10x in one process and >= 5x across processes,
render <= 3 ms.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "test")]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
PAPER_YAML = str(REPO / "config" / "paper.yaml")
PARAMS_FILE = ["--ros-args", "--params-file", PAPER_YAML]


def bench_physics(sim_seconds: float) -> float:
    from sim_node.physics import DiffDrivePhysics, PhysicsParams

    sim = DiffDrivePhysics(PhysicsParams(), 0.0, -2.0, 0.0)
    periods = int(round(sim_seconds / 0.01))
    start = time.perf_counter()
    for k in range(periods):
        t = k * 0.01
        sim.set_torques(0.5 + 0.3 * math.sin(t), 0.5 + 0.3 * math.cos(t))
        sim.step(10)
        sim.state  # read-out, as the node does
    return sim_seconds / (time.perf_counter() - start)


def bench_render(frames: int, encoding: str = "mono8") -> tuple[float, float]:
    from sim_node.render import FloorAppearance, FloorRenderer
    from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine

    renderer = FloorRenderer(CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5),
                             CameraMount(), GroundLine.from_slope_intercept(1.0, 0.0, 1),
                             FloorAppearance(), encoding)
    times = []
    for k in range(frames):
        start = time.perf_counter()
        renderer.render(0.01 * k, -2.0 + 0.01 * k, 0.005 * k)
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e3), float(np.percentile(times, 99) * 1e3)


def make_peers(kind: str, context):
    """Build the simulator's peers: 'echo' (stand-ins) or 'full' (detector + controller)."""
    from _sim_helpers import FeatureEcho, TorqueSource

    if kind == "echo":
        return [TorqueSource(lambda t: [0.5 + 0.3 * math.sin(t), 0.5 + 0.3 * math.cos(t)],
                             context=context),
                FeatureEcho(context=context)]
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    return [LineDetectorNode(context=context, cli_args=PARAMS_FILE),
            ControllerNode(context=context, cli_args=PARAMS_FILE, autostart=True)]


def bench_lockstep(sim_seconds: float, peers: str | None, executor_name: str) -> float:
    """
    Real-time factor of lockstep from the first advanced period to ``finished``.

    ``peers`` None: the peers run in a child process (same executor kind).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from sim_node.node import SimNode
    from visionpf_ros.nodes.runner import make_executor

    context = Context()
    rclpy.init(context=context)
    child = None
    nodes = []
    try:
        sim = SimNode(context=context, cli_args=PARAMS_FILE, parameter_overrides=[
            Parameter("timing_mode", value="lockstep"),
            Parameter("duration", value=float(sim_seconds)),
            Parameter("lockstep_timeout", value=2.0)])
        nodes.append(sim)
        if peers is None:
            child = subprocess.Popen([sys.executable, __file__,
                                      "--peer", "full" if HAVE_FULL else "echo",
                                      "--executor", executor_name])
        else:
            nodes.extend(make_peers(peers, context))
        executor = make_executor(executor_name, context)
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + 60.0
        while sim.sim_time_ns == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        start = time.perf_counter()
        t0 = sim.sim_time_ns / 1e9
        deadline = time.monotonic() + 600.0
        while not sim.finished and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        wall = time.perf_counter() - start
        if not sim.finished:
            return float("nan")
        return (sim.sim_time_ns / 1e9 - t0) / wall
    finally:
        if child is not None:
            child.terminate()
            child.wait(timeout=10)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def run_peer(kind: str, executor_name: str) -> None:
    import rclpy
    from rclpy.context import Context

    from visionpf_ros.nodes.runner import make_executor

    context = Context()
    rclpy.init(context=context)
    nodes = make_peers(kind, context)
    executor = make_executor(executor_name, context)
    for node in nodes:
        executor.add_node(node)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))  # leave the spin loop cleanly
    try:
        while context.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def _have_full() -> bool:
    try:
        import visionpf_ros.nodes.controller  # noqa: F401
        import visionpf_ros.nodes.line_detector  # noqa: F401
    except ImportError as exc:
        print(f"(detector/controller not available: {exc}; using stand-ins)")
        return False
    return True


HAVE_FULL = False


def main() -> int:
    global HAVE_FULL
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sim-seconds", type=float, default=20.0,
                        help="sim seconds per lockstep run")
    parser.add_argument("--peer", choices=("echo", "full"), help=argparse.SUPPRESS)
    parser.add_argument("--executor", default="single", help=argparse.SUPPRESS)
    parser.add_argument("--skip-processes", action="store_true",
                        help="skip the cross-process runs")
    args = parser.parse_args()
    if args.peer:
        run_peer(args.peer, args.executor)
        return 0
    HAVE_FULL = _have_full()
    rows = [("physics alone (1 ms steps)", f"{bench_physics(args.sim_seconds):8.1f} x",
             ">= 150 x")]
    for encoding, frames, target in (("mono8", 200, "<= 3 ms"), ("bgr8", 50, "")):
        med, p99 = bench_render(frames, encoding)
        rows.append((f"render 640x480 {encoding} per frame",
                     f"{med:5.2f} ms median, {p99:5.2f} ms p99", target))
    for executor_name in ("single", "events"):
        label = "SingleThreadedExecutor" if executor_name == "single" else "EventsExecutor"
        rtf = bench_lockstep(args.sim_seconds, "echo", executor_name)
        rows.append((f"lockstep, 1 process, sim + echo, {label}", f"{rtf:8.1f} x", ""))
        if HAVE_FULL:
            rtf = bench_lockstep(args.sim_seconds, "full", executor_name)
            rows.append((f"lockstep, 1 process, sim + detector + controller, {label}",
                         f"{rtf:8.1f} x", ">= 10 x"))
        if not args.skip_processes:
            rtf = bench_lockstep(args.sim_seconds, None, executor_name)
            peers = "detector + controller" if HAVE_FULL else "echo"
            rows.append((f"lockstep, 2 processes, sim | {peers}, {label}", f"{rtf:8.1f} x",
                         ">= 5 x"))
    width = max(len(r[0]) for r in rows)
    print(f"\nsimulator benchmark, {args.sim_seconds:g} sim s per lockstep run, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    for name, value, target in rows:
        print(f"  {name:<{width}}  {value:<36} {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
