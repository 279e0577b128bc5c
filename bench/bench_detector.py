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
Line detector accuracy and speed vs a plain cv2.HoughLines baseline, in one run.

The same rendered 640x480 frames of known pose (sim_node's FloorRenderer, the paper camera).

    .venv/bin/python bench/bench_detector.py [--frames 60] [--threads N]

Per condition: median / p99 error of rho (image-plane units and pixels, x 160) and theta [deg],
gross failures (no line, or theta error > 2 deg), median / p99 time per frame [ms].
Errors are measured for the line itself (direction of travel matched to the truth for all
methods). Methods:
  detector      visionpf_ros.core.line_detection.LineDetector (paper.yaml defaults)
  detector+lf   the same with line_filter: true
  hough         GaussianBlur 5x5 + Canny(50, 150) + cv2.HoughLines(1 px, 1 deg), strongest line
                (the textbook use: it finds one edge of the tape, not its centre)
  thr+fitLine   GaussianBlur 5x5 + a fixed threshold half way between the known tape and floor
                levels (an oracle a real system does not have) + cv2.fitLine (L2) on the mask
(Otsu on the raw frame is no baseline here: with the tape ~1.5 % of the pixels it splits the
floor texture instead, and fitting the resulting masks takes up to a second per frame.)
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim_node.render import FloorAppearance, FloorRenderer  # noqa: E402
from visionpf_ros.core.geometry.camera import (  # noqa: E402
    CameraIntrinsics, CameraMount, GroundLine, features_from_points, line_features, wrap_angle)
from visionpf_ros.core.line_detection import DetectorConfig, LineDetector  # noqa: E402

INTR = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
MOUNT = CameraMount(height=1.0)
LINE = GroundLine.from_slope_intercept(1.0, 0.0)
CONDITIONS = {  # FloorAppearance overrides (tape 40 on floor 170, texture blotches 0.05 m)
    "clean": dict(noise_sigma=0.0, floor_contrast=0.0),
    "default sim": dict(),
    "moderate": dict(noise_sigma=10.0, blur_sigma=1.0, floor_contrast=25.0,
                     brightness_gradient=0.5),
    "blur 2.5px": dict(noise_sigma=5.0, blur_sigma=2.5, floor_contrast=25.0),
    "lighting 1.5": dict(noise_sigma=5.0, floor_contrast=25.0, brightness_gradient=1.5),
    "tiles": dict(noise_sigma=8.0, floor_contrast=30.0, tile_size=0.3),
    "noise 30": dict(noise_sigma=30.0, blur_sigma=1.0, floor_contrast=25.0),
    "strong 50": dict(noise_sigma=50.0, blur_sigma=1.0, floor_contrast=25.0,
                      brightness_gradient=0.5),
    "texture 70": dict(noise_sigma=3.0, floor_contrast=70.0),
}


def random_pose(rng: np.random.Generator) -> tuple[float, float, float]:
    s, offset, yaw = rng.uniform(-3, 3), rng.uniform(-1.0, 1.0), rng.uniform(-math.pi, math.pi)
    n = LINE.left_normal
    return (LINE.x0 + s * math.cos(LINE.heading) - offset * n[0],
            LINE.y0 + s * math.sin(LINE.heading) - offset * n[1], yaw)


def pixel_line_features(point: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    p = INTR.pixels_to_image_plane(np.array([point, point + 100.0 * direction]))
    return features_from_points(p[0], p[1])


def matched_errors(rho: float, theta: float, truth: tuple[float, float]) -> tuple[float, float]:
    """(|rho error|, |theta error| [rad]) with the direction chosen closest to the truth."""
    if abs(wrap_angle(theta - truth[1])) > math.pi / 2:
        rho, theta = -rho, theta + math.pi
    return abs(rho - truth[0]), abs(wrap_angle(theta - truth[1]))


def hough(gray: np.ndarray) -> tuple[float, float] | None:
    edges = cv2.Canny(cv2.GaussianBlur(gray, (5, 5), 0), 50, 150)
    lines = cv2.HoughLines(edges, 1, math.pi / 180, 100)
    if lines is None:
        return None
    r, t = (float(v) for v in np.asarray(lines).reshape(-1, 2)[0])
    return pixel_line_features(np.array([r * math.cos(t), r * math.sin(t)]),
                               np.array([-math.sin(t), math.cos(t)]))


def threshold_fitline(gray: np.ndarray, level: float) -> tuple[float, float] | None:
    blur = cv2.GaussianBlur(gray, (5, 5), 0)
    _, mask = cv2.threshold(blur, level, 255, cv2.THRESH_BINARY_INV)
    pts = cv2.findNonZero(mask)
    if pts is None or len(pts) < 2:
        return None
    vx, vy, x0, y0 = (float(v) for v in cv2.fitLine(pts, cv2.DIST_L2, 0, 0.01, 0.01).ravel())
    return pixel_line_features(np.array([x0, y0]), np.array([vx, vy]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=60, help="frames per condition")
    parser.add_argument("--threads", type=int, default=-1,
                        help="cv2.setNumThreads (default: OpenCV's choice)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    if args.threads >= 0:
        cv2.setNumThreads(args.threads)
    print(f"OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads, "
          f"load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} CPUs; {args.frames} frames per condition, 640x480 mono8")
    header = (f"{'condition':13} {'method':12} {'rho med':>8} {'rho p99':>8} "
              f"{'px med':>7} {'px p99':>7} "
              f"{'th med deg':>10} {'th p99 deg':>10} {'fail':>5} {'ms med':>7} {'ms p99':>7}")
    print(header)
    summary = []
    for name, look in CONDITIONS.items():
        renderer = FloorRenderer(INTR, MOUNT, LINE, FloorAppearance(**look), "mono8")
        rng = np.random.default_rng(args.seed)
        frames = []
        for _ in range(args.frames):
            pose = random_pose(rng)
            frames.append((renderer.render(*pose), line_features(*pose, LINE, MOUNT)))

        def make_ours(config: DetectorConfig):
            detector = LineDetector(config)

            def ours(gray: np.ndarray) -> tuple[float, float] | None:
                detector.reset()  # independent frames: no tracking help
                m = detector.process(gray, INTR)
                return (m.rho, m.theta) if m.found else None
            return ours

        medians = {}
        appearance = FloorAppearance(**look)
        level = 0.5 * (appearance.tape_intensity + appearance.floor_intensity)
        methods = (("detector", make_ours(DetectorConfig())),
                   ("detector+lf", make_ours(DetectorConfig(line_filter=True))),
                   ("hough", hough), ("thr+fitLine", lambda g: threshold_fitline(g, level)))
        for method, fn in methods:
            fn(frames[0][0])  # warm-up
            errs, times, fails = [], [], 0
            for gray, truth in frames:
                t0 = time.perf_counter()
                out = fn(gray)
                times.append((time.perf_counter() - t0) * 1e3)
                if out is None:
                    fails += 1
                    continue
                e_rho, e_theta = matched_errors(out[0], out[1], truth)
                fails += math.degrees(e_theta) > 2.0
                errs.append((e_rho, math.degrees(e_theta)))
            e = np.array(errs) if errs else np.full((1, 2), np.nan)
            rho_med, rho_p99 = np.median(e[:, 0]), np.percentile(e[:, 0], 99)
            th_med, th_p99 = np.median(e[:, 1]), np.percentile(e[:, 1], 99)
            medians[method] = (rho_med, th_med, np.median(times))
            print(f"{name:13} {method:12} {rho_med:8.5f} {rho_p99:8.5f} {rho_med * INTR.fx:7.3f} "
                  f"{rho_p99 * INTR.fx:7.3f} {th_med:10.4f} {th_p99:10.4f} {fails:5d} "
                  f"{np.median(times):7.2f} {np.percentile(times, 99):7.2f}", flush=True)
        hough_m = medians["hough"]
        summary.append((name, [(hough_m[0] / medians[m][0], hough_m[1] / medians[m][1],
                                hough_m[2] / medians[m][2])
                               for m in ("detector", "detector+lf")]))
    print("\nHough / detector on the same frames "
          "(median rho error, median theta error, median time); "
          "nan = the detector found no line")
    print(f"  {'condition':13} {'detector':>32}   {'detector+lf':>32}")
    for name, ratios in summary:
        cells = [f"rho x{r:7.1f} theta x{t:7.1f} time x{m:4.1f}" for r, t, m in ratios]
        print(f"  {name:13} " + "   ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
