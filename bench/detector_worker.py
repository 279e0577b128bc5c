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
Run one source tree's line detector on pickled floor frames (a child of the floors benchmark).

    python bench/detector_worker.py TREE FRAMES.pickle OUT.pickle --mode unknown|told

``TREE`` is a folder holding ``visionpf_ros/`` and ``config/paper.yaml`` (this repository, or
``git archive REV`` of it), imported before this repository's ``sim_node`` (which only
unpickles the frames), so that two detectors' code never meets in one process.

Per frame: the camera's CameraInfo prepared (not timed: it is not on the image path), the
tracking reset, the image processed once (**cold**, the result that is scored) and once more
0.1 s later (**tracking**: the same image, the tracked line in view). A downward mount is the
entry point ``LineDetector(DetectorConfig(...))`` with ``prepare`` and ``process_image``; a
tilted mount is the node's processing (``FeaturePipeline`` with ``ground_projection``) when the
tree has one, else ``LineDetector`` configured with the mount's parameters. ``--mode unknown``:
the line_detector section of the tree's config/paper.yaml as shipped (tape 5 cm, a downward
camera 1 m up; a tilted frame's mount is always told, as a user must); ``told``: also the
true tape width and camera height. A detector with an ``evidence_hook`` attribute gets a hook
that records every candidate it examines (the arguments it passes: a centre and direction in
undistorted pixels, or rho and theta, then the evidence tuple).
"""
from __future__ import annotations

import argparse
import math
import pickle
import sys
import time
from dataclasses import fields
from pathlib import Path

import cv2
import yaml

ROOT = Path(__file__).resolve().parent.parent


def load_yaml_section(path: Path) -> dict:
    """Return the line_detector parameters of a parameter file (its every-node section first)."""
    with open(path) as f:
        document = yaml.safe_load(f)
    own = document.get("/**/line_detector") or document["line_detector"]
    every = document.get("/**/*") or document.get("/**") or {}
    return {**every.get("ros__parameters", {}), **own["ros__parameters"]}


def detector_config(module, values: dict, **overrides):
    """Build the module's DetectorConfig from a line_detector section and per-frame overrides."""
    params = getattr(module, "PARAMETERS", None)
    if params is not None:   # a declarative parameter layer
        names = {s.name for s in params.specs}
        vals = {k: v for k, v in {**values, **overrides}.items() if k in names}
        return params.validate(vals)[1]
    names = {f.name for f in fields(module.DetectorConfig)}
    kwargs = {k: v for k, v in {**values, **overrides}.items() if k in names}
    if "roi" in names:
        kwargs["roi"] = tuple(int(values.get(k, 0)) for k in ("roi_x", "roi_y", "roi_width",
                                                              "roi_height"))
    for k, v in list(kwargs.items()):
        default = getattr(module.DetectorConfig, k, None)
        if isinstance(v, int) and not isinstance(v, bool) and isinstance(default, float):
            kwargs[k] = float(v)
    return module.DetectorConfig(**kwargs)


