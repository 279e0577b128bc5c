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

    .venv/bin/python bench/bench_sim.py --frame-cost [tight_loop oval]

The cost of a world's frame (docs/benchmarks.md section 10.2): per frame, CPU ms (median over
poses along the tape) of the tape's distance field (the vectorised one and the per-segment
loop it replaced, side by side), the whole render and the ground truth's nearest point; then
the sweep's core-fidelity run of the world (issue 30's robust sweep, seed 0, 40 sim s) as a
real-time factor of wall and of CPU time.

    .venv/bin/python bench/bench_sim.py --startup [--repeat 5]

The in-process system's start-up: ``experiment --cases adaptive --duration 1 --no-images``
in a fresh process, the wall and CPU seconds to its imports and to the first spin of the
system (nodes made), cold (empty bake cache) and warm; medians of ``--repeat`` runs.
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


def reference_tape_distance(renderer, path, x: float, y: float, yaw: float) -> np.ndarray:
    """Compute the renderer's tape distance as before the vectorisation (segment by segment)."""
    cx, cy, psi = renderer.camera_pose(x, y, yaw)
    c, s = math.cos(psi), math.sin(psi)
    half = 0.5 * renderer.appearance.tape_width
    view = (cx, cy, renderer._view_radius)

    def field(px, py):
        best = np.full(np.shape(px), 1e6)
        for i in range(len(path.segments)):
            bx, by, br = path.bounding_circle(i)
            if math.hypot(bx - view[0], by - view[1]) > br + view[2] + 4.0 * half:
                continue
            g = path.segments[i]
            signed, _, along = g.project(px, py)
            d = np.abs(signed)
            if not path.closed and i == 0:
                d = np.maximum(d, half - along)
            if not path.closed and i == len(path.segments) - 1:
                d = np.maximum(d, half + along - g.length)
            np.minimum(best, d, out=best)
        return best

    bcx, bcy = renderer._block_cx, renderer._block_cy
    coarse = field(cx + c * bcx - s * bcy, cy + s * bcx + c * bcy)
    near = coarse <= renderer._block_r + half + 2.0 * renderer._block_margin
    px, py = renderer._block_px[near], renderer._block_py[near]
    fine = field(cx + c * px - s * py, cy + s * px + c * py)
    k, (h, w) = renderer._block, renderer.shape
    blocks = np.full((h // k * (w // k), k * k), 1e3, dtype=np.float32)
    blocks[near] = fine
    return blocks.reshape(h // k, w // k, k, k).transpose(0, 2, 1, 3).reshape(h, w)


def reference_nearest(path, x: float, y: float) -> float:
    """Signed distance of the nearest point as before the vectorisation (one segment a call)."""
    best = None
    px, py = np.array([x]), np.array([y])
    for g in path.segments:
        d = float(g.project(px, py)[0][0])
        if best is None or abs(d) < abs(best) - 1e-12:
            best = d
    return best


def _cpu_ms(call, items, repeat: int = 3) -> float:
    """Median CPU milliseconds of ``call(item)`` over ``items`` (best of ``repeat`` rounds)."""
    best = float("inf")
    for _ in range(repeat):
        times = []
        for item in items:
            start = time.process_time()
            call(item)
            times.append(time.process_time() - start)
        best = min(best, float(np.median(times)))
    return best * 1e3


def core_run(world: str, sim_seconds: float = 40.0) -> tuple[float, float, float]:
    """(sim s, wall s, CPU s) of the core-fidelity run of issue 30's sweep (seed 0) on a world."""
    import yaml

    from visionpf_ros.sweep import worker
    from visionpf_ros.sweep.cli import build_jobs
    from visionpf_ros.sweep.spec import parse_spec

    spec_file = REPO / "config" / "sweep_robust.yaml"
    document = yaml.safe_load(spec_file.read_text(encoding="utf-8"))
    document["factors"]["world"] = {"value": f"worlds/{world}.yaml"}
    document.update(runs=1, duration=sim_seconds)
    _, jobs = build_jobs(parse_spec(document, str(spec_file)))
    worker.warm_up("core")
    wall, cpu = time.perf_counter(), time.process_time()
    rows = worker.execute(jobs[0])
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return sum(r["sim_time_s"] for r in rows), wall, cpu


def bench_frame_cost(worlds: list[str]) -> None:
    from sim_node.config import PARAMETERS
    from sim_node.simulation import Simulation

    print(f"\nframe cost, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} "
          "(CPU ms per frame, median over 40 poses along the tape)")
    for world in worlds:
        sim = Simulation(PARAMETERS.build(
            {"world_file": str(REPO / "config" / "worlds" / f"{world}.yaml")}))
        r, path = sim.renderer, sim.config.path
        x, y = path.points(np.linspace(0.0, path.length, 40, endpoint=False))
        poses = [(float(a), float(b), path.nearest(a, b).heading) for a, b in zip(x, y)]
        old = _cpu_ms(lambda p: reference_tape_distance(r, path, *p), poses, 1)
        new = _cpu_ms(lambda p: r.tape_distance_to_path(*p), poses)
        render = _cpu_ms(lambda p: r.render(*p), poses)
        truth = _cpu_ms(lambda p: path.nearest(p[0] + 0.02, p[1]), poses)
        old_truth = _cpu_ms(lambda p: reference_nearest(path, p[0] + 0.02, p[1]), poses)
        sim_s, wall, cpu = core_run(world)
        print(f"  {world}: {len(path.segments)} segments; tape distance {new:.2f} ms "
              f"(per-segment loop {old:.2f} ms, {old / new:.0f}x); render {render:.2f} ms; "
              f"nearest point {truth:.3f} ms (per segment {old_truth:.3f} ms); core run "
              f"{sim_s:g} sim s in {wall:.1f} s wall, {cpu:.1f} s CPU: "
              f"{sim_s / wall:.1f}x real time ({sim_s / cpu:.1f}x of CPU)")


def startup_child(output: str) -> None:
    """Run the experiment's one short case and print its phases (a fresh process)."""
    t0, c0 = time.perf_counter(), time.process_time()
    from visionpf_ros.bringup import system
    from visionpf_ros.experiment import plots, run

    phases = {"imports": (time.perf_counter() - t0, time.process_time() - c0)}
    spin = system.InProcessSystem.spin_until

    def first_spin(self, *args, **kwargs):
        phases.setdefault("system ready", (time.perf_counter() - t0, time.process_time() - c0))
        return spin(self, *args, **kwargs)

    system.InProcessSystem.spin_until = first_spin
    plots.plot_all = lambda runs, folder: {}  # figures are not start-up
    with open(os.devnull, "w") as quiet:
        stdout, sys.stdout = sys.stdout, quiet
        try:
            run.main(["--cases", "adaptive", "--duration", "1", "--no-images", "--no-progress",
                      "--output", output])
        finally:
            sys.stdout = stdout
    print("PHASES", " ".join(f"{k.replace(' ', '_')}={w:.3f},{c:.3f}"
                             for k, (w, c) in phases.items()))


def bench_startup(repeat: int) -> None:
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="bench_startup_"))
    results: dict[str, list[dict[str, tuple[float, float]]]] = {"cold": [], "warm": []}
    try:
        for k in range(repeat):
            for kind in ("cold", "warm"):
                cache = folder / f"cache{k}"
                if kind == "cold":
                    shutil.rmtree(cache, ignore_errors=True)
                env = {**os.environ, "VISIONPF_CACHE_DIR": str(cache),
                       "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
                out = subprocess.run([sys.executable, __file__, "--startup-child",
                                      str(folder / f"run_{kind}{k}")], env=env,
                                     capture_output=True, text=True, timeout=300)
                line = next((s for s in out.stdout.splitlines() if s.startswith("PHASES")), "")
                results[kind].append({name: tuple(map(float, value.split(",")))
                                      for name, value in (p.split("=") for p in line.split()[1:])})
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"\nstart-up of experiment --cases adaptive --duration 1 --no-images, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, median of {repeat}")
    for kind, runs in results.items():
        runs = [r for r in runs if "system_ready" in r]
        if not runs:
            print(f"  {kind}: failed")
            continue
        text = []
        for phase in ("imports", "system_ready"):
            wall = float(np.median([r[phase][0] for r in runs]))
            cpu = float(np.median([r[phase][1] for r in runs]))
            text.append(f"{phase.replace('_', ' ')} {wall:.2f} s wall / {cpu:.2f} s CPU")
        print(f"  {kind} bake cache: " + "; ".join(text))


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
    parser.add_argument("--frame-cost", nargs="*", metavar="WORLD", default=None,
                        help="only the frame cost of these config/worlds (default tight_loop "
                             "oval)")
    parser.add_argument("--startup", action="store_true", help="only the start-up phases")
    parser.add_argument("--repeat", type=int, default=5, help="start-up runs per kind")
    parser.add_argument("--startup-child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.peer:
        run_peer(args.peer, args.executor)
        return 0
    if args.startup_child:
        startup_child(args.startup_child)
        return 0
    if args.frame_cost is not None:
        bench_frame_cost(args.frame_cost or ["tight_loop", "oval"])
        return 0
    if args.startup:
        bench_startup(args.repeat)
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
