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
Tape finder (``visionpf_ros.core.vision.tape``) on the realistic floors, beside today's detector.

    .venv/bin/python bench/bench_tape.py [--frames 300] [--seed dev|N] [--methods tape,told,
        shipped] [--csv evidence.csv] [--jobs 2] [--repeat 3] [--stages]

Each frame's camera image, undistorted, is the floor view (mpx = camera height / f, origin at
the principal point): what the rectification gives for a downward camera. Methods: ``tape``
(no prior), ``told`` (the tape's width and polarity told), ``following`` (the next image of a
stream, after a small camera motion, tracked from the first image's result; "hypotheses" is 1
when it was tracked), ``shipped`` (today's LineDetector, as in bench_detector_floors.py).
Scoring as in bench_detector_floors.py (1 deg, 3 px at the image centre). Times (CPU time of
the thread; ``--wall`` for wall time): ``cold`` is a first frame, ``ms`` the next frame of a
stream (the frame after a small camera motion) while tracking; ``--repeat N`` times each N times
and keeps the least (other load only adds); ``--stages`` also prints where the tape finder's
milliseconds go (CPU time per frame of each stage, cold and tracking; each of ``_stages``'
searches apart: a channel's levels > 0, its level 0, a colour channel). ``--csv`` writes the
evidence of the best candidate of every frame and whether it was a hit; ``--candidates`` that of
every candidate, for ``visionpf_ros/core/vision/tape/fit_confidence.py``.
"""
from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import bench_detector_floors as bfl  # noqa: E402
from sim_node.floors import DEV_SEED, Frame  # noqa: E402
from visionpf_ros.core import line_detection as ld  # noqa: E402
from visionpf_ros.core.vision.tape import FloorView, TapePrior, TUNING, find_tape  # noqa: E402
from visionpf_ros.core.vision.tape.finder import all_candidates  # noqa: E402
from visionpf_ros.core.vision.tape.evidence import FEATURES  # noqa: E402


CPU = True         # time = the thread's CPU time (the machine is shared); --wall for wall time
REPEAT = 1         # --repeat: time each call this many times, keep the least
TAPE_DEG = 3.0     # a candidate on the tape (for ranking), hit or not


def floor_view(frame: Frame, image: np.ndarray | None = None) -> FloorView:
    """Return the frame's undistorted camera image as the floor view of a downward camera."""
    img = frame.image if image is None else image
    if frame.encoding == "rgb8":
        img = img[..., ::-1]
    img = np.ascontiguousarray(img)
    k = np.array(frame.k).reshape(3, 3)
    valid = np.full(img.shape[:2], 255, np.uint8)
    if any(frame.d):
        img = cv2.undistort(img, k, np.array(frame.d))
        valid = cv2.undistort(valid, k, np.array(frame.d))
    mpx = frame.camera_height / frame.k[0]
    return FloorView(img, valid > 127, mpx, (frame.k[5] * mpx, frame.k[2] * mpx))


def curve_line(view: FloorView, points_m: np.ndarray):
    """Return the pixel line (point, direction) of a straight centreline."""
    px = view.to_pixels(points_m)
    centre = px.mean(axis=0)
    _, _, vt = np.linalg.svd(px - centre)
    return centre, vt[0]


def make_following(frame_prior=TapePrior()):
    """Score the tracked frame: the next image of a stream, tracked from the first's result."""
    def run(frame: Frame):
        view = floor_view(frame)
        _, track, _ = find_tape(view, frame_prior, None)
        moved, motion = bfl.moved_frame(frame)
        view2 = floor_view(frame, moved)
        t0 = time.thread_time()
        curve, _, why = find_tape(view2, frame_prior, track)
        ms = (time.thread_time() - t0) * 1e3
        if curve is None:
            return None, 0.0, (ms, ms, ms, 0)
        p, t = curve_line(view2, curve.points_m)
        rot, offset = motion[:, :2], motion[:, 2]
        return ((p - offset) @ rot, t @ rot), curve.confidence, (ms, ms, ms, int(why == "tracked"))
    return run


def timed(call, phase: str):
    """Return the call's result and its least time over REPEAT calls [ms]."""
    best = float("inf")
    for _ in range(REPEAT):
        STAGES.phase = phase
        t0, c0 = time.perf_counter(), time.thread_time()
        out = call()
        best = min(best, (time.thread_time() - c0) * 1e3 if CPU
                   else (time.perf_counter() - t0) * 1e3)
    STAGES.phase = ""
    return out, best


class Stages:
    """CPU time of the tape finder's stages (``--stages``): each function wrapped once."""

    NAMES = {"ridges": ("ridge_response", "ridge_masks", "ridge_points", "ridge_components",
                        "ridge_point_sets", "point_components", "merge_collinear"),
             "finder": ("_fit", "_strip_ridge", "_tracked", "_chords", "_gaps", "_chords_gaps",
                        "_on_floor_many", "profiles", "evidence", "sample_many", "line_fits",
                        "floor_structure", "channel_image", "cut_ends", "turning", "_on_view",
                        "_bent", "_follows", "_near_part", "_result", "confidence"),
             "search": ("_score", "_measure", "best", "run")}

    def __init__(self) -> None:
        self.phase = ""
        self.total: dict[tuple[str, str], float] = {}
        self.calls: dict[str, int] = {}

    def install(self) -> None:
        from visionpf_ros.core.vision.tape import finder
        for name in self.NAMES["ridges"] + self.NAMES["finder"]:
            if hasattr(finder, name):      # (an older tree's finder has other helpers)
                setattr(finder, name, self._wrap(getattr(finder, name), name))
        for name in self.NAMES["search"]:
            setattr(finder._Search, name, self._wrap(getattr(finder._Search, name),
                                                     "_Search." + name))
        run = finder._Search.run

        def run_by_stage(search, channel, levels, signs):   # which of _stages' searches
            kind = "colour" if search.image.ndim == 3 and channel != "gray" else channel
            which = "level 0" if list(levels) == [0] else "levels > 0" if 0 not in levels \
                else "every level"
            return self._wrap(run, f"_Search.run: {kind}, {which}")(search, channel, levels,
                                                                    signs)
        finder._Search.run = run_by_stage

    def _wrap(self, fn, name):
        def wrapped(*args, **kwargs):
            if not self.phase:
                return fn(*args, **kwargs)
            c0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                key = (self.phase, name)
                self.total[key] = self.total.get(key, 0.0) + time.thread_time() - c0
        return wrapped

    def table(self, frames: int) -> list[str]:
        lines = ["", f"CPU ms per frame in each stage (inclusive; {frames} frames, each timed "
                 f"{REPEAT} time(s))", "", "| stage | cold | tracking |", "|---|---|---|"]
        names = sorted({n for _, n in self.total}, key=lambda n: -self.total.get(("cold", n), 0))
        per = frames * REPEAT
        for n in names:
            lines.append(f"| {n} | {1e3 * self.total.get(('cold', n), 0) / per:.2f} | "
                         f"{1e3 * self.total.get(('tracking', n), 0) / per:.2f} |")
        return lines


STAGES = Stages()


def make_tape(told: bool, rows: list | None = None):
    tuning = replace(TUNING, accept=0.0) if rows is not None else TUNING

    def run(frame: Frame):
        prior = TapePrior()
        if told:
            prior = TapePrior(width_m=frame.tape_width_m,
                              polarity=frame.info.get("luma_polarity", "dark"))
        view = floor_view(frame)
        (curve, track, _), cold = timed(lambda: find_tape(view, prior, None, tuning), "cold")
        moved, _ = bfl.moved_frame(frame)
        view2 = floor_view(frame, moved)
        _, ms = timed(lambda: find_tape(view2, prior, track, tuning), "tracking")
        if curve is None:
            return None, 0.0, (ms, cold, ms, 0)
        line = curve_line(view, curve.points_m)
        if rows is not None:
            ok = False
            if frame.has_tape:
                ang, off = bfl.errors(line, frame)
                ok = ang <= bfl.HIT_DEG and off <= bfl.HIT_PX
            rows.append(list(curve.evidence) + [int(ok), frame.index])
        if curve.confidence < TUNING.accept:
            return None, 0.0, (ms, cold, ms, 0)
        return line, curve.confidence, (ms, cold, ms, 0)
    return run


def write_candidates(frames: list[Frame], path: str) -> None:
    """Write every candidate's evidence and whether it is the tape (hit tolerance)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(FEATURES) + ["tape", "hit", "frame", "rejected"])
        for frame in frames:
            view = floor_view(frame)
            for curve, rejected in all_candidates(view):
                tape = ok = False
                if frame.has_tape:
                    ang, off = bfl.errors(curve_line(view, curve.points_m), frame)
                    ok = ang <= bfl.HIT_DEG and off <= bfl.HIT_PX
                    tape = ang <= TAPE_DEG and off <= max(bfl.HIT_PX, 0.5 * frame.tape_width_px)
                w.writerow(list(curve.evidence) + [int(tape), int(ok), frame.index, rejected])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--seed", default="dev")
    ap.add_argument("--methods", default="tape,told,shipped")
    ap.add_argument("--csv", default="")
    ap.add_argument("--candidates", default="",
                    help="write the evidence of every candidate (not only the best) here")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--wall", action="store_true", help="wall-clock times instead of CPU")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time each call this many times and keep the least")
    ap.add_argument("--stages", action="store_true",
                    help="print the CPU time per frame of each stage of the tape finder")
    ap.add_argument("--cache", default="/tmp/visionpf_floors")
    a = ap.parse_args()
    global CPU, REPEAT
    CPU = not a.wall
    REPEAT = max(1, a.repeat)
    if a.stages:
        STAGES.install()
    seed = DEV_SEED if a.seed == "dev" else int(a.seed)
    if seed >= 1000:
        print("bench_tape: tune on the dev seed; seeds >= 1000 are held out", file=sys.stderr)
    cv2.setNumThreads(1)
    frames = bfl.generate(seed, a.start + a.frames, a.jobs, a.cache)[a.start:]
    if a.candidates:
        write_candidates(frames, a.candidates)
    rows: list | None = [] if a.csv else None
    methods = {}
    for name in a.methods.split(","):
        if name == "tape":
            methods[name] = make_tape(False, rows)
        elif name == "following":
            methods[name] = make_following()
        elif name == "told":
            methods[name] = make_tape(True)
        elif name == "shipped":
            methods[name] = bfl.make_detector(ld, bfl.load_yaml_section(
                ROOT / "config" / "paper.yaml"))
    results = bfl.evaluate(frames, methods, None)
    for line in bfl.group_table(results, False) + bfl.error_table(results, False) \
            + bfl.timing_table(results, False) + bfl.reliability(results, False, list(results)):
        print(line)
    print(f"{'CPU' if CPU else 'wall'} ms p50 / p99: cold (a first frame), tracking (the next)")
    for name, done in results.items():
        for size in sorted({r["size"] for r in done}):
            cold = [r["cold"] for r in done if r["size"] == size]
            track = [r["ms"] for r in done if r["size"] == size]
            print(f"  {name:8s} {size[0]}x{size[1]}: cold {bfl.pct(cold, 50):.2f} / "
                  f"{bfl.pct(cold, 99):.2f}, tracking {bfl.pct(track, 50):.2f} / "
                  f"{bfl.pct(track, 99):.2f}")
    if a.stages:
        for line in STAGES.table(len(frames)):
            print(line)
    if rows is not None:
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(list(FEATURES) + ["hit", "frame"])
            w.writerows(rows[1:])      # the first row is the warm-up's
    return 0


if __name__ == "__main__":
    sys.exit(main())