class Runner:
    """Build and cache the tree's detectors; process a frame cold, then tracking."""

    def __init__(self, yaml_values: dict, mode: str) -> None:
        try:
            from visionpf_ros.core import line_detection as ld
        except ImportError:   # before the entry point was re-exported there
            from visionpf_ros.core.vision import line_detection as ld
        self.ld = ld
        self.pipeline_module = None
        try:
            from visionpf_ros.core.vision import feature_pipeline as fp
            self.pipeline_module = fp
        except ImportError:
            try:
                from visionpf_ros.core import feature_pipeline as fp
                self.pipeline_module = fp
            except ImportError:
                pass
        try:
            from visionpf_ros.core.geometry.camera import CameraIntrinsics
        except ImportError:   # before core/ was organised by concern
            from visionpf_ros.core.camera import CameraIntrinsics
        self.intrinsics_type = CameraIntrinsics
        self.values = yaml_values
        self.mode = mode
        self.cache: dict = {}
        self.candidates: list = []

    def _overrides(self, frame) -> dict:
        over: dict = {}
        if frame.tilted or self.mode == "told":
            over.update(frame.mount)   # a tilted mount is always told
        if self.mode == "told":
            over["camera_height"] = frame.camera_height if not frame.tilted \
                else frame.mount["camera_height"]
            if frame.has_tape:
                over["tape_width_m"] = frame.tape_width_m
        return over

    def _get(self, frame):
        over = self._overrides(frame)
        # a tilted frame needs the pipeline's ground projection; the floor pipeline is the
        # pipeline's own (LineDetector is the legacy one before it became the default)
        use_pipeline = self.pipeline_module is not None and (
            frame.tilted or self.values.get("detector_pipeline", "legacy") != "legacy")
        key = (use_pipeline, tuple(sorted(over.items())))
        if key not in self.cache:
            if len(self.cache) > 32:
                self.cache.clear()
            if use_pipeline:
                params = self.pipeline_module.NODE_PARAMETERS
                names = set(params.names)
                values = {k: v for k, v in {**self.values, **over}.items() if k in names}
                values["ground_projection"] = bool(frame.tilted)
                pipeline = self.pipeline_module.FeaturePipeline(params.validate(values)[1])
                self.cache[key] = ("pipeline", pipeline)
            else:
                config = detector_config(self.ld, self.values, **over)
                self.cache[key] = ("detector", self.ld.LineDetector(config))
        return self.cache[key]

    def run(self, frame) -> dict:
        kind, det = self._get(frame)
        intr = self.intrinsics_type.from_camera_info(frame.width, frame.height, frame.k,
                                                     frame.d)
        data = frame.image.tobytes()
        detector = det.detector if kind == "pipeline" else det
        self.candidates = []
        if hasattr(detector, "evidence_hook"):
            detector.evidence_hook = lambda *args: self.candidates.append(args)
        problem = det.prepare(intr) if hasattr(det, "prepare") else ""
        det.reset()

        def once(stamp: float):
            if kind == "pipeline":
                image, order = det.decode(data, frame.width, frame.height, frame.step,
                                          frame.encoding)
                return det.line(image, intr, stamp, order or "rgb")   # "": grey
            return det.process_image(data, frame.width, frame.height, frame.step,
                                     frame.encoding, intr, stamp=stamp)
        t0, c0 = time.perf_counter(), time.thread_time()
        m = once(0.0)
        t1, c1 = time.perf_counter(), time.thread_time()
        sigma = _sigma_theta_deg(getattr(detector, "last_curve", None))
        bend = _bend_rad(detector)
        candidates = list(self.candidates)
        if hasattr(detector, "evidence_hook"):
            detector.evidence_hook = None
        once(0.1)
        t2, c2 = time.perf_counter(), time.thread_time()
        features = tuple(float(v) for v in (getattr(m, "features", ()) or
                                            getattr(m, "evidence", ()) or ()))
        return dict(index=frame.index, found=bool(m.found), rho=float(m.rho),
                    theta=float(m.theta), confidence=float(m.confidence),
                    kappa=float(getattr(m, "kappa", math.nan)),
                    reason=str(getattr(m, "reason", "")) or problem, features=features,
                    sigma_theta_deg=sigma, bend_rad=bend,
                    candidates=[(tuple(float(v) for v in a[0]) if hasattr(a[0], "__len__")
                                 else float(a[0]),
                                 tuple(float(v) for v in a[1]) if hasattr(a[1], "__len__")
                                 else float(a[1]),
                                 tuple(float(v) for v in a[2])) for a in candidates],
                    cold_ms=(t1 - t0) * 1e3, cold_cpu_ms=(c1 - c0) * 1e3,
                    tracking_ms=(t2 - t1) * 1e3, tracking_cpu_ms=(c2 - c1) * 1e3, path=kind)


def _sigma_theta_deg(curve) -> float:
    """Return the reported curve's theta standard deviation [deg] (nan: none)."""
    cov = getattr(curve, "covariance", None)
    return math.degrees(math.sqrt(max(float(cov[1][1]), 0.0))) if cov is not None else math.nan


def _bend_rad(detector) -> float:
    """Return how much the reported curve turns over its visible length [rad] (nan: none)."""
    curve, plan = getattr(detector, "last_curve", None), getattr(detector, "plan", None)
    if curve is None or plan is None or not hasattr(curve, "kappa"):
        return math.nan
    return abs(curve.kappa * plan.gamma) * min(curve.visible_length_m, 1e3)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tree")
    parser.add_argument("frames")
    parser.add_argument("out")
    parser.add_argument("--mode", choices=("unknown", "told"), default="unknown")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a line_detector parameter over config/paper.yaml's (YAML value)")
    args = parser.parse_args()
    tree = Path(args.tree).resolve()
    sys.path[:0] = [str(tree)] + ([str(ROOT)] if tree != ROOT else [])
    cv2.setNumThreads(args.threads)
    with open(args.frames, "rb") as f:
        frames = pickle.load(f)
    values = load_yaml_section(tree / "config" / "paper.yaml")
    for item in args.set:
        key, _, value = item.partition("=")
        values[key] = yaml.safe_load(value)
    runner = Runner(values, args.mode)
    runner.run(frames[0])   # warm-up: imports, caches
    rows = [runner.run(frame) for frame in frames]
    with open(args.out, "wb") as f:
        pickle.dump(rows, f, protocol=pickle.HIGHEST_PROTOCOL)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
