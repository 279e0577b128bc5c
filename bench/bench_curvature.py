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
Curvature from rendered arcs: accuracy against the truth and time per frame.

Renders arcs of radius 0.5-5 m (the paper's camera: 640 x 480, f = 160 px, h = 1 m, floor
texture and sensor noise of the simulator's defaults, and a noisier set) from poses up to
0.15 m off the tape and 0.3 rad off its heading, runs the line detector node's
``FeaturePipeline`` on each frame (its ``curve_features``) and reports, per radius, the
median and 90th percentile of |kappa - kappa_true| / |kappa_true|, the rho and theta errors
and the time per frame. Target (issue 10): median relative curvature error <= 5 %.

    ./run.sh python bench/bench_curvature.py [--poses 20] [--seed 0]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path as FilePath

import numpy as np

sys.path.insert(0, str(FilePath(__file__).resolve().parents[1]))

from sim_node.render import FloorAppearance, FloorRenderer  # noqa: E402
from visionpf_ros.core.geometry.camera import (  # noqa: E402
    CameraIntrinsics, CameraMount, GroundLine, wrap_angle)
from visionpf_ros.core.vision.feature_pipeline import (  # noqa: E402
    NODE_PARAMETERS, FeaturePipeline)
from visionpf_ros.core.geometry.path import Path  # noqa: E402

CAMERA = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
RADII = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
LOOKS = {"default": FloorAppearance(),
         "noisy": FloorAppearance(noise_sigma=12.0, blur_sigma=1.0, floor_contrast=35.0)}


def run(poses: int, seed: int) -> bool:
    rng = np.random.default_rng(seed)
    print("| look | radius [m] | median rel. kappa error | p90 | median rho error [mm] | "
          "median theta error [deg] | valid | time [ms] |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    all_errors = []
    for look_name, look in LOOKS.items():
        for radius in RADII:
            errors, rho_err, theta_err, times, valid = [], [], [], [], 0
            for k in range(poses):
                direction = 1.0 if k % 2 else -1.0
                path = Path.arc(0.0, 0.0, radius, 0.0, 2 * math.pi * direction)
                renderer = FloorRenderer(CAMERA, CameraMount(), GroundLine(0, 0, 0),
                                         FloorAppearance(**{**look.__dict__,
                                                            "seed": int(rng.integers(1 << 30))}),
                                         "mono8", path)
                angle = rng.uniform(-math.pi, math.pi)
                r = radius + rng.uniform(-0.15, 0.15)
                pose = (r * math.cos(angle), r * math.sin(angle),
                        angle + direction * math.pi / 2 + rng.uniform(-0.3, 0.3))
                img = renderer.render(*pose)
                rho, theta, kappa, _ = path.features(*pose)
                pipeline = FeaturePipeline(NODE_PARAMETERS.build(
                    {"curvature_enabled": True, "forward_direction": wrap_angle(theta)}))
                pipeline.prepare(CAMERA)
                t0 = time.perf_counter()
                pipeline.line(img, CAMERA, 0.0)
                m = pipeline.curve()
                times.append(time.perf_counter() - t0)
                if not m.valid:
                    continue
                valid += 1
                errors.append(abs(m.kappa - kappa) / abs(kappa))
                rho_err.append(abs(m.rho - rho) * 1e3)
                theta_err.append(abs(math.degrees(wrap_angle(m.theta - theta))))
            all_errors += errors if look_name == "default" else []
            if not errors:
                print(f"| {look_name} | {radius} | - | - | - | - | 0/{poses} | "
                      f"{np.median(times) * 1e3:.1f} |")
                continue
            print(f"| {look_name} | {radius} | {np.median(errors) * 100:.2f} % | "
                  f"{np.percentile(errors, 90) * 100:.2f} % | {np.median(rho_err):.2f} | "
                  f"{np.median(theta_err):.3f} | {valid}/{poses} | "
                  f"{np.median(times) * 1e3:.1f} |")
    overall = float(np.median(all_errors)) if all_errors else math.inf
    print(f"\noverall median relative curvature error (default look): {overall * 100:.2f} % "
          "(target <= 5 %)")
    return overall <= 0.05


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    options = parser.parse_args()
    return 0 if run(options.poses, options.seed) else 1


if __name__ == "__main__":
    raise SystemExit(main())
