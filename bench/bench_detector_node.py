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
The real ``line_detector`` node on held-out-like frames: sensor_msgs/Image in, features out.

    .venv/bin/python bench/bench_detector_node.py [--frames 200] [--seed dev|N]
        [--detectors today=e2858bd,new=tree] [--cache DIR] [--timeout 20] [--in-process]

Frames: ``sim_node/floors.py``'s ``NODE_SET`` (the issue's second held-out set): groups of 5
frames share one robot's camera and mount, 32 of every 40 groups forward-tilted (0.10-0.40 m
up, 20-60 deg down), 8 downward (0.3-1.5 m up); straight tapes, arcs of 0.3-3 m, S-bends, tapes
ending in view, 10 % without tape, widths 1-5 cm (never told); half the frames' true camera is
1-2 deg and 0.5-1.5 cm off the told mount ("mount:off"). Per group and detector, the tree's node
runs in its own process (``python -m visionpf_ros.nodes.line_detector`` with the tree first on
PYTHONPATH), with its config/paper.yaml and the group's mount as parameters (``camera_*``,
``virtual_camera_height``), ``ground_projection`` for a tilted mount, ``curvature_enabled``
on, in a ROS domain no other run holds. Each frame is published as CameraInfo + Image (stamps
5 s apart: longer than ``continuity_timeout``, so no frame is tracked from an unrelated one);
``/line_features``, ``/curve_features`` and (when the node publishes it) ``/tape_end`` with
that stamp are read back. ``--in-process`` (the working tree only, no DDS: quick to iterate):
the same per group, the node's own ``FeaturePipeline``, ``CameraInput`` and ``FrameInput``
built from the same parameters, its messages built by ``nodes.messages`` as the node does, the
same scoring; on the dev seed it gives the node mode's table.

