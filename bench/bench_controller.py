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
Controller benchmarks (figures printed, nothing asserted).

1. Step cost [us]: the node's timer body without DDS (ControllerSupervisor.step: safety
   checks, prediction, law, state dict), the same plus message construction and publish
   with no subscriber, and the law alone (FeaturePredictor.predict +
   PathFollowingController.step), side by side in one run.
2. 100 Hz timer period error in wall-clock mode while a 640x480 mono8 camera stream flows
   (camera 10 Hz + odometry 50 Hz from one process, line_detector in another, the
   controller in this one), SingleThreadedExecutor vs rclpy.experimental.EventsExecutor;
   also everything in one executor. CPU of this process.
3. End-to-end latency, image stamp -> first torque computed with that frame, across the
   three processes (from /controller/state's frame_stamp), and its part up to the arrival
   of /line_features.

5. ``--load N``: ticks under load (issue 14, item 12). The controller as its own process
   on the wall clock (camera and detector processes as in 2, plus N processes that each
   spin a core), an independent subscriber in this process timing every /wheel_torques:
   torques per second (the promise: 100), gaps above 15 / 50 ms, the largest gap, and
   the load average; for both executors, with and without ``--priority 50`` (SCHED_FIFO).
   The counter runs under SCHED_FIFO when allowed, so its own delays stay out.

    ROS_DOMAIN_ID=<id> ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python bench/bench_controller.py [--scenario | --load 3]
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
sys.path.insert(0, str(REPO))

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402


WIDTH, HEIGHT, FOCAL = 640, 480, 160.0


def pct(values, q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def fmt_us(values) -> str:
    v = np.asarray(values) * 1e6
    return f"median {np.median(v):7.1f}  p99 {np.percentile(v, 99):7.1f}  max {v.max():7.1f}"


def fmt_ms(values) -> str:
    v = np.asarray(values) * 1e3
    return f"median {np.median(v):6.3f}  p99 {np.percentile(v, 99):6.3f}  max {v.max():6.3f} ms"


# --- 1. step cost --------------------------------------------------------------------------

def bench_step(n: int) -> None:
    from visionpf_ros.core.control.controller import PathFollowingController
    from visionpf_ros.core.control.laws import Reference
    from visionpf_ros.core.control.predictor import FeaturePredictor
    from visionpf_ros.nodes.controller import ControllerNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = ControllerNode(context=ctx, autostart=True, parameter_overrides=[
            Parameter("use_sim_time", value=False),
            Parameter("future_stamp_tolerance", value=10.0), Parameter("mass", value=5.0),
            Parameter("inertia", value=0.5), Parameter("gamma", value=0.5)])
        dt = 0.001  # [s] of "time" per step; every stamp stays in the past of the wall clock
        t0 = node.get_clock().now().nanoseconds * 1e-9 - n * dt - 1.0
        core = PathFollowingController(node.supervisor.controller.config)
        pred = FeaturePredictor(core.estimates.gamma)
        t_node, t_pub, t_core = [], [], []
        rho, theta = 1.0, 0.5
        for i in range(n):
            now = t0 + i * dt
            v, w = 0.5 + 0.1 * math.sin(0.01 * i), 0.2 * math.cos(0.01 * i)
            # the inputs as the node's callbacks hand them over, received at the step's time
            if i % 2 == 0:
                node.supervisor.on_odometry(now, v, w, now)
                pred.add_odometry(now, v, w)
            if i % 10 == 0:
                rho, theta = 0.9 * rho, 0.9 * theta
                node.supervisor.on_features(now, rho, theta, 1.0, now)
                pred.gamma = core.estimates.gamma
                pred.add_frame(now, *core.centred_features(rho, theta))
            a = time.perf_counter()
            result = node.supervisor.step(now)
            b = time.perf_counter()
            node._emit(node.get_clock().now().to_msg(), result)
            c = time.perf_counter()
            r, th = pred.predict(now)
            core.step(r, th, v, w, Reference(0.5), 0.01)
            pred.gamma = core.estimates.gamma
            d = time.perf_counter()
            t_node.append(b - a)
            t_pub.append(c - a)
            t_core.append(d - c)
        assert result.unsafe_reason is None, "the benchmark must time the active path"
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    skip = n // 10  # warm-up
    print(f"\n[1] controller step cost over {n - skip} steps [us]")
    print(f"  supervisor step, no DDS            {fmt_us(t_node[skip:])}")
    print(f"  supervisor step + 3 publishes      {fmt_us(t_pub[skip:])}")
    print(f"  law alone (predict + step)         {fmt_us(t_core[skip:])}")


# --- helper processes ----------------------------------------------------------------------

def camera_process(rate_image: float, rate_odom: float) -> int:
    """Publish a 640x480 mono8 stream with a dark line, CameraInfo and odometry (wall time)."""
    import cv2
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import CameraInfo, Image

    rclpy.init()
    node = Node("bench_camera")
    qos = 5
    img_pub = node.create_publisher(Image, "/camera/image_raw", qos)
    info_pub = node.create_publisher(CameraInfo, "/camera/camera_info", qos)
    odom_pub = node.create_publisher(Odometry, "/odom", 10)
    frames = []
    for k in range(8):  # a line swinging a little, 8 px wide
        img = np.full((HEIGHT, WIDTH), 170, np.uint8)
        shift = int(40 * math.sin(k))
        cv2.line(img, (WIDTH // 2 + shift - 60, HEIGHT - 1), (WIDTH // 2 + shift + 60, 0), 40, 8)
        noise = np.random.default_rng(k).normal(0, 3, img.shape)
        img = np.clip(img.astype(np.int16) + noise, 0, 255)
        frames.append(img.astype(np.uint8).tobytes())
    info = CameraInfo(width=WIDTH, height=HEIGHT, distortion_model="plumb_bob",
                      d=[0.0] * 5,
                      k=[FOCAL, 0.0, (WIDTH - 1) / 2, 0.0, FOCAL, (HEIGHT - 1) / 2,
                         0.0, 0.0, 1.0],
                      p=[FOCAL, 0.0, (WIDTH - 1) / 2, 0.0, 0.0, FOCAL, (HEIGHT - 1) / 2, 0.0,
                         0.0, 0.0, 1.0, 0.0],
                      r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    count = [0]

    def on_image() -> None:
        stamp = node.get_clock().now().to_msg()
        img = Image(height=HEIGHT, width=WIDTH, encoding="mono8", step=WIDTH,
                    data=frames[count[0] % len(frames)])
        img.header.stamp = info.header.stamp = stamp
        img.header.frame_id = info.header.frame_id = "camera_optical_frame"
        img_pub.publish(img)
        info_pub.publish(info)
        count[0] += 1

    def on_odom() -> None:
        msg = Odometry()
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = 0.5, 0.05
        odom_pub.publish(msg)

    node.create_timer(1.0 / rate_image, on_image)
    node.create_timer(1.0 / rate_odom, on_odom)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    try:
        rclpy.spin(node)
    except Exception:  # shutdown by signal
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def spawn(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def detector_args() -> list[str]:
    return ["-m", "visionpf_ros.nodes.line_detector", "--ros-args", "--params-file",
            str(REPO / "config" / "paper.yaml"), "-p", "use_sim_time:=false"]


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


# --- 2 + 3. timer period error, end-to-end latency -----------------------------------------

def run_loop(kind: str, in_process: bool, seconds: float, bare: bool = False) -> dict:
    """``bare``: a Node with an empty 100 Hz timer instead of the controller (the baseline)."""
    from rclpy.node import Node

    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.runner import make_executor

    class BareTimer(Node):
        def __init__(self, **kw) -> None:
            super().__init__("bench_bare_timer", **kw)
            self.ticks: list[float] = []
            self.arrivals: list[float] = []
            self.latencies: list[float] = [math.nan] * 5
            self.create_timer(0.01, lambda: self.ticks.append(time.monotonic()))

    class TimedController(ControllerNode):
        def __init__(self, **kw) -> None:
            self.ticks: list[float] = []
            self.arrivals: list[float] = []  # /line_features arrival - image stamp [s]
            self.latencies: list[float] = []  # image stamp -> first torque with that frame [s]
            self._seen_frame = None
            super().__init__(**kw)

        def _on_timer(self) -> None:
            self.ticks.append(time.monotonic())
            super()._on_timer()
            anchor = self.supervisor.predictor.anchor
            if (anchor is not None and anchor.stamp != self._seen_frame
                    and self.supervisor.unsafe_reason is None):
                self._seen_frame = anchor.stamp
                self.latencies.append(time.time() - anchor.stamp)

        def _on_features(self, read, msg) -> None:
            stamp = msg.header.stamp
            self.arrivals.append(time.time() - (stamp.sec + 1e-9 * stamp.nanosec))
            super()._on_features(read, msg)

    procs: list[subprocess.Popen] = []
    ctx = Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        executor = make_executor(kind, ctx)
        if in_process:
            from visionpf_ros.nodes.line_detector import LineDetectorNode

            procs.append(spawn([__file__, "--role", "camera"]))  # the camera stays a camera
            det = LineDetectorNode(context=ctx, cli_args=detector_args()[2:])
            nodes.append(det)
            executor.add_node(det)
        else:
            procs.append(spawn([__file__, "--role", "camera"]))
            procs.append(spawn(detector_args()))
        if bare:
            ctrl = BareTimer(context=ctx)
        else:
            ctrl = TimedController(context=ctx, autostart=True, parameter_overrides=[
                Parameter("use_sim_time", value=False)])
        nodes.append(ctrl)
        executor.add_node(ctrl)
        # warm up until frames flow, then measure
        end = time.monotonic() + 20.0
        while time.monotonic() < end and len(ctrl.latencies) < 5:
            executor.spin_once(timeout_sec=0.05)
        if bare:  # give the stream time to flow
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
        ctrl.ticks.clear(), ctrl.latencies.clear(), ctrl.arrivals.clear()
        cpu0, wall0 = time.process_time(), time.monotonic()
        end = wall0 + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        cpu = (time.process_time() - cpu0) / (time.monotonic() - wall0)
        executor.shutdown(timeout_sec=1.0)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop(procs)
    periods = np.diff(ctrl.ticks)
    return {"period_err": np.abs(periods - 0.01), "n": len(periods), "cpu": cpu,
            "latency": ctrl.latencies, "arrival": ctrl.arrivals}


# --- 5. ticks under background load ----------------------------------------------------------

BURN = "while True:\n    pass\n"


def _fifo(priority: int) -> bool:
    """SCHED_FIFO (priority > 0) or back to SCHED_OTHER for this thread; False if refused."""
    try:
        if priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return True
    except (PermissionError, OSError):
        return False


def run_load(kind: str, n_load: int, seconds: float, priority: int = 0) -> dict:
    """
    Arrival times of /wheel_torques from a controller process, N busy processes around.

    The counter (this process, and the DDS threads it starts) runs under SCHED_FIFO 60 when
    allowed, so that its own delays stay out of the figures; the children are started
    before, under normal scheduling.
    """
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    procs = [spawn(["-c", BURN]) for _ in range(n_load)]
    procs.append(spawn([__file__, "--role", "camera"]))
    procs.append(spawn(detector_args()))
    procs.append(spawn(["-m", "visionpf_ros.nodes.controller", "--executor", kind,
                        "--priority", str(priority), "--ros-args",
                        "--params-file", str(REPO / "config" / "paper.yaml"),
                        "-p", "use_sim_time:=false"]))
    counter_rt = _fifo(60)
    ctx = Context()
    rclpy.init(context=ctx)
    arrivals: list[float] = []
    try:
        node = Node("bench_torque_counter", context=ctx)
        node.create_subscription(Float64MultiArray, "/wheel_torques",
                                 lambda _m: arrivals.append(time.monotonic()), 100)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        end = time.monotonic() + 30.0
        while time.monotonic() < end and not arrivals:
            executor.spin_once(timeout_sec=0.05)
        warm = time.monotonic() + 2.0
        while time.monotonic() < warm:
            executor.spin_once(timeout_sec=0.05)
        arrivals.clear()
        start = time.monotonic()
        while time.monotonic() < start + seconds:
            executor.spin_once(timeout_sec=0.05)
        load = os.getloadavg()[0]
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        _fifo(0)
        stop(procs)
    gaps = np.diff(arrivals) if len(arrivals) > 1 else np.array([math.inf])
    return {"rate": len(arrivals) / seconds, "gaps15": int(np.sum(gaps > 0.015)),
            "gaps50": int(np.sum(gaps > 0.050)), "max": float(gaps.max()),
            "p99": pct(gaps, 99), "load": load, "counter_rt": counter_rt}


def load_bench(n_load: int, seconds: float) -> None:
    print(f"\n[5] /wheel_torques under load: controller process on the wall clock, camera + "
          f"detector processes, {n_load} busy processes, {seconds:.0f} s each")
    for kind, priority in (("single", 0), ("events", 0), ("single", 50), ("events", 50)):
        r = run_load(kind, n_load, seconds, priority)
        how = f"{kind} --priority {priority}" if priority else kind
        print(f"  {how:20s}: {r['rate']:.1f} torques/s, interval p99 {1e3 * r['p99']:.1f} ms, "
              f"max {1e3 * r['max']:.1f} ms, gaps > 15 ms {r['gaps15']}, > 50 ms {r['gaps50']} "
              f"(load average {r['load']:.1f}; counter SCHED_FIFO: {r['counter_rt']})")


# --- 4. the paper scenario's closed-loop figures ---------------------------------------------

SCENARIO_CASES = {
    "adaptive, 50% off": {"mode": "adaptive", "mass": 5.0, "inertia": 0.5, "gamma": 0.5},
    "dynamic, 50% off": {"mode": "dynamic", "mass": 5.0, "inertia": 0.5, "gamma": 0.5},
    "dynamic, exact": {"mode": "dynamic", "mass": 10.0, "inertia": 1.0, "gamma": 1.0},
}


def run_scenario(controller_params: dict, v_d: float, duration: float, tol: float = 0.05) -> dict:
    """
    Run sim (lockstep) + line_detector + controller in one SingleThreadedExecutor.

    With config/paper.yaml; figures from the ground-truth features and the applied torques.
    """
    from geometry_msgs.msg import PointStamped
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    from sim_node.node import SimNode
    from visionpf_ros.nodes.controller import ControllerNode
    from visionpf_ros.nodes.line_detector import LineDetectorNode

    cli = ["--ros-args", "--params-file", str(REPO / "config" / "paper.yaml")]
    ctx = Context()
    rclpy.init(context=ctx)
    nodes = []
    try:
        obs = Node("bench_observer", context=ctx)
        truth, torques = [], []
        obs.create_subscription(
            PointStamped, "/sim/ground_truth/line_features", lambda m: truth.append(
                (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.point.x, m.point.y)), 50)
        obs.create_subscription(Float64MultiArray, "/wheel_torques",
                                lambda m: torques.append(tuple(m.data)), 50)
        nodes.append(obs)
        nodes.append(LineDetectorNode(context=ctx, cli_args=cli))
        ctrl = ControllerNode(context=ctx, cli_args=cli, autostart=True, parameter_overrides=[
            Parameter(k, value=v) for k, v in {**controller_params, "v_d": float(v_d)}.items()])
        nodes.append(ctrl)
        sim = SimNode(context=ctx, cli_args=cli, parameter_overrides=[
            Parameter("timing_mode", value="lockstep"),
            Parameter("duration", value=float(duration)),
            Parameter("lockstep_timeout", value=2.0)])
        nodes.append(sim)
        executor = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            executor.add_node(n)
        wall0 = time.monotonic()
        while not sim.finished and time.monotonic() - wall0 < 10 * duration + 60:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        wall = time.monotonic() - wall0
        est = ctrl.supervisor.controller.estimates.as_dict()
        executor.shutdown(timeout_sec=1.0)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    a = np.array(truth)
    bad = np.flatnonzero((np.abs(a[:, 1]) >= tol) | (np.abs(a[:, 2]) >= tol))
    if bad.size == 0:
        settle = a[0, 0]
    else:
        settle = a[bad[-1] + 1, 0] if bad[-1] + 1 < len(a) else math.inf
    tau = np.array(torques)
    return {"settle": settle, "iae_rho": float(np.sum(np.abs(a[:, 1])) * 0.1),
            "tau_peak": float(np.max(np.abs(tau))), "tau_rms": float(np.sqrt(np.mean(tau ** 2))),
            "final": (a[-1, 1], a[-1, 2]), "est": est, "wall": wall, "t_end": a[-1, 0]}


def scenario(duration: float) -> None:
    print("\n[4] paper scenario, sim + detector + controller (lockstep, one executor), "
          f"{duration:.0f} s; "
          "settling = |rho|, |theta| < 0.05 for good; true gamma, q1..q4 = 1, 0.5, 0.5, 0.2, 2.5")
    print(f"  {'case':20s} {'v_d':>4s} {'settle s':>8s} {'IAE rho':>8s} {'peak tau':>8s} "
          f"{'RMS tau':>8s}"
          f"  final estimates (gamma q1 q2 q3 q4)")
    for v_d in (0.5, 2.0):
        for name, params in SCENARIO_CASES.items():
            r = run_scenario(params, v_d, duration)
            e = r["est"]
            print(f"  {name:20s} {v_d:4.1f} {r['settle']:8.2f} {r['iae_rho']:8.3f} "
                  f"{r['tau_peak']:8.2f} {r['tau_rms']:8.3f}  {e['gamma']:.3f} {e['q1']:.3f} "
                  f"{e['q2']:.3f} {e['q3']:.3f} "
                  f"{e['q4']:.3f}   (wall {r['wall']:.0f} s)", flush=True)


# --- 6. tracks: regulated speed, robust adaptation, the stop (issue 30) ----------------------

VISIBLE_LENGTH = 1.5  # [m] of tape the camera sees ahead of the reference point (h = 1 m)
FIT_WINDOW = 0.4      # [m] config/track.yaml's curvature_window at h = 1 m
TRACK_YAML = REPO / "config" / "track.yaml"


def scurve_path():
    """Build the S-curve: 1 m straight, 0.6 m arc left, 1.5 m arc right, 1 m straight."""
    from visionpf_ros.core.geometry.path import Path, Segment

    segs = [Segment(0.0, 0.0, 0.0, 1.0, 0.0)]
    for radius, sign in ((0.6, 1.0), (1.5, -1.0)):
        x, y, h = segs[-1].end
        segs.append(Segment(x, y, h, radius * math.pi / 2, sign / radius))
    x, y, h = segs[-1].end
    segs.append(Segment(x, y, h, 1.0, 0.0))
    return Path(segs, closed=False)


def tight_loop_path():
    """Build the tight loop: an oval of 1.6 m straights and 0.4 m bends (closed)."""
    from visionpf_ros.core.geometry.path import Path

    return Path.from_waypoints([-1.2, -0.4, 1.2, -0.4, 1.2, 0.4, -1.2, 0.4], 0.4, True)


def track_values(**overrides) -> dict:
    """config/track.yaml's controller section (regulation on), with ``overrides``."""
    from visionpf_ros.bringup.params import load_parameter_file, node_parameters
    from visionpf_ros.core.control.supervisor import PARAMETERS

    values = PARAMETERS.defaults()
    values.update({k: v for k, v in node_parameters(
        load_parameter_file(TRACK_YAML), "controller", declared=PARAMETERS).items()
        if k in PARAMETERS})
    values.update(overrides)
    return values


UNREGULATED = {"regulate_curvature": False, "regulate_tape_end": False,
               "regulate_confidence": False}
EXACT = {"mass": 10.0, "inertia": 1.0, "gamma": 1.0}


def curvature_at(path, s: np.ndarray) -> np.ndarray:
    """Return the path's curvature at arc lengths s (wrapped or clamped as Path.points)."""
    s = np.mod(s, path.length) if path.closed else np.clip(s, 0.0, path.length)
    starts = np.concatenate(([0.0], np.cumsum([g.length for g in path.segments])))
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(path.segments) - 1)
    return np.array([path.segments[i].kappa for i in k])


def window_kappa(path, s: float, window: float = FIT_WINDOW) -> float:
    """Return the curvature a circle fit sees: the mean over +-window of arc."""
    return float(np.mean(curvature_at(path, s + np.linspace(-window, window, 33))))


def bend_preview(path, s: float, decel: float, lateral: float, ahead: float = VISIBLE_LENGTH,
                 floor: float = 0.1) -> tuple[float, float]:
    """Return the sharpest bend in view (ground truth): (kappa, distance) of the tightest limit."""
    d = np.linspace(0.0, ahead, 31)
    if not path.closed:
        d = d[s + d <= path.length]
    k = np.abs(curvature_at(path, s + d))
    v_bend = np.maximum(np.sqrt(lateral / np.maximum(k, 1e-9)), floor)
    i = int(np.argmin(v_bend ** 2 + 2.0 * decel * d))
    return float(k[i]), float(d[i])


def run_track(path, values: dict, duration: float, start_s: float = 0.0,
              stop_after: float | None = None, start_speed: float = 0.0,
              features: str = "truth", preview: bool = True) -> dict:
    """
    Close the core supervisor around the reference plant on ``path`` (no DDS, no camera).

    Ground-truth features (the nearest point's rho, theta; kappa the nearest point's with
    ``features`` "truth", the mean over the detector's fit window with "window": a circle
    fitted to the tape in view sees a bend coming) at 10 Hz, odometry at 50 Hz, control at
    100 Hz, the tape's end (Range semantics) with each frame; ``preview``: the sharpest
    bend within the visible length from the path (ground truth). The true robot: 10 kg,
    1 kg m^2, gamma 1. ``stop_after`` [s]: the features stop then (outage).
    """
    from visionpf_ros.core.control.plant import ReferencePlant
    from visionpf_ros.core.control.robot import RobotParams
    from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor

    sup = ControllerSupervisor(PARAMETERS.build(values))
    plant = ReferencePlant(RobotParams())
    x0, y0 = path.points(np.array([start_s]))
    p0 = path.nearest(float(x0[0]), float(y0[0]))
    state = np.array([p0.x, p0.y, p0.heading, start_speed, 0.0])
    rows = []  # t, d, s, v, tau_l, tau_r, saturated, v_d, braking
    s_prev, s_total, laps_t = p0.s, 0.0, []
    for k in range(int(round(duration / 0.01))):
        now = round(k * 0.01, 10)
        if k % 2 == 0:
            sup.on_odometry(now, state[3], state[4], now)
        near = path.nearest(state[0], state[1])
        ds = near.s - s_prev
        if path.closed:
            ds = (ds + path.length / 2) % path.length - path.length / 2
        s_total += ds
        s_prev = near.s
        if path.closed and s_total >= (len(laps_t) + 1) * path.length:
            laps_t.append(now)
        outage = stop_after is not None and now >= stop_after
        if k % 10 == 0 and not outage:
            rho, theta, kappa, _ = path.features(state[0], state[1], state[2])
            if features == "window":
                kappa = window_kappa(path, near.s)
            past = near.beyond_end if not path.closed else 0.0
            bend = None
            if preview:
                bend = bend_preview(path, near.s, values["regulation_decel"],
                                    values["max_lateral_accel"])
            if past < 0.3:
                sup.on_features(now, rho, theta, 1.0, now, kappa, preview=bend)
            else:
                sup.on_features(now, math.nan, math.nan, 0.0, now, 0.0)
            end = math.inf
            if not path.closed:
                ahead = path.length - near.s - past
                end = max(ahead, 0.0) if ahead <= VISIBLE_LENGTH else math.inf
            sup.on_tape_end(now, end, VISIBLE_LENGTH, now)
        r = sup.step(now)
        st = r.state
        past = near.beyond_end if not path.closed and near.s > path.length / 2 else 0.0
        rows.append((now, near.distance if past == 0.0 else math.nan, s_total + past, state[3],
                     r.torques[0], r.torques[1], st["saturated"], st["v_d"], st["braking"]))
        state = plant.step(state, *r.torques, 0.01)
    a = np.array(rows)
    est = sup.controller.estimates.as_tuple()
    bounds = sup.controller._bounds
    inside = all(lo <= x <= hi for x, (lo, hi) in zip(est, bounds))
    at_bound = any(x <= lo * 1.0001 or x >= hi * 0.9999 for x, (lo, hi) in zip(est, bounds))
    return {"t": a[:, 0], "d": a[:, 1], "s": a[:, 2], "v": a[:, 3], "tau": a[:, 4:6],
            "saturated": a[:, 6], "v_d": a[:, 7], "braking": a[:, 8], "estimates": est,
            "inside": inside, "at_bound": at_bound, "laps": laps_t, "sup": sup,
            "state": state}


def track_figures(r: dict, path, settle: float = 0.0) -> dict:
    m = r["t"] >= settle
    d = np.abs(r["d"][m & (np.abs(r["v"]) > 0.02)])
    d = d[np.isfinite(d)]  # on the tape, moving (at rest at the end rho cannot converge)
    tau = r["tau"][m]
    out = {"xt_rms_cm": 100 * float(np.sqrt(np.mean(d ** 2))), "xt_max_cm": 100 * float(d.max()),
           "tau_rms": float(np.sqrt(np.mean(tau ** 2))),
           "sat_pct": 100 * float(np.mean(r["saturated"][m] > 0.5))}
    if not path.closed:
        out["overshoot_cm"] = 100 * (float(r["s"][-1]) - path.length)
    if r["laps"]:
        laps = np.diff([0.0, *r["laps"]])
        out["lap_s"] = float(np.median(laps))
    return out


def tracks(duration: float) -> None:
    """S-curve at 0.3 / 0.5 / 1.0 m/s and the tight loop at 1 m/s: issue 30's targets."""
    print("\n[6] tracks, core supervisor + reference plant, ground-truth features "
          "(nearest point) and bend preview, config/track.yaml (50 % off), visible length "
          f"{VISIBLE_LENGTH} m")
    scurve = scurve_path()
    print(f"  S-curve ({scurve.length:.2f} m, open): stop at the end, cross-track")
    for v_d in (0.3, 0.5, 1.0):
        for name, extra, preview in (("regulated", {}, True), ("no preview", {}, False),
                                     ("unregulated", UNREGULATED, True)):
            r = run_track(scurve, track_values(v_d=v_d, **extra), scurve.length / v_d + 12.0,
                          preview=preview)
            f = track_figures(r, scurve)
            print(f"    {v_d:3.1f} m/s {name:12s} overshoot {f['overshoot_cm']:7.1f} cm  "
                  f"x-track RMS {f['xt_rms_cm']:5.2f} max {f['xt_max_cm']:5.2f} cm  "
                  f"tau RMS {f['tau_rms']:5.2f}  sat {f['sat_pct']:5.1f} %", flush=True)
    loop = tight_loop_path()
    print(f"  tight loop ({loop.length:.2f} m, 0.4 m bends) at 1 m/s requested, {duration} s")
    none = {"adaptation_modification": "none"}
    cases = {
        "exact dynamic, unregulated": {**EXACT, "mode": "dynamic", **UNREGULATED},
        "exact dynamic, regulated": {**EXACT, "mode": "dynamic"},
        "adaptive (paper), unregulated": {**none, **UNREGULATED},
        "adaptive (paper), regulated": none,
        "adaptive+sigma, unregulated": UNREGULATED,
        "adaptive+sigma, regulated": {},
        "adaptive+e-mod, regulated": {"adaptation_modification": "e_modification",
                                      "adaptation_sigma": 3.0},
        "adaptive+dead zone, regulated": {**none, "adaptation_dead_zone": 0.05},
        "regulated, no preview": {"preview": False},
    }
    for name, extra in cases.items():
        extra = dict(extra)
        preview = extra.pop("preview", True)
        r = run_track(loop, track_values(v_d=1.0, **extra), duration, preview=preview)
        f = track_figures(r, loop, settle=5.0)
        est = " ".join(f"{x:.3g}" for x in r["estimates"])
        print(f"    {name:28s} x-track RMS {f['xt_rms_cm']:5.2f} max {f['xt_max_cm']:5.2f} cm  "
              f"tau RMS {f['tau_rms']:5.2f}  sat {f['sat_pct']:5.1f} %  "
              f"lap {f.get('lap_s', math.nan):5.2f} s ({len(r['laps'])} laps)  "
              f"estimates {est} {'inside' if r['inside'] else 'OUT'}"
              f"{' at a bound' if r['at_bound'] else ''}", flush=True)


def stops() -> None:
    """Measure the controlled stop after the paper law's convergence (30 s), from 0.5 and 2 m/s."""
    from visionpf_ros.core.geometry.path import Path, Segment

    print("\n[7] controlled stop after 30 s of the paper law (straight tape, 50 % off), "
          "core + reference plant; peak deceleration over 20 ms odometry intervals")
    line = Path([Segment(0.0, 0.0, 0.0, 200.0, 0.0)], closed=False)
    for v_d in (0.5, 2.0):
        values = {**track_values(v_d=v_d, **UNREGULATED), "k_theta": 1.0, "k_w": 1.0,
                  "k_v": 1.0, "k_delta": 1.0, "adaptation_modification": "none"}
        r = run_track(line, values, 36.0, stop_after=30.0)
        brake = np.flatnonzero(r["braking"] > 0.5)
        i0 = brake[0]
        v = r["v"][i0::2]
        decel = -np.diff(v) / 0.02
        rest = np.flatnonzero(np.abs(r["v"][i0:]) < 0.005)
        i1 = i0 + (rest[0] if rest.size else len(r["v"]) - 1 - i0)
        dist = r["s"][i1] - r["s"][i0]
        print(f"    from {r['v'][i0]:4.2f} m/s: peak decel {decel.max():5.2f} m/s^2, "
              f"distance {dist:5.3f} m (ramp alone {r['v'][i0] ** 2 / 2:5.3f}), "
              f"time {r['t'][i1] - r['t'][i0]:4.2f} s, q4 at the stop "
              f"{r['estimates'][4]:.2f} (true 2.5), identified p2 "
              f"{r['sup']._stop_loop.p2:.2f}", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", default="bench")
    ap.add_argument("--scenario", action="store_true",
                    help="only the closed-loop scenario figures")
    ap.add_argument("--duration", type=float, default=30.0, help="scenario sim seconds")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--tracks", action="store_true",
                    help="only the track figures (core + reference plant, issue 30)")
    ap.add_argument("--load", type=int, default=None, metavar="N",
                    help="only the ticks under load, with N busy processes (0: none)")
    args = ap.parse_args()
    if args.role == "camera":
        return camera_process(10.0, 50.0)
    print(f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')}  cores={os.cpu_count()}  "
          f"load={os.getloadavg()[0]:.2f}")
    if args.scenario:
        scenario(args.duration)
        return 0
    if args.tracks:
        stops()
        tracks(args.duration)
        return 0
    if args.load is not None:
        load_bench(args.load, args.seconds)
        return 0
    bench_step(args.steps)
    print(f"\n[2] 100 Hz timer period error, wall clock, 640x480 mono8 at 10 Hz flowing, "
          f"{args.seconds:.0f} s each")
    results = {}
    for in_process, bare in ((False, True), (False, False), (True, False)):
        for kind in ("single", "events"):
            r = run_loop(kind, in_process, args.seconds, bare)
            results[(kind, in_process, bare)] = r
            where = ("bare 100 Hz timer (baseline)" if bare else
                     "controller, detector in this executor" if in_process else
                     "controller, detector in own process")
            print(f"  {kind:6s} {where:38s}: {fmt_ms(r['period_err'])}  "
                  f"({r['n']} periods, CPU {100 * r['cpu']:.1f} %)")
    print("\n[3] image stamp -> first torque computed with that frame "
          "(camera, detector, controller in 3 processes)")
    for kind in ("single", "events"):
        r = results[(kind, False, False)]
        if r["latency"]:
            print(f"  {kind:6s}: features arrive {fmt_ms(r['arrival'])}; "
                  f"first torque {fmt_ms(r['latency'])}  ({len(r['latency'])} frames)")
        else:
            print(f"  {kind:6s}: no frame reached the controller (is the detector running?)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
