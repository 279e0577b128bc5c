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
Tape centreline on the floor from tilted views: bird's-eye rectification vs image fit.

    ./run.sh python bench/bench_mount.py [--frames 200] [--lookahead 0.4]
    ./run.sh python bench/bench_mount.py --misalignment RESULTS   (closed-loop table)

Frames of known pose rendered by sim_node's FloorRenderer for the TurtleBot-class mount of
config/tilted.yaml (h = 0.15 m, 0.1 m ahead of the axle, pitched 40 deg down, 640x480,
62 deg HFOV), the line crossing the floor searched (X from the nearest visible floor to
``--lookahead`` ahead of base_link) at random offsets and angles. The line detector
(``visionpf_ros.core.vision.detector.LineDetector`` with the believed mount: the metric
floor view, the virtual camera's features): detection rate, median / p90 of the
centreline's distance error over the searched floor [mm] (the larger of the two ends) and
of its angle error [deg], median time per frame [ms]. Target (issue 11): median <= 2 mm and
<= 0.3 deg up to 0.4 m ahead.

``--misalignment RESULTS`` instead reads the bags of an experiment run (e.g. of the cases
of config/tilted_misalignment.yaml) and prints, per case, the true cross-track error of
base_link from the line (ground-truth pose): its mean and largest magnitude over the last
10 s, the settling time (from then on |cross-track| < 1 cm) and the final yaw estimate.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim_node.render import FloorAppearance, FloorRenderer  # noqa: E402
from visionpf_ros.core.geometry.camera import (  # noqa: E402
    CameraIntrinsics, CameraMount, GroundLine)
from visionpf_ros.core.line_detection import (  # noqa: E402
    DetectorConfig, FloorMount, LineDetector)
from visionpf_ros.core.geometry.mount import (  # noqa: E402
    CameraExtrinsics, GroundProjection, VirtualCamera)

INTR = CameraIntrinsics.from_fov(640, 480, math.radians(62.0))
MOUNT = CameraExtrinsics(0.1, 0.0, 0.15, 0.0, math.radians(40.0), 0.0)
LINE = GroundLine.from_slope_intercept(1.0, 0.0)
VIRTUAL = VirtualCamera(1.0)
CONDITIONS = {"clean": dict(noise_sigma=0.0, floor_contrast=0.0), "default sim": dict(),
              "noise 10 + blur 1": dict(noise_sigma=10.0, blur_sigma=1.0)}


def body_pose_for(offset: float, angle: float, x_ref: float) -> tuple[float, float, float]:
    """
    World pose of the robot that sees LINE at lateral ``offset`` [m] at X = ``x_ref``.

    ``angle`` [rad] is the line's heading in base_link.
    """
    yaw = LINE.heading - angle
    # the line point at body (x_ref, offset + ...): robot = point - R(yaw) (x_ref, offset)
    c, s = math.cos(yaw), math.sin(yaw)
    bx, by = x_ref, offset
    return LINE.x0 - (c * bx - s * by), LINE.y0 - (s * bx + c * by), yaw


def errors(rho: float, theta: float, pose, near: float, ahead: float) -> tuple[float, float]:
    """(max distance [m] between detected and true centreline over X in [near, ahead], angle)."""
    det = VIRTUAL.line_in_body(rho, theta)
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    p = np.array([c * (LINE.x0 - x) + s * (LINE.y0 - y), -s * (LINE.x0 - x) + c * (LINE.y0 - y)])
    true_heading = LINE.heading - yaw
    n = np.array([-math.sin(true_heading), math.cos(true_heading)])
    worst = 0.0
    for xq in (near, ahead):
        # the detected line's point at forward distance xq
        t = (xq - det.x0) / math.cos(det.heading)
        q = np.array([xq, det.y0 + t * math.sin(det.heading)])
        worst = max(worst, abs(float((q - p) @ n)))
    dtheta = abs((theta - true_heading + math.pi) % (2 * math.pi) - math.pi)
    return worst, dtheta


def cross_track(run) -> tuple[np.ndarray, np.ndarray]:
    """Return times [s] and the signed distance [m] of base_link to LINE (>0: line on the left)."""
    pose = run.pose
    return pose.t, np.array([LINE.signed_distance(x, y) for x, y in zip(pose["x"], pose["y"])])


def misalignment_table(results: Path, tail: float = 10.0, band: float = 0.01) -> str:
    """Build the markdown table of the runs in ``results``/bags (see the module docstring)."""
    from visionpf_ros.experiment.bagdata import load_run

    rows = ["| case | mean cross-track, last 10 s [mm] | max abs, last 10 s [mm] | "
            "settling (< 1 cm) [s] | beta_hat [deg] |", "|---|---:|---:|---:|---:|"]
    for bag in sorted((results / "bags").iterdir()):
        run = load_run(bag)
        t, d = cross_track(run)
        last = t >= t[-1] - tail
        outside = np.nonzero(np.abs(d) >= band)[0]
        settle = 0.0 if outside.size == 0 else (
            math.nan if outside[-1] == len(t) - 1 else float(t[outside[-1] + 1]))
        beta = run.state["beta_hat"][-1] if "beta_hat" in run.state else math.nan
        rows.append(f"| {run.label} | {1e3 * np.mean(d[last]):+.1f} | "
                    f"{1e3 * np.max(np.abs(d[last])):.1f} | "
                    f"{'never' if math.isnan(settle) else f'{settle:.1f}'} | "
                    f"{math.degrees(beta):+.2f} |")
    return "\n".join(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--misalignment", type=Path, default=None, metavar="RESULTS",
                        help="print the cross-track table of an experiment's bags instead")
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--lookahead", type=float, default=0.4)
    parser.add_argument("--seed", type=int, default=0)
    opts = parser.parse_args()
    if opts.misalignment is not None:
        print(misalignment_table(opts.misalignment))
        return 0
    near, _ = GroundProjection(MOUNT, INTR).visible_ground_range()
    x_mid = 0.5 * (near + opts.lookahead)
    rng = np.random.default_rng(opts.seed)
    poses = [body_pose_for(rng.uniform(-0.05, 0.05), rng.uniform(-0.5, 0.5), x_mid)
             for _ in range(opts.frames)]
    print(f"mount h = {MOUNT.z} m, x = {MOUNT.x} m, pitch {math.degrees(MOUNT.pitch):.0f} deg; "
          f"floor searched X in [{near:.3f}, {opts.lookahead:.3f}] m; {opts.frames} frames")
    print("| condition | found | median mm | p90 mm | median deg | p90 deg | ms |")
    print("|---|---|---|---|---|---|---|")
    for name, look in CONDITIONS.items():
        renderer = FloorRenderer(INTR, CameraMount(MOUNT.z), LINE, FloorAppearance(**look),
                                 "mono8", extrinsics=MOUNT)
        frames = [renderer.render(*pose) for pose in poses]
        det = LineDetector(DetectorConfig(camera_height=MOUNT.z),
                           FloorMount(MOUNT, VIRTUAL.height, opts.lookahead))
        det.prepare(INTR)
        dist, ang, times = [], [], []
        for pose, img in zip(poses, frames):
            det.reset()
            t0 = time.perf_counter()
            res = det.process(img, INTR)
            times.append(time.perf_counter() - t0)
            if res.found:
                d, a = errors(res.rho, res.theta, pose, near, opts.lookahead)
                dist.append(d)
                ang.append(a)
        dist_mm, ang_deg = 1e3 * np.array(dist + [math.nan]), np.degrees(ang + [math.nan])
        dist_mm, ang_deg = dist_mm[:-1] if dist else dist_mm, ang_deg[:-1] if ang else ang_deg
        print(f"| {name} | {len(dist)}/{len(poses)} | "
              f"{np.median(dist_mm):.2f} | {np.percentile(dist_mm, 90):.2f} | "
              f"{np.median(ang_deg):.3f} | {np.percentile(ang_deg, 90):.3f} | "
              f"{1e3 * np.median(times):.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