Scoring (``bench_detector_floors``'s): the truth is the tape's tangent at the reference point,
in the physical camera for a downward mount, the virtual camera for a tilted one. A line is a
hit within 1 deg / 3 px (downward) or 2 deg / 1 cm (tilted); a curve is a hit when its (rho,
theta) are and its curvature is within 0.25 1/m + 15 % on the floor; false: a line on a no-tape
frame. The tape's end: within 3 cm + 10 % of the truth's distance (frames that end in view).
Both topics carry the same tangent (docs/line_detector.md), so a curve hit is a line hit whose
curvature is within its tolerance too: the two columns differ only where the curvature misses
(dev seed 2: never; the largest curvature error of a line hit is 0.21 1/m).
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_detector_floors import (detector_tree, dump_evidence, FAR_FACTOR,  # noqa: E402
                                   feature_errors, generate, group_order, mode_of,
                                   scene_reliability, tolerance)
from sim_node.floors import Frame  # noqa: E402

NODE_DEV_SEED = 2
KAPPA_TOL_ABS, KAPPA_TOL_REL = 0.25, 0.15    # [1/m] and fraction of the floor curvature
END_TOL_ABS, END_TOL_REL = 0.03, 0.10        # [m] and fraction of the distance
STAMP_STEP = 5.0                             # [s] between frames


def node_parameter_values(frame: Frame) -> dict:
    """Return the parameters telling the node the frame's mount."""
    return dict(frame.mount, ground_projection=frame.tilted, curvature_enabled=True,
                use_sim_time=False)


def node_parameters(frame: Frame) -> list[str]:
    """Return the ``-p`` arguments telling the node the frame's mount."""
    out = []
    for k, v in node_parameter_values(frame).items():
        text = ("true" if v else "false") if isinstance(v, bool) else repr(float(v))
        out += ["-p", f"{k}:={text}"]
    return out


class Bench:
    """The benchmark's own node: publishes frames and reads the detector's outputs."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped, TwistWithCovarianceStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, Image, Range

        from visionpf_ros import topics

        self.rclpy, self.Image, self.CameraInfo = rclpy, Image, CameraInfo
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bench_detector_node", context=self.context)
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.image_pub = self.node.create_publisher(Image, topics.IMAGE, qos)
        self.info_pub = self.node.create_publisher(CameraInfo, topics.CAMERA_INFO, qos)
        self.got: dict[str, dict[float, object]] = {"line": {}, "curve": {}, "end": {}}
        for kind, kind_type, topic in (("line", PointStamped, topics.LINE_FEATURES),
                                       ("curve", TwistWithCovarianceStamped,
                                        topics.CURVE_FEATURES),
                                       ("end", Range, getattr(topics, "TAPE_END", "tape_end"))):
            self.node.create_subscription(kind_type, topic, self._keep(kind), qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.topics = topics

    def _keep(self, kind: str):
        def store(msg) -> None:
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.got[kind][round(stamp, 3)] = msg
        return store

    def spin_until(self, done, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def connected(self) -> bool:
        return (self.image_pub.get_subscription_count() > 0
                and self.info_pub.get_subscription_count() > 0
                and self.node.count_publishers(self.topics.LINE_FEATURES) > 0)

    def publish(self, frame: Frame, stamp: float) -> None:
        from builtin_interfaces.msg import Time

        t = Time(sec=int(stamp), nanosec=int(round((stamp % 1.0) * 1e9)))
        info = self.CameraInfo()
        info.header.stamp, info.header.frame_id = t, "camera_optical"
        info.width, info.height = frame.width, frame.height
        info.distortion_model = "plumb_bob"
        info.d = [float(v) for v in (frame.d or (0.0,) * 5)]
        info.k = [float(v) for v in frame.k]
        info.p = [frame.k[0], 0.0, frame.k[2], 0.0, 0.0, frame.k[4], frame.k[5], 0.0, 0.0, 0.0,
                  1.0, 0.0]
        image = self.Image()
        image.header = info.header
        image.width, image.height, image.encoding = frame.width, frame.height, frame.encoding
        image.step = frame.step
        image.data = frame.image.tobytes()   # bytes: an array is slow
        self.info_pub.publish(info)
        self.image_pub.publish(image)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def run_group(bench: Bench, tree: Path, frames: list[Frame], first_stamp: float,
              timeout: float) -> list[dict]:
    """Start the tree's node told the group's mount; publish its frames; read the outputs."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, "-m", "visionpf_ros.nodes.line_detector", "--ros-args",
           "--params-file", str(tree / "config" / "paper.yaml"), *node_parameters(frames[0]),
           "--log-level", "warn"]
    # cwd = the tree: ``python -m`` puts the working folder first on sys.path, so from anywhere
    # else a revision's node would import this checkout's package instead of its own
    proc = subprocess.Popen(cmd, env=env, cwd=str(tree), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    rows = []
    try:
        if not bench.spin_until(bench.connected, 60.0):
            raise RuntimeError(f"the node of {tree} did not connect: "
                               f"{proc.poll()} {proc.stderr.read() if proc.poll() else ''}")
        for i, frame in enumerate(frames):
            stamp = round(first_stamp + i * STAMP_STEP, 3)
            bench.publish(frame, stamp)
            ok = bench.spin_until(lambda: stamp in bench.got["line"]
                                  and stamp in bench.got["curve"], timeout)
            bench.spin_until(lambda: stamp in bench.got["end"], 0.05)   # if it publishes one
            rows.append(score_frame(frame, bench.got["line"].get(stamp),
                                    bench.got["curve"].get(stamp), bench.got["end"].get(stamp),
                                    answered=ok))
    finally:
        proc.terminate()
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return rows


class InProcess:
    """The node's processing without DDS: one fresh pipeline per group, its messages built."""

    def __init__(self, tree: Path, overrides: dict | None = None) -> None:
        if tree != ROOT:
            raise SystemExit("--in-process runs the working tree only (--detectors new=tree)")
        from std_msgs.msg import Header

        from visionpf_ros.bringup.robots import files_tree
        from visionpf_ros.sweep.spec import node_values

        self.Header = Header
        self.values = dict(node_values(files_tree([ROOT / "config" / "paper.yaml"]),
                                       "line_detector"), **(overrides or {}))

    def run_group(self, frames: list[Frame], first_stamp: float) -> list[dict]:
        """Build the node's pipeline told the group's mount; measure its frames; score them."""
        from builtin_interfaces.msg import Time

        from visionpf_ros.core.vision.detector_input import CameraInput, FrameInput
        from visionpf_ros.core.vision.feature_pipeline import NODE_PARAMETERS, FeaturePipeline
        from visionpf_ros.core.vision.features import Features
        from visionpf_ros.nodes import messages

        told = node_parameter_values(frames[0])
        values = dict(self.values, **{k: float(v) if isinstance(v, (int, float))
                                      and not isinstance(v, bool) else v
                                      for k, v in told.items()})
        values = {k: v for k, v in values.items() if k in NODE_PARAMETERS.names}  # not rclpy's
        pipeline = FeaturePipeline(NODE_PARAMETERS.validate(values)[1])
        camera = CameraInput(pipeline, "camera/camera_info")
        frame_input = FrameInput(pipeline, camera, "camera/image_raw", {})
        rows = []
        for i, frame in enumerate(frames):
            stamp = round(first_stamp + i * STAMP_STEP, 3)
            header = self.Header(stamp=Time(sec=int(stamp),
                                            nanosec=int(round((stamp % 1.0) * 1e9))),
                                 frame_id="camera_optical")
            k = [float(v) for v in frame.k]
            camera.update((frame.width, frame.height, tuple(k),
                           tuple(float(v) for v in (frame.d or (0.0,) * 5)), "plumb_bob",
                           0, 0, 0, 0))
            measured = frame_input.measure(frame.image.tobytes(), frame.width, frame.height,
                                           frame.step, frame.encoding, False,
                                           messages.stamp_seconds(header.stamp))
            end = messages.tape_end_msg(header, *pipeline.tape_end())
            curve = messages.curve_features_msg(header, frame_input.curve(measured)[0])
            line = messages.line_features_msg(header, Features.of_line(measured.line))
            row = score_frame(frame, line, curve, end, answered=True)
            row.update(reason=measured.line.reason, conf=float(measured.line.confidence),
                       features=tuple(measured.line.features),
                       sigma_theta_deg=sigma_theta_deg(pipeline.detector.last_curve),
                       bend_rad=bend_rad(pipeline.detector))
            rows.append(row)
        return rows


def sigma_theta_deg(curve) -> float:
    """Return the reported curve's theta standard deviation [deg] (nan: none)."""
    cov = getattr(curve, "covariance", None)
    return math.degrees(math.sqrt(max(float(cov[1][1]), 0.0))) if cov is not None else math.nan


def bend_rad(detector) -> float:
    """Return how much the reported curve turns over its visible length [rad] (nan: none)."""
    curve, plan = detector.last_curve, detector.plan
    if curve is None or plan is None:
        return math.nan
    return abs(curve.kappa * plan.gamma) * min(curve.visible_length_m, 1e3)


def score_frame(frame: Frame, line, curve, end, answered: bool) -> dict:
    """Score one frame's outputs against its truth."""
    row = dict(index=frame.index, groups=frame.groups, tape=frame.has_tape, answered=answered,
               mode=mode_of(frame))
    rho, theta, conf = (line.point.x, line.point.y, line.point.z) if line else (math.nan,) * 3
    row["line_found"] = bool(line) and math.isfinite(rho) and conf > 0.0
    lin = curve.twist.twist.linear if curve else None
    c_rho, c_theta, c_kappa = (lin.x, lin.y, lin.z) if lin else (math.nan,) * 3
    c_conf = curve.twist.twist.angular.x if curve else 0.0
    row["curve_found"] = bool(curve) and math.isfinite(c_rho) and c_conf > 0.0
    row["line_hit"] = row["curve_hit"] = row["end_hit"] = False
    row["end_reported"] = end is not None
    truth = frame.truth
    if truth is None:
        return row
    deg, dist = tolerance(frame)
    if row["line_found"]:
        ang, off = feature_errors(rho, theta, frame)
        row.update(line_ang=ang, line_off=off, line_hit=ang <= deg and off <= dist,
                   line_far=ang > FAR_FACTOR * deg or off > FAR_FACTOR * dist)
    if row["curve_found"]:
        ang, off = feature_errors(c_rho, c_theta, frame)
        kappa_err = abs(c_kappa - truth.kappa) * truth.gamma   # [1/m] on the floor
        row.update(curve_ang=ang, curve_off=off, kappa_err=kappa_err,
                   curve_hit=ang <= deg and off <= dist
                   and kappa_err <= KAPPA_TOL_ABS + KAPPA_TOL_REL * abs(truth.kappa_g))
    if end is not None and truth.ends_in_view:
        row["end_err"] = abs(end.range - truth.end_distance_m)
        row["end_hit"] = row["end_err"] <= END_TOL_ABS + END_TOL_REL * truth.end_distance_m
    return row


def table(results: dict[str, list[dict]]) -> list[str]:
    """Per group and detector: line hit / false %, curve hit / false %, end hit %."""
    names = list(results)
    groups = group_order(sorted({g for rows in results.values() for r in rows
                                 for g in r["groups"]}))
    groups = [g for g in groups if g.startswith(("all", "mount:", "path:", "end", "no tape",
                                                 "width:", "height:", "pitch:"))]
    groups[1:1] = ["tilted, as told", "downward, as told"]   # the targets
    head = ["group", "frames"] + [f"{n} {t}" for n in names
                                  for t in ("line hit / false %", "curve hit / false %")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in groups:
        cells, count = [], ""
        for n in names:
            rows = [r for r in results[n] if g in r["groups"] or (
                "," in g and {"mount:" + g.split(",")[0], "mount:as told"} <= set(r["groups"]))]
            tape = [r for r in rows if r["tape"]]
            none = [r for r in rows if not r["tape"]]
            count = f"{len(tape)}+{len(none)}" if none else f"{len(tape)}"
            for kind in ("line", "curve"):
                hit = f"{100 * np.mean([r[kind + '_hit'] for r in tape]):.1f}" if tape else "-"
                false = f"{100 * np.mean([r[kind + '_found'] for r in none]):.1f}" if none \
                    else "-"
                cells.append(f"{hit} / {false}")
        lines.append("| " + " | ".join([g, count] + cells) + " |")
    return lines


def summary(results: dict[str, list[dict]]) -> list[str]:
    """Medians of the errors, the tape end and frames without an answer."""
    lines = []
    for n, rows in results.items():
        tape = [r for r in rows if r["tape"]]
        kappa = [r["kappa_err"] for r in tape if "kappa_err" in r]
        ends = [r for r in tape if "end_err" in r]
        lines.append(f"{n}: unanswered frames {sum(not r['answered'] for r in rows)}; curvature "
                     f"error median {np.median(kappa) if kappa else math.nan:.3f} 1/m (floor); "
                     f"tape end: {len(ends)} frames reported, hit "
                     f"{100 * np.mean([r['end_hit'] for r in ends]) if ends else math.nan:.0f} %")
    return lines


def reported_lines(results: dict[str, list[dict]]) -> dict[str, list[dict]]:
    """Return the /line_features rows as the floors bench's reliability and dump read them."""
    return {n: [dict(r, found=r["line_found"], hit=r["line_hit"],
                     far=r.get("line_far", False), conf=r["conf"] if r["line_found"] else 0.0,
                     candidates=[]) for r in rows]
            for n, rows in results.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--seed", default="dev",
                        help=f"dev (= {NODE_DEV_SEED}) or an integer (the lead's final seed)")
    parser.add_argument("--detectors", default="today=e2858bd,new=tree")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--cache", default="")
    parser.add_argument("--timeout", type=float, default=20.0,
                        help="seconds to wait for a frame's features")
    parser.add_argument("--in-process", action="store_true",
                        help="the working tree's pipeline in this process, no DDS (quick)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a line_detector parameter over config/paper.yaml's (--in-process)")
    parser.add_argument("--dump-evidence", default="",
                        help="CSV of every reported line's evidence and label (in process, dev "
                             "seed only; with --set min_confidence=0.0 for the calibration fit)")
    args = parser.parse_args()
    if (args.dump_evidence or args.set) and not args.in_process:
        parser.error("--set and --dump-evidence need --in-process")
    if args.dump_evidence and args.seed != "dev":
        parser.error("--dump-evidence fits a calibration: only on the dev seed")
    import yaml

    overrides = {k: yaml.safe_load(v) for k, v in (o.split("=", 1) for o in args.set)}
    seed = NODE_DEV_SEED if args.seed == "dev" else int(args.seed)
    from visionpf_ros.bringup.domains import claim_ros_domain

    domain, lock = claim_ros_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    frames = generate(seed, args.frames, args.jobs, args.cache, scenes="node")
    bench = None if args.in_process else Bench()
    results: dict[str, list[dict]] = {}
    t0 = time.perf_counter()
    try:
        for entry in [d for d in args.detectors.split(",") if d]:
            name, rev = entry.split("=", 1)
            tree = detector_tree(rev)
            local = InProcess(tree, overrides) if args.in_process else None
            rows: list[dict] = []
            for start in range(0, len(frames), 5):
                group, first = frames[start:start + 5], 10.0 + start * STAMP_STEP
                rows += (local.run_group(group, first) if local
                         else run_group(bench, tree, group, first, args.timeout))
            results[name] = rows
            if tree != ROOT:
                shutil.rmtree(tree)
    finally:
        if bench is not None:
            bench.close()
    n_tilted = sum(f.tilted for f in frames)
    print(f"seed {args.seed} ({seed}): {len(frames)} frames ({n_tilted} tilted, "
          f"{sum(not f.has_tape for f in frames)} without tape, "
          f"{sum('mount:off' in f.groups for f in frames)} with the mount off), "
          f"{'in process' if args.in_process else f'ROS domain {domain}'}, "
          f"{time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f}\n")
    for line in table(results):
        print(line)
    print()
    for line in summary(results):
        print(line)
    lines = reported_lines(results) if args.in_process else {}
    print()
    for line in scene_reliability(lines, list(lines)):
        print(line)
    if args.dump_evidence:
        count = dump_evidence(Path(args.dump_evidence), frames, lines, list(lines), "node")
        print(f"{args.dump_evidence}: {count} lines' evidence and labels")
    del lock
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
