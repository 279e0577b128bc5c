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
Line detectors on realistic floors they have never seen, against two OpenCV baselines, in one run.

    .venv/bin/python bench/bench_detector_floors.py [--frames 300] [--seed dev|N]
        [--detectors today=e2858bd,new=tree] [--modes unknown,told]
        [--baselines otsu_fitline,otsu_hough] [--cache DIR] [--dump-evidence CSV]

The scene set (``sim_node/floors.py``'s ``REALISTIC`` frames: tapes 1-6 cm, downward and
forward-tilted mounts, arcs, S-bends, tape ends), dev seed 1 (``SCENE_DEV_SEED``; the final
seed is the lead's, given as ``--seed N``). Each detector is a git revision's code or this
tree's, run in a child process (``bench/detector_worker.py``), with the width and height
unknown (config/paper.yaml as shipped) and told. Truth, tolerances and what is timed:
docs/benchmarks.md section 7; :func:`score`. Tables: per group hit / false %, errors on clean
frames, frame time on one core, reliability per camera mode. ``--dump-evidence CSV`` writes
every examined line's evidence with its label (hit) for the calibration fit.

The straight-tape benchmark of the old detector, in this process (``--legacy``):

    .venv/bin/python bench/bench_detector_floors.py --legacy [--frames 300] [--seed dev|final|N]
        [--methods shipped,noheight,told,following,otsu_fitline,otsu_hough] [--previous REV]
        [--jobs 2] [--dump DIR] [--markdown] [--narrow]

Frames come from ``sim_node/floors.py`` (``--narrow``: only 4.5-8 px tapes on 640x480 and
1280x720 images; seeded; the dev seed is for development, the final seed
only for the report: never tune on it). Every method sees the same frames, each independently
(the detector's tracking is reset before every frame; "following" sees each frame as the start
of a stream).

Scoring, on the undistorted centre line of the tape: a frame with tape is a **hit** when a line
is reported with an angle error <= 1 deg and an offset error <= 3 px at the image centre
(distance between the two lines measured along the true line's normal through the centre
pixel); a **false positive** is a line reported on a frame without tape. Error percentiles are
over the frames with tape where a line was reported. Methods:

  shipped       LineDetector with the line_detector section of config/paper.yaml, the frame's
                CameraInfo (K, D) and the camera height (a user knows the mount)
  told          the same, told the tape's width in pixels and its polarity (luma) per frame
  noheight      shipped with every frame's camera height replaced by paper.yaml's (the user did
                not set the mount)
  following     shipped on a stream of two images 0.1 s apart: the frame, then the same floor
                after a small camera motion (up to 2 deg and 3 px, lens distortion applied
                again); scored and timed on the second image, tracked when the first found a line
  stream        shipped, one detector for all frames in order, never reset, 0.1 s apart (a
                harness feeding unrelated frames as one stream); timed including a new
                camera's preparation
  previous      the detector of git revision REV (--previous) with paper.yaml of that revision
  otsu_fitline  GaussianBlur 5x5, Otsu, the minority class is the tape, cv2.fitLine (L2) on the
                undistorted points of the largest external contour; a line when that contour is
                elongated (min-area rectangle aspect >= 4, long side >= 1/4 of the smaller
                image side)
  otsu_hough    GaussianBlur 5x5, Canny with Otsu's threshold (t/2, t), cv2.HoughLines (1 px,
                1 deg, votes >= 1/4 of the smaller image side); the strongest line, averaged
                with a parallel one (< 2 deg, < 1/8 of the smaller side away: the tape's other
                edge) when there is one; endpoints undistorted

Reliability: confidence bins (0.1 wide) of the reported lines against their hit rate.
Times: per frame, grey/colour conversion included, OpenCV on ``--threads`` threads (1 = the
one-core figure of the issue).
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import fields, replace
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.detector_worker import load_yaml_section  # noqa: E402  (one reader of the YAML)
from sim_node.floors import (DEV_SEED, DOWNWARD, FINAL_SEED, NARROW, NODE_SET,  # noqa: E402
                             REALISTIC, FloorFrames, Frame)
from visionpf_ros.core import line_detection as ld  # noqa: E402
from visionpf_ros.core.geometry.camera import (  # noqa: E402
    CameraIntrinsics, features_from_points, wrap_angle)
from visionpf_ros.core.geometry.mount import (CameraExtrinsics, GroundProjection,  # noqa: E402
                                              VirtualCamera)

SCENE_SETS = {"realistic": REALISTIC, "node": NODE_SET, "downward": DOWNWARD}

HIT_DEG, HIT_PX = 1.0, 3.0
Line = tuple[np.ndarray, np.ndarray]        # point, unit direction (undistorted px)
# line or None, confidence[, (steady ms, cold ms, steady CPU ms, hypotheses tried)]
Result = tuple


# ---------------------------------------------------------------------------- geometry
def intrinsics(frame: Frame) -> CameraIntrinsics:
    return CameraIntrinsics.from_camera_info(frame.width, frame.height, frame.k, frame.d)


def features_to_line(rho: float, theta: float, frame: Frame) -> Line:
    """Image-plane features -> undistorted pixel line (ideal intrinsics)."""
    k = frame.k
    ideal = CameraIntrinsics(frame.width, frame.height, k[0], k[4], k[2], k[5])
    n = np.array([-math.sin(theta), math.cos(theta)])
    t = np.array([math.cos(theta), math.sin(theta)])
    p = ideal.image_plane_to_pixels(np.array([rho * n, rho * n + 0.1 * t]))
    d = p[1] - p[0]
    return p[0], d / np.linalg.norm(d)


def errors(line: Line, frame: Frame) -> tuple[float, float]:
    """(angle error [deg], offset error at the image centre [px]) against the truth."""
    a, b = (np.array(v) for v in frame.truth_px)
    t_true = (b - a) / np.linalg.norm(b - a)
    n_true = np.array([-t_true[1], t_true[0]])
    p, t = line
    ang = math.degrees(math.acos(min(1.0, abs(float(t @ t_true)))))
    c = np.array([(frame.width - 1) / 2.0, (frame.height - 1) / 2.0])
    # intersection of the detected line with the true normal through the centre's foot point
    foot = a + ((c - a) @ t_true) * t_true
    denom = float(t @ t_true)
    if abs(denom) < 1e-9:
        return ang, math.inf
    s = float((foot - p) @ t_true) / denom
    q = p + s * t
    return ang, abs(float((q - foot) @ n_true))


def undistort_points(uv: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    n = intr.pixels_to_normalized(np.asarray(uv, float).reshape(-1, 2))
    return np.column_stack((intr.fx * n[:, 0] + intr.cx, intr.fy * n[:, 1] + intr.cy))


def to_gray(frame: Frame) -> np.ndarray:
    """Return the frame's luma (what the OpenCV baselines read)."""
    if frame.image.ndim == 2:
        return frame.image
    code = cv2.COLOR_RGB2GRAY if frame.encoding == "rgb8" else cv2.COLOR_BGR2GRAY
    return cv2.cvtColor(frame.image, code)


# ---------------------------------------------------------------------------- methods
def _config_from_yaml(module, values: dict, **overrides):
    """Build the module's detector config from a line_detector YAML section (+ per-frame)."""
    params = getattr(module, "PARAMETERS", None)
    if params is not None:   # the declarative parameter layer
        vals = {k: v for k, v in values.items() if k in {s.name for s in params.specs}}
        vals.update(overrides)
        return params.validate(vals)[1]
    names = {f.name for f in fields(module.DetectorConfig)}
    kwargs = {k: v for k, v in values.items() if k in names}
    kwargs["roi"] = tuple(int(values.get(k, 0)) for k in ("roi_x", "roi_y", "roi_width",
                                                          "roi_height"))
    kwargs.update({k: v for k, v in overrides.items() if k in names})
    for k, v in list(kwargs.items()):
        default = getattr(module.DetectorConfig, k, None)
        if isinstance(v, int) and not isinstance(v, bool) and isinstance(default, float):
            kwargs[k] = float(v)
    return module.DetectorConfig(**kwargs)


def _detectors(module, yaml_values: dict) -> Callable[..., object]:
    """Return a getter of LineDetectors of ``module``, one per configuration override (cached)."""
    cache: dict = {}

    def get(**over):
        key = tuple(sorted(over.items()))
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[key] = module.LineDetector(_config_from_yaml(module, yaml_values, **over))
        return cache[key]
    return get


def make_detector(module, yaml_values: dict, told: bool = False,
                  collect: list | None = None) -> Callable[[Frame], Result]:
    """
    Build a LineDetector of ``module`` configured from the YAML section.

    Per frame: CameraInfo, height.
    """
    channel = yaml_values.get("color_channel", "gray")
    detector = _detectors(module, yaml_values)

    def run(frame: Frame) -> Result:
        over: dict = {}
        if "camera_height" in _spec_names(module):
            over["camera_height"] = frame.camera_height
        if told:
            over["tape_width_px"] = frame.tape_width_px if frame.has_tape else 8.0
            over["polarity"] = frame.info.get("luma_polarity", "dark")
            over.pop("tape_width_m", None)
        det = detector(**over)
        intr = intrinsics(frame)
        data = frame.image.tobytes()

        def once():
            det.reset()
            if hasattr(det, "process_image"):
                return det.process_image(data, frame.width, frame.height, frame.step,
                                         frame.encoding, intr)
            return det.process(ld_gray(module, frame, channel), intr)
        # cold: a new camera (its CameraInfo, then the first image); steady: the next image
        t0 = time.perf_counter()
        if hasattr(det, "prepare"):
            det.prepare(intr)
        once()
        if collect is not None:
            def hook(centre, direction, features):
                ok = False
                if frame.has_tape:
                    ang, off = errors((centre, direction), frame)
                    ok = ang <= HIT_DEG and off <= HIT_PX
                collect.append((features, ok, frame.index))
            det.evidence_hook = hook
        t1, c1 = time.perf_counter(), time.thread_time()
        m = once()
        t2, c2 = time.perf_counter(), time.thread_time()
        det.evidence_hook = None
        timing = ((t2 - t1) * 1e3, (t1 - t0) * 1e3, (c2 - c1) * 1e3,
                  int(getattr(m, "hypotheses", 0)))
        if not m.found:
            return None, 0.0, timing
        return features_to_line(m.rho, m.theta, frame), float(m.confidence), timing
    return run


# the camera's motion between two frames of a stream at 10 Hz (image-space, undistorted px)
FOLLOW_ROTATION_DEG = 2.0
FOLLOW_SHIFT_PX = 3.0


def moved_frame(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """
    Make the next frame of a stream: ``frame`` seen after a small camera motion.

    The motion is a rotation (up to FOLLOW_ROTATION_DEG) about the principal point and a shift
    (up to FOLLOW_SHIFT_PX per axis) of the undistorted image, seeded by the frame's index; the
    lens distortion is applied again, so the moved image is what the same camera would see.
    Returns the image and the 2x3 affine map from the frame's undistorted pixels to the moved
    one's.
    """
    rng = np.random.default_rng((frame.index, 20261216))
    phi = math.radians(rng.uniform(-FOLLOW_ROTATION_DEG, FOLLOW_ROTATION_DEG))
    shift = rng.uniform(-FOLLOW_SHIFT_PX, FOLLOW_SHIFT_PX, 2)
    intr = intrinsics(frame)
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s], [s, c]])
    centre = np.array([intr.cx, intr.cy])
    motion = np.column_stack((rot, centre + shift - rot @ centre))
    if not intr.has_distortion:
        image = cv2.warpAffine(frame.image, motion, (frame.width, frame.height),
                               flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return image, motion
    # moved pixel -> undistorted -> the frame's undistorted (inverse motion) -> distorted,
    # on an 8 px grid (the maps are smooth), interpolated to every pixel
    step = 8
    gu, gv = np.meshgrid(np.arange(0, frame.width + step, step, dtype=np.float64),
                         np.arange(0, frame.height + step, step, dtype=np.float64))
    q = undistort_points(np.column_stack((gu.ravel(), gv.ravel())), intr)
    p = (q - motion[:, 2]) @ rot     # inverse of the rigid motion (rot^T applied on the right)
    src = intr.normalized_to_pixels(np.column_stack(((p[:, 0] - intr.cx) / intr.fx,
                                                     (p[:, 1] - intr.cy) / intr.fy)))
    mx, my = np.meshgrid(np.arange(frame.width, dtype=np.float32) / step,
                         np.arange(frame.height, dtype=np.float32) / step)
    maps = [cv2.remap(src[:, k].reshape(gu.shape).astype(np.float32), mx, my, cv2.INTER_LINEAR)
            for k in (0, 1)]
    image = cv2.remap(frame.image, maps[0], maps[1], cv2.INTER_LINEAR,
                      borderMode=cv2.BORDER_REFLECT)
    return image, motion


def make_follower(module, yaml_values: dict) -> Callable[[Frame], Result]:
    """
    Build the shipped detector following a line: a frame, then its :func:`moved_frame`.

    The two are images of one stream 0.1 s apart (the second is tracked when the first found a
    line). The result is the second image's, its line mapped back into the frame (the motion is
    rigid: angles and offsets keep their values); its timing is the second image's, and the
    "cold" time is the first image's.
    """
    detector = _detectors(module, yaml_values)

    def run(frame: Frame) -> Result:
        det = detector(camera_height=frame.camera_height)
        intr = intrinsics(frame)
        image, motion = moved_frame(frame)
        first, second = frame.image.tobytes(), image.tobytes()
        det.reset()
        det.prepare(intr)
        t0 = time.perf_counter()
        det.process_image(first, frame.width, frame.height, frame.step, frame.encoding, intr,
                          stamp=0.0)
        t1, c1 = time.perf_counter(), time.thread_time()
        m = det.process_image(second, frame.width, frame.height, frame.step, frame.encoding,
                              intr, stamp=0.1)
        t2, c2 = time.perf_counter(), time.thread_time()
        timing = ((t2 - t1) * 1e3, (t1 - t0) * 1e3, (c2 - c1) * 1e3,
                  int(getattr(m, "hypotheses", 0)))
        if not m.found:
            return None, 0.0, timing
        p, t = features_to_line(m.rho, m.theta, frame)
        rot, offset = motion[:, :2], motion[:, 2]
        return ((p - offset) @ rot, t @ rot), float(m.confidence), timing
    return run


def make_stream(module, yaml_values: dict) -> Callable[[Frame], Result]:
    """
    Build one shipped detector that sees all frames in order as one stream, never reset.

    A harness that feeds unrelated frames to one detector, 0.1 s apart: each frame's camera
    height is set as a new configuration (which keeps the tracking state); only the frame's
    other camera tells the detector that the previous line is no prior. (The warm-up call of
    :func:`evaluate` shows it the first frame once before the run.)
    """
    state: dict = {}

    def run(frame: Frame) -> Result:
        config = _config_from_yaml(module, yaml_values, camera_height=frame.camera_height)
        det = state.get("detector")
        if det is None:
            det = state["detector"] = module.LineDetector(config)
        else:
            det.config = config
        stamp = state["stamp"] = state.get("stamp", 0.0) + 0.1
        intr = intrinsics(frame)
        t0, c0 = time.perf_counter(), time.thread_time()
        m = det.process_image(frame.image.tobytes(), frame.width, frame.height, frame.step,
                              frame.encoding, intr, stamp=stamp)
        t1, c1 = time.perf_counter(), time.thread_time()
        timing = ((t1 - t0) * 1e3, (t1 - t0) * 1e3, (c1 - c0) * 1e3,
                  int(getattr(m, "hypotheses", 0)))
        if not m.found:
            return None, 0.0, timing
        return features_to_line(m.rho, m.theta, frame), float(m.confidence), timing
    return run


def _spec_names(module) -> set[str]:
    params = getattr(module, "PARAMETERS", None)
    if params is not None:
        return {s.name for s in params.specs}
    return {f.name for f in fields(module.DetectorConfig)}


def ld_gray(module, frame: Frame, channel: str) -> np.ndarray:
    return module.image_to_gray(frame.image.tobytes(), frame.width, frame.height, frame.step,
                                frame.encoding, False, channel)


def _baseline_gray(frame: Frame) -> np.ndarray:
    return cv2.GaussianBlur(to_gray(frame), (5, 5), 0)


def otsu_fitline(frame: Frame) -> Result:
    gray = _baseline_gray(frame)
    _, mask = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    if np.count_nonzero(mask) > mask.size / 2:
        mask = 255 - mask      # the tape is the minority class
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None, 0.0
    c = max(contours, key=cv2.contourArea)
    (_, _), (rw, rh), _ = cv2.minAreaRect(c)
    long_side, short_side = max(rw, rh), max(min(rw, rh), 1.0)
    if long_side < 0.25 * min(frame.width, frame.height) or long_side / short_side < 4.0:
        return None, 0.0
    pts = undistort_points(c.reshape(-1, 2), intrinsics(frame)).astype(np.float32)
    vx, vy, x0, y0 = (float(v) for v in cv2.fitLine(pts, cv2.DIST_L2, 0, 0.01, 0.01).ravel())
    return (np.array([x0, y0]), np.array([vx, vy])), 1.0


def otsu_hough(frame: Frame) -> Result:
    gray = _baseline_gray(frame)
    t, _ = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    edges = cv2.Canny(gray, 0.5 * t, t)
    side = min(frame.width, frame.height)
    lines = cv2.HoughLines(edges, 1, math.pi / 180, int(side / 4))
    if lines is None or len(lines) == 0:
        return None, 0.0
    lines = np.asarray(lines).reshape(len(lines), -1)[:10, :2]
    r0, t0 = (float(v) for v in lines[0])
    rs = [r0]
    for r, th in lines[1:]:
        dth = abs(th - t0)
        if dth < math.radians(2.0) and abs(r - r0) < side / 8 and abs(r - r0) > 1.0:
            rs.append(float(r))
            break
        if abs(dth - math.pi) < math.radians(2.0) and abs(-r - r0) < side / 8 \
                and abs(-r - r0) > 1.0:
            rs.append(float(-r))
            break
    r = float(np.mean(rs))
    p = np.array([r * math.cos(t0), r * math.sin(t0)])
    d = np.array([-math.sin(t0), math.cos(t0)])
    # endpoints 100 px either side of the foot nearest the image centre, undistorted
    c = np.array([(frame.width - 1) / 2.0, (frame.height - 1) / 2.0])
    foot = p + ((c - p) @ d) * d
    q = undistort_points(np.array([foot - 100 * d, foot + 100 * d]), intrinsics(frame))
    dd = q[1] - q[0]
    return (q[0], dd / np.linalg.norm(dd)), 1.0


def previous_module(rev: str):
    """
    visionpf_ros.core.vision.line_detection as of git revision ``rev`` (relative imports kept).

    A single module up to 4148f5c, a package after it (its files are written to a temporary
    folder and imported from there).
    """
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True,
                              text=True).stdout

    name = "visionpf_ros.core._line_detection_previous"
    package = "visionpf_ros/core/vision/line_detection/"
    files = [f for f in git("ls-tree", "--name-only", rev, package).split() if f.endswith(".py")]
    if files:
        folder = Path(tempfile.mkdtemp(prefix="line_detection_previous_"))
        for file in files:
            (folder / Path(file).name).write_text(git("show", f"{rev}:{file}"), encoding="utf-8")
        spec = importlib.util.spec_from_file_location(name, folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    else:
        src = git("show", f"{rev}:visionpf_ros/core/vision/line_detection.py")
        spec = importlib.util.spec_from_loader(name, loader=None)
        module = importlib.util.module_from_spec(spec)
        module.__package__ = "visionpf_ros.core"
        sys.modules[name] = module
        exec(compile(src, f"{rev}:line_detection.py", "exec"), module.__dict__)
    yaml_text = git("show", f"{rev}:config/paper.yaml")
    return module, yaml.safe_load(yaml_text)["line_detector"]["ros__parameters"]


# ---------------------------------------------------------------------------- generation
_GEN: FloorFrames | None = None


def _init_worker(seed: int, options: dict) -> None:
    global _GEN
    _GEN = FloorFrames(seed, **options)


def _make(index: int) -> Frame:
    return _GEN.frame(index)


def generate(seed: int, n: int, jobs: int, cache: str = "", narrow: bool = False,
             scenes: str = "") -> list[Frame]:
    """
    Frames 0..n-1 of ``seed``; with ``cache`` (a folder) stored once per generator version.

    ``narrow``: only narrow tapes on big images (``floors.NARROW``); ``scenes``: the scene set
    of that name (``SCENE_SETS``) instead of the straight-tape frames.
    """
    if cache:
        import hashlib
        import pickle

        version = hashlib.sha256((ROOT / "sim_node" / "floors.py").read_bytes()).hexdigest()[:12]
        kind = f"{scenes}_" if scenes else "narrow_" if narrow else ""
        path = Path(cache) / f"floors_{kind}{seed}_{n}_{version}.pickle"
        if path.exists():
            with open(path, "rb") as f:
                return pickle.load(f)
        frames = generate(seed, n, jobs, narrow=narrow, scenes=scenes)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as f:
            pickle.dump(frames, f, protocol=pickle.HIGHEST_PROTOCOL)
        return frames
    options = dict(scenes=SCENE_SETS[scenes]) if scenes else NARROW if narrow else {}
    if jobs <= 1:
        gen = FloorFrames(seed, **options)
        return list(gen.frames(n))
    import multiprocessing as mp

    with mp.get_context("fork").Pool(jobs, _init_worker, (seed, options)) as pool:
        return pool.map(_make, range(n), chunksize=8)


# ---------------------------------------------------------------------------- report
def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def evaluate(frames: list[Frame], methods: dict[str, Callable[[Frame], Result]],
             dump: Path | None) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for name, fn in methods.items():
        fn(frames[0])  # warm-up (imports, caches)
        rows = []
        for frame in frames:
            t0, c0 = time.perf_counter(), time.thread_time()
            res = fn(frame)
            ms = cold = (time.perf_counter() - t0) * 1e3
            cpu, hyps = (time.thread_time() - c0) * 1e3, 0
            line, conf = res[:2]
            if len(res) > 2:
                ms, cold, cpu, hyps = res[2]
            row = dict(index=frame.index, groups=frame.groups, ms=ms, cold=cold, cpu=cpu,
                       hypotheses=hyps,
                       found=line is not None,
                       conf=conf, size=(frame.width, frame.height), tape=frame.has_tape)
            if frame.has_tape and line is not None:
                row["ang"], row["off"] = errors(line, frame)
                row["hit"] = row["ang"] <= HIT_DEG and row["off"] <= HIT_PX
            else:
                row["hit"] = False
            rows.append(row)
            if dump is not None and name in ("shipped", "told", "defaults") \
                    and (row["hit"] != frame.has_tape):
                _dump(dump, name, frame, row, line)
        out[name] = rows
    return out


def _dump(folder: Path, method: str, frame: Frame, row: dict, line: Line | None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    img = frame.image
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    else:
        img = img[..., ::-1].copy() if frame.encoding == "rgb8" else img.copy()
    tag = "fp" if not frame.has_tape else ("miss" if not row["found"] else "wrong")
    text = f"{frame.index} {tag} conf {row['conf']:.2f}"
    if "ang" in row:
        text += f" ang {row['ang']:.2f} off {row['off']:.1f}"
    cv2.putText(img, text, (5, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 255, 255), 1)
    cv2.putText(img, " ".join(frame.groups[1:]), (5, frame.height - 8), cv2.FONT_HERSHEY_SIMPLEX,
                0.4, (0, 255, 0), 1)
    cv2.imwrite(str(folder / f"{method}_{frame.index:04d}_{tag}.png"), img)


def group_table(results: dict[str, list[dict]], markdown: bool) -> list[str]:
    names = list(results)
    groups: list[str] = []
    for row in results[names[0]]:
        for g in row["groups"]:
            if g not in groups:
                groups.append(g)
    order = ["all", "clean"] + sorted(g for g in groups if g.startswith("tape:")) + ["no tape"] \
        + sorted(g for g in groups if g.startswith("size:")) \
        + sorted(g for g in groups if g.startswith("enc:")) \
        + sorted(g for g in groups if g.startswith("floor:"))
    order += sorted(g for g in groups if g not in order)
    lines = []
    head = ["group", "frames"] + [f"{m} hit / FP %" for m in names]
    lines.append("| " + " | ".join(head) + " |" if markdown
                 else "  ".join(f"{h:>20}" if i else f"{h:14}" for i, h in enumerate(head)))
    if markdown:
        lines.append("|" + "---|" * len(head))
    for g in order:
        if g not in groups:
            continue
        cells = []
        n_tape = n_none = 0
        for m in names:
            rows = [r for r in results[m] if g in r["groups"]]
            tape = [r for r in rows if r["tape"]]
            none = [r for r in rows if not r["tape"]]
            n_tape, n_none = len(tape), len(none)
            hit = f"{100.0 * np.mean([r['hit'] for r in tape]):.0f}" if tape else "-"
            fp = f"{100.0 * np.mean([r['found'] for r in none]):.0f}" if none else "-"
            cells.append(f"{hit} / {fp}")
        count = f"{n_tape}+{n_none}" if n_none else f"{n_tape}"
        row = [g, count] + cells
        lines.append("| " + " | ".join(row) + " |" if markdown
                     else "  ".join(f"{c:>20}" if i else f"{c:14}" for i, c in enumerate(row)))
    return lines


def error_table(results: dict[str, list[dict]], markdown: bool,
                groups=("all", "clean")) -> list[str]:
    lines = []
    head = ["method", "group", "reported", "angle deg p50 / p90 / p99",
            "offset px p50 / p90 / p99",
            "ms p50 / p99 (640x480)", "ms p50 / p99 (1280x720)",
            "new camera: first frame ms p50 / max"]
    lines.append("| " + " | ".join(head) + " |" if markdown else " | ".join(head))
    if markdown:
        lines.append("|" + "---|" * len(head))
    for m, rows in results.items():
        for g in groups:
            sel = [r for r in rows if g in r["groups"] and r["tape"]]
            if not sel:
                continue
            rep = [r for r in sel if r["found"]]
            ang = [r["ang"] for r in rep]
            off = [r["off"] for r in rep if math.isfinite(r["off"])]
            t = {s: [r["ms"] for r in rows if r["size"] == s and g in r["groups"]]
                 for s in ((640, 480), (1280, 720))}
            cells = [m, g, f"{len(rep)}/{len(sel)}",
                     f"{pct(ang, 50):.3f} / {pct(ang, 90):.3f} / {pct(ang, 99):.2f}",
                     f"{pct(off, 50):.3f} / {pct(off, 90):.3f} / {pct(off, 99):.2f}"]
            for s in ((640, 480), (1280, 720)):
                cells.append(f"{pct(t[s], 50):.2f} / {pct(t[s], 99):.2f}" if t[s] else "-")
            cold = [r["cold"] for r in rows if g in r["groups"]]
            cells.append(f"{pct(cold, 50):.1f} / {max(cold):.0f}")
            lines.append("| " + " | ".join(cells) + " |" if markdown else " | ".join(cells))
    return lines


def timing_table(results: dict[str, list[dict]], markdown: bool) -> list[str]:
    """Steady frame time per resolution: wall and CPU (thread) time, median / p95 / p99 [ms]."""
    sizes = sorted({r["size"] for rows in results.values() for r in rows})
    head = ["method", "size", "frames", "wall ms p50 / p95 / p99", "CPU ms p50 / p95 / p99",
            "hypotheses p50 / max"]
    lines = ["| " + " | ".join(head) + " |" if markdown else " | ".join(head)]
    if markdown:
        lines.append("|" + "---|" * len(head))
    for m, rows in results.items():
        for s in sizes:
            sel = [r for r in rows if r["size"] == s]
            wall, cpu = [r["ms"] for r in sel], [r["cpu"] for r in sel]
            hyps = [r["hypotheses"] for r in sel]
            cells = [m, f"{s[0]}x{s[1]}", str(len(sel)),
                     " / ".join(f"{pct(wall, q):.2f}" for q in (50, 95, 99)),
                     " / ".join(f"{pct(cpu, q):.2f}" for q in (50, 95, 99)),
                     f"{pct(hyps, 50):.0f} / {max(hyps)}"]
            lines.append("| " + " | ".join(cells) + " |" if markdown else " | ".join(cells))
    return lines


def slowest(results: dict[str, list[dict]], n: int) -> list[str]:
    """List the n slowest frames (CPU time) of each detector method."""
    lines = []
    for m, rows in results.items():
        if not any(r["hypotheses"] for r in rows):
            continue
        top = sorted(rows, key=lambda r: -r["cpu"])[:n]
        lines.append(f"{m}: {n} slowest frames (CPU ms, wall ms, hypotheses, groups)")
        lines += [f"  {r['index']:4d} {r['cpu']:6.2f} {r['ms']:6.2f} {r['hypotheses']} "
                  f"{' '.join(r['groups'][1:])}" for r in top]
    return lines


def calibration_bins(reported: list[dict]) -> tuple[list[tuple], float]:
    """Return (lo, hi, lines, mean confidence, hit rate) per 0.1 bin of confidence, and the ECE."""
    edges = np.linspace(0.0, 1.0, 11)
    bins, ece = [], 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        b = [r for r in reported if lo <= r["conf"] < hi or (hi == 1.0 and r["conf"] == 1.0)]
        if not b:
            continue
        rate = float(np.mean([r["hit"] for r in b]))
        mean_conf = float(np.mean([r["conf"] for r in b]))
        ece += len(b) * abs(rate - mean_conf)
        bins.append((lo, hi, len(b), mean_conf, rate))
    return bins, ece / max(len(reported), 1)


def reliability(results: dict[str, list[dict]], markdown: bool,
                methods: tuple[str, ...]) -> list[str]:
    lines = []
    for m in methods:
        if m not in results:
            continue
        rep = [r for r in results[m] if r["found"]]
        lines.append(f"{m}: confidence of the {len(rep)} reported lines vs their hit rate "
                     "(a line on a no-tape frame is a miss)")
        if markdown:
            lines.append("")
            lines.append("| confidence | lines | hit rate |")
            lines.append("|---|---|---|")
        bins, ece = calibration_bins(rep)
        for lo, hi, n, _, rate in bins:
            bar = "#" * int(round(20 * rate))
            lines.append(f"| {lo:.1f}-{hi:.1f} | {n} | {100 * rate:.0f} % |" if markdown
                         else f"  {lo:.1f}-{hi:.1f}  {n:4d}  {100 * rate:5.1f} %  {bar}")
        lines.append(f"expected calibration error {ece:.3f}")
        lines.append("")
    return lines


def fit_calibration(samples: list) -> tuple[float, ...]:
    """
    Fit a logistic regression of 'this line is a hit' on the evidence features.

    Newton's method with a small ridge.
    """
    x = np.array([list(f) for f, _, _ in samples], float)
    y = np.array([float(ok) for _, ok, _ in samples])
    a = np.column_stack((np.ones(len(x)), x))
    beta = np.zeros(a.shape[1])
    ridge = 1e-2 * np.eye(a.shape[1])
    ridge[0, 0] = 0.0
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-np.clip(a @ beta, -50, 50)))
        grad = a.T @ (p - y) + ridge @ beta
        hess = (a * (p * (1 - p))[:, None]).T @ a + ridge
        step = np.linalg.solve(hess, grad)
        beta -= step
        if np.abs(step).max() < 1e-8:
            break
    return tuple(float(round(b, 3)) for b in beta)


# ---------------------------------------------------------------------------- scene benchmark
SCENE_DEV_SEED = 1          # tune on this one (docs/benchmarks.md); the lead draws the final
TILTED_HIT_DEG, TILTED_HIT_M = 2.0, 0.01   # a tilted mount's virtual features: 2 deg / 1 cm
FAR_FACTOR = 5.0            # a line beyond 5 x the hit tolerance is a false line
DETECTORS_DEFAULT = "today=e2858bd,new=tree"


def detector_tree(rev: str) -> Path:
    """Return a folder with visionpf_ros/ and config/ of git revision ``rev`` ('tree': here)."""
    if rev == "tree":
        return ROOT
    import io
    import tarfile

    folder = Path(tempfile.mkdtemp(prefix=f"detector_{rev}_"))
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "visionpf_ros", "config"],
                             check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def split_detector(spec: str) -> tuple[str, str, list[str]]:
    """Split ``name=REV[:key=value:...]`` into the name, the revision and its overrides."""
    name, rest = spec.split("=", 1)
    rev, *overrides = rest.split(":")
    return name, rev, overrides


def run_detector(tree: Path, frames_file: Path, mode: str, threads: int,
                 overrides: Sequence[str] = ()) -> list[dict]:
    """Run a tree's detector on the pickled frames in a child (bench/detector_worker.py)."""
    import pickle

    out = frames_file.with_suffix(f".{os.getpid()}.{mode}.out")
    subprocess.run([sys.executable, str(ROOT / "bench" / "detector_worker.py"), str(tree),
                    str(frames_file), str(out), "--mode", mode, "--threads", str(threads),
                    *(f"--set={o}" for o in overrides)],
                   check=True)
    with open(out, "rb") as f:
        rows = pickle.load(f)
    out.unlink()
    return rows


def projection_of(frame: Frame) -> GroundProjection:
    """Return the told mount's ground projection (a tilted frame's virtual features)."""
    m = frame.mount
    return GroundProjection(CameraExtrinsics(m["camera_d"], 0.0, m["camera_height"],
                                             m["camera_roll"], m["camera_pitch"],
                                             m["camera_beta"]), intrinsics(frame))


def line_to_features(line: Line, frame: Frame) -> tuple[float, float] | None:
    """Map an undistorted pixel line to the features of the frame's truth camera (forward)."""
    p, t = line
    k = frame.k
    ideal = CameraIntrinsics(frame.width, frame.height, k[0], k[4], k[2], k[5])
    if not frame.tilted:
        q = ideal.pixels_to_image_plane(np.array([p, p + 50.0 * t]))
        rho, theta = features_from_points(q[0], q[1])
        if abs(theta) > math.pi / 2:   # travel up the image
            rho, theta = -rho, wrap_angle(theta + math.pi)
        return rho, theta
    projection = projection_of(frame)
    c = np.array([(frame.width - 1) / 2.0, (frame.height - 1) / 2.0])
    foot = p + ((c - p) @ t) * t
    uv = foot + np.linspace(-0.5, 0.5, 41)[:, None] * frame.height * t
    n = np.column_stack(((uv[:, 0] - k[2]) / k[0], (uv[:, 1] - k[5]) / k[4]))
    ground, hits = projection.normalized_to_ground_points(n)
    ground = ground[hits & (np.hypot(*(ground - [frame.mount["camera_d"], 0]).T) < 5.0)]
    if len(ground) < 2:
        return None
    a, b = ground[0], ground[-1]
    if b[0] < a[0]:
        a, b = b, a
    return VirtualCamera(frame.mount["virtual_camera_height"]).features_from_ground_points(a, b)


def feature_errors(rho: float, theta: float, frame: Frame) -> tuple[float, float]:
    """
    (direction error [deg], offset at the reference point) of features against the truth.

    The offset is measured along the true tangent's normal through the reference point (the
    foot of the image-plane origin on it), in pixels for a downward camera, metres for a
    tilted mount's virtual camera. Reversed travel is a 180 deg error.
    """
    truth = frame.truth
    n_true = np.array([-math.sin(truth.theta), math.cos(truth.theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    ang = abs(math.degrees(wrap_angle(theta - truth.theta)))
    denom = float(n @ n_true)
    if abs(denom) < 1e-9:
        return ang, math.inf
    offset = abs((rho - truth.rho * float(n @ n_true)) / denom)   # image-plane units
    return ang, offset * (frame.k[0] if truth.camera == "physical" else 1.0 / truth.gamma)


def tolerance(frame: Frame) -> tuple[float, float]:
    """Return a frame's hit tolerance: degrees, and the offset unit of feature_errors."""
    return (TILTED_HIT_DEG, TILTED_HIT_M) if frame.tilted else (HIT_DEG, HIT_PX)


def score(frame: Frame, found: bool, rho: float = math.nan, theta: float = math.nan,
          line: Line | None = None) -> dict:
    """Score one reported line (features, or an undistorted pixel line) against the truth."""
    row = dict(found=found, hit=False, far=False)
    if not found or not frame.has_tape:
        return row
    if frame.truth is None:   # the straight-tape set: its pixel-line truth
        line = line if line is not None else features_to_line(rho, theta, frame)
        ang, off = errors(line, frame)
    else:
        if line is not None:
            feats = line_to_features(line, frame)
            if feats is None:
                return dict(row, far=True, ang=math.inf, off=math.inf)
            rho, theta = feats
        ang, off = feature_errors(rho, theta, frame)
    deg, dist = tolerance(frame)
    return dict(row, ang=ang, off=off, hit=ang <= deg and off <= dist,
                far=ang > FAR_FACTOR * deg or off > FAR_FACTOR * dist)


def mode_of(frame: Frame) -> str:
    return "tilted" if frame.tilted else "downward"


def scene_rows(frames: list[Frame], results: list[dict]) -> list[dict]:
    """Join a detector's per-frame results with the frames' groups and scores."""
    rows = []
    for frame, r in zip(frames, results):
        row = dict(r, groups=frame.groups, tape=frame.has_tape, mode=mode_of(frame),
                   size=(frame.width, frame.height),
                   conf=r["confidence"] if r["found"] else 0.0)
        row.update(score(frame, r["found"], r["rho"], r["theta"]))
        rows.append(row)
    return rows


def baseline_rows(frames: list[Frame], method: Callable[[Frame], Result]) -> list[dict]:
    """Run an OpenCV baseline in this process on every frame, timed on one thread."""
    rows = []
    for frame in frames:
        t0, c0 = time.perf_counter(), time.thread_time()
        line, conf = method(frame)[:2]
        ms, cpu = (time.perf_counter() - t0) * 1e3, (time.thread_time() - c0) * 1e3
        row = dict(index=frame.index, found=line is not None, confidence=conf,
                   conf=conf if line is not None else 0.0, cold_ms=ms, cold_cpu_ms=cpu,
                   tracking_ms=ms, tracking_cpu_ms=cpu, groups=frame.groups, tape=frame.has_tape,
                   mode=mode_of(frame), size=(frame.width, frame.height), features=(),
                   candidates=[], reason="")
        row.update(score(frame, line is not None, line=line))
        rows.append(row)
    return rows


def group_order(groups: list[str]) -> list[str]:
    prefixes = ("mount:", "path:", "width:", "height:", "pitch:", "floor:", "tape:", "size:",
                "enc:")
    order = [g for g in ("all", "clean", "end", "no tape") if g in groups]
    for prefix in prefixes:
        order += sorted(g for g in groups if g.startswith(prefix))
    return order + sorted(g for g in groups if g not in order)


def scene_group_table(results: dict[str, list[dict]], frames: list[Frame],
                      split_mount: bool = True) -> list[str]:
    """Per group: hit % / false % (a line on a no-tape frame, or far off) of every method."""
    names = list(results)
    groups = group_order(sorted({g for f in frames for g in f.groups}))
    head = ["group", "frames"] + [f"{m} hit / false %" for m in names]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    modes = [("", None)] + ([(" (downward)", "downward"), (" (tilted)", "tilted")]
                            if split_mount else [])
    for g in groups:
        for suffix, mode in modes:
            if mode is not None and (g.startswith(("mount:", "pitch:")) or g == "clean"):
                continue
            if mode is not None and g not in ("all", "no tape") and not g.startswith("path:"):
                continue
            cells, count = [], ""
            for m in names:
                rows = [r for r in results[m] if g in r["groups"]
                        and (mode is None or r["mode"] == mode)]
                tape = [r for r in rows if r["tape"]]
                none = [r for r in rows if not r["tape"]]
                if not rows:
                    break
                hit = f"{100.0 * np.mean([r['hit'] for r in tape]):.1f}" if tape else "-"
                false = (100.0 * (sum(r["found"] for r in none) + sum(r["far"] for r in tape))
                         / len(rows))
                cells.append(f"{hit} / {false:.1f}")
                count = f"{len(tape)}+{len(none)}" if none else f"{len(tape)}"
            if len(cells) == len(names):
                lines.append("| " + " | ".join([g + suffix, count] + cells) + " |")
    return lines


def scene_error_table(results: dict[str, list[dict]]) -> list[str]:
    """Error percentiles of the reported lines on clean frames and on all frames, per mode."""
    head = ["method", "frames", "reported", "angle deg p50 / p90", "offset p50 / p90"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m, rows in results.items():
        for group in ("clean", "all"):
            for mode, unit, scale in (("downward", "px", 1.0), ("tilted", "mm", 1e3)):
                sel = [r for r in rows if group in r["groups"] and r["tape"]
                       and r["mode"] == mode]
                rep = [r for r in sel if r["found"] and "ang" in r]
                if not sel:
                    continue
                ang = [r["ang"] for r in rep]
                off = [r["off"] * scale for r in rep if math.isfinite(r["off"])]
                lines.append(f"| {m} | {group} {mode} | {len(rep)}/{len(sel)} | "
                             f"{pct(ang, 50):.3f} / {pct(ang, 90):.2f} | "
                             f"{pct(off, 50):.3f} / {pct(off, 90):.2f} {unit} |")
    return lines


def scene_timing_table(results: dict[str, list[dict]]) -> list[str]:
    """
    Frame time on one core: 640x480 cold and tracking p50 / p99, 1280x720 cold p99 [ms].

    Wall time, and in brackets this thread's CPU time (what a busy machine's scheduling and
    steal do not inflate).
    """
    head = ["method", "mode", "640x480 cold p50 / p99", "640x480 tracking p50 / p99",
            "1280x720 cold p99"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def two(rows: list[dict], key: str) -> str:
        wall, cpu = [r[key + "_ms"] for r in rows], [r[key + "_cpu_ms"] for r in rows]
        return (f"{pct(wall, 50):.2f} / {pct(wall, 99):.2f} "
                f"({pct(cpu, 50):.2f} / {pct(cpu, 99):.2f})")
    for m, rows in results.items():
        for mode in ("downward", "tilted", "all"):
            sel = [r for r in rows if mode in ("all", r["mode"])]
            vga = [r for r in sel if r["size"] == (640, 480)]
            hd = [r for r in sel if r["size"] == (1280, 720)]
            hd_text = (f"{pct([r['cold_ms'] for r in hd], 99):.2f} "
                       f"({pct([r['cold_cpu_ms'] for r in hd], 99):.2f})")
            lines.append(f"| {m} | {mode} | {two(vga, 'cold')} | {two(vga, 'tracking')} | "
                         f"{hd_text} |")
    return lines


def scene_reliability(results: dict[str, list[dict]], methods: list[str]) -> list[str]:
    """Confidence vs accuracy of the reported lines per camera mode, and the ECE."""
    lines = []
    for m in methods:
        for mode in ("downward", "tilted"):
            rep = [r for r in results[m] if r["found"] and r["mode"] == mode]
            if not rep:
                continue
            lines += [f"{m}, {mode}: {len(rep)} reported lines (on a no-tape frame: a miss)", "",
                      "| confidence | lines | mean confidence | hit rate |", "|---|---|---|---|"]
            bins, ece = calibration_bins(rep)
            lines += [f"| {lo:.1f}-{hi:.1f} | {n} | {mean_conf:.2f} | {100 * rate:.0f} % |"
                      for lo, hi, n, mean_conf, rate in bins]
            lines += ["", f"expected calibration error {ece:.3f}", ""]
    return lines


def dump_evidence(path: Path, frames: list[Frame], results: dict[str, list[dict]],
                  detectors: list[str], set_name: str = "") -> int:
    """
    Write every examined line's evidence and label (hit) as CSV; return the row count.

    One column per evidence feature, named as this tree's ``tape.evidence.FEATURES`` (``e0``,
    ``e1``, ... when a revision's detector measured other ones), then the set and the frame's
    groups (space-separated) for ``fit_confidence.py``.
    """
    import csv

    from visionpf_ros.core.vision.tape.evidence import FEATURES

    by_index = {f.index: f for f in frames}
    count = max((len(r["features"]) for m in detectors for r in results[m]), default=0)
    names = list(FEATURES) if count == len(FEATURES) else [f"e{i}" for i in range(count)]
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "frame", "mode", "tape", "kind", "hit", "far", "confidence",
                         *names, "set", "groups", "sigma_theta_deg", "bend_rad"])
        rows = 0
        for m in detectors:
            for row in results[m]:
                frame = by_index[row["index"]]
                if row["found"] and len(row["features"]) == count:
                    writer.writerow([m, frame.index, row["mode"], int(frame.has_tape),
                                     "reported", int(row["hit"]),
                                     int(row["far"] or not frame.has_tape), f"{row['conf']:.6f}",
                                     *(f"{v:.6g}" for v in row["features"]), set_name,
                                     " ".join(frame.groups),
                                     f"{row.get('sigma_theta_deg', math.nan):.6g}",
                                     f"{row.get('bend_rad', math.nan):.6g}"])
                    rows += 1
                for a, b, evidence in row["candidates"]:   # a legacy detector's other lines
                    if len(evidence) != count:
                        continue
                    if isinstance(a, tuple):   # centre and direction in undistorted pixels
                        s = score(frame, True, line=(np.array(a), np.array(b)))
                    else:                      # rho, theta of the features' camera
                        s = score(frame, True, a, b)
                    writer.writerow([m, frame.index, row["mode"], int(frame.has_tape),
                                     "candidate", int(s["hit"]),
                                     int(s["far"] or not frame.has_tape), "",
                                     *(f"{v:.6g}" for v in evidence), set_name,
                                     " ".join(frame.groups)])
                    rows += 1
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--seed", default="dev",
                        help=f"dev (= {SCENE_DEV_SEED}) or an integer: the final seed is "
                             "drawn once by the lead; never tune on it")
    parser.add_argument("--set", default="realistic",
                        choices=("realistic", "downward", "straight"),
                        help="scene frames (default), downward scene frames like issue 28's "
                             "held-out set 1 (floors.DOWNWARD) or the straight-tape frames")
    parser.add_argument("--detectors", default=DETECTORS_DEFAULT,
                        help="name=REV[:key=value...],...: a git revision's detector, or 'tree' "
                             "(this tree's), with line_detector parameters set over its "
                             "config/paper.yaml (e.g. floor=tree:detector_pipeline=floor)")
    parser.add_argument("--modes", default="unknown,told")
    parser.add_argument("--baselines", default="otsu_fitline,otsu_hough")
    parser.add_argument("--jobs", type=int, default=2, help="processes generating frames")
    parser.add_argument("--threads", type=int, default=1, help="cv2.setNumThreads while timing")
    parser.add_argument("--cache", default="", help="folder keeping generated frames")
    parser.add_argument("--dump-evidence", default="",
                        help="CSV of every examined line's evidence and label (dev seed only)")
    parser.add_argument("--legacy", action="store_true",
                        help="the old in-process benchmark (its own options, see legacy_main)")
    args = parser.parse_args()
    seed = SCENE_DEV_SEED if args.seed == "dev" else int(args.seed)
    if args.dump_evidence and seed != SCENE_DEV_SEED:
        parser.error("--dump-evidence fits a calibration: only on the dev seed")
    import pickle

    t0 = time.perf_counter()
    frames = generate(seed, args.frames, args.jobs, args.cache,
                      scenes="" if args.set == "straight" else args.set)
    t_gen = time.perf_counter() - t0
    cv2.setNumThreads(args.threads)
    results: dict[str, list[dict]] = {}
    detectors = [split_detector(d) for d in args.detectors.split(",") if d]
    modes = [m for m in args.modes.split(",") if m]
    with tempfile.TemporaryDirectory(prefix="bench_floors_") as tmp:
        frames_file = Path(tmp) / "frames.pickle"
        with open(frames_file, "wb") as f:
            pickle.dump(frames, f, protocol=pickle.HIGHEST_PROTOCOL)
        for name, rev, overrides in detectors:
            tree = detector_tree(rev)
            for mode in modes:
                results[f"{name} {mode}"] = scene_rows(
                    frames, run_detector(tree, frames_file, mode, args.threads, overrides))
            if tree != ROOT:
                shutil.rmtree(tree)
    baselines = {"otsu_fitline": otsu_fitline, "otsu_hough": otsu_hough}
    for name in [b for b in args.baselines.split(",") if b]:
        results[name] = baseline_rows(frames, baselines[name])
    n_none = sum(not f.has_tape for f in frames)
    n_tilted = sum(f.tilted for f in frames)
    print(f"seed {args.seed} ({seed}), {args.set} set: {len(frames)} frames ({n_tilted} tilted, "
          f"{n_none} without tape) generated in {t_gen:.0f} s; detectors "
          f"{', '.join(n + ' = ' + ':'.join([r, *o]) for n, r, o in detectors)}; OpenCV "
          f"{cv2.__version__} on "
          f"{args.threads} thread(s); load average {os.getloadavg()[0]:.1f}")
    print(f"hit: downward (the physical camera) angle <= {HIT_DEG} deg and offset <= {HIT_PX} px"
          f" at the reference point; tilted (the virtual camera) <= {TILTED_HIT_DEG} deg and "
          f"<= {TILTED_HIT_M * 100:.0f} cm; false: a line on a no-tape frame or beyond "
          f"{FAR_FACTOR:g} x the tolerance (% of the group's frames); 'unknown' = "
          "config/paper.yaml as shipped (a tilted frame's mount told), 'told' = + the true "
          "tape width and camera height\n")
    for line in scene_group_table(results, frames):
        print(line)
    print("\nerrors of the reported lines (offset: px downward, mm tilted)\n")
    for line in scene_error_table(results):
        print(line)
    print(f"\nframe time [ms] on {args.threads} thread(s): cold = a new camera's first image "
          "(CameraInfo prepared before), tracking = the same image 0.1 s later\n")
    for line in scene_timing_table({k: v for k, v in results.items()
                                    if k.endswith("unknown") or k in baselines}):
        print(line)
    print()
    for line in scene_reliability(results, [k for k in results if k not in baselines]):
        print(line)
    if args.dump_evidence:
        count = dump_evidence(Path(args.dump_evidence), frames, results,
                              [k for k in results if k not in baselines], args.set)
        print(f"{args.dump_evidence}: {count} lines' evidence and labels")
    return 0


def legacy_main(argv: list[str]) -> int:
    """Run the straight-tape benchmark of the old detector in this process (``--legacy``)."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--seed", default="dev", help="dev, final or an integer")
    parser.add_argument("--methods",
                        default="shipped,noheight,told,following,otsu_fitline,otsu_hough")
    parser.add_argument("--previous", default="",
                        help="git revision of the previous detector (adds 'previous')")
    parser.add_argument("--jobs", type=int, default=2, help="processes generating frames")
    parser.add_argument("--threads", type=int, default=1, help="cv2.setNumThreads while measuring")
    parser.add_argument("--dump", default="",
                        help="folder for images of the shipped/told failures")
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--fit", action="store_true",
                        help="fit the confidence calibration on every line the defaults "
                             "examine (dev seed only)")
    parser.add_argument("--slowest", type=int, default=0,
                        help="list this many slowest frames per detector")
    parser.add_argument("--narrow", action="store_true",
                        help="only narrow tapes (4.5-8 px) on 640x480 and 1280x720 images")
    parser.add_argument("--cache", default="",
                        help="folder keeping generated frames "
                             "(per seed, count, generator version)")
    args = parser.parse_args(argv)
    seed = {"dev": DEV_SEED, "final": FINAL_SEED}.get(args.seed)
    seed = int(args.seed) if seed is None else seed
    t0 = time.perf_counter()
    frames = generate(seed, args.frames, args.jobs, args.cache, args.narrow)
    t_gen = time.perf_counter() - t0
    cv2.setNumThreads(args.threads)
    shipped_yaml = load_yaml_section(ROOT / "config" / "paper.yaml")
    available = {
        "shipped": lambda: make_detector(ld, shipped_yaml),
        "told": lambda: make_detector(ld, shipped_yaml, told=True),
        "noheight": lambda: (lambda run: lambda f: run(replace(
            f, camera_height=float(shipped_yaml["camera_height"]))))(
                make_detector(ld, shipped_yaml)),
        "following": lambda: make_follower(ld, shipped_yaml),
        "stream": lambda: make_stream(ld, shipped_yaml),
        "defaults": lambda: make_detector(ld, {}),
        "otsu_fitline": lambda: otsu_fitline,
        "otsu_hough": lambda: otsu_hough,
    }
    methods = {}
    for name in [m for m in args.methods.split(",") if m]:
        methods[name] = available[name]()
    samples: list = []
    if args.fit:
        if seed == FINAL_SEED:
            parser.error("never fit on the final seed")
        methods = {"defaults": make_detector(ld, {}, collect=samples)}
    if args.previous:
        module, prev_yaml = previous_module(args.previous)
        methods["previous"] = make_detector(module, prev_yaml)
    t1 = time.perf_counter()
    results = evaluate(frames, methods, Path(args.dump) if args.dump else None)
    t_eval = time.perf_counter() - t1
    if args.fit:
        beta = fit_calibration(samples)
        hits = sum(ok for _, ok, _ in samples)
        print(f"{len(samples)} lines ({hits} hits); CALIBRATION = {beta}")
    n_none = sum(not f.has_tape for f in frames)
    kind = " narrow tapes" if args.narrow else ""
    print(f"seed {args.seed} ({seed}){kind}: {len(frames)} frames ({n_none} without tape) "
          f"generated in {t_gen:.1f} s with {args.jobs} processes; methods evaluated in "
          f"{t_eval:.1f} s; "
          f"OpenCV {cv2.__version__} on {cv2.getNumThreads()} thread(s); "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"hit = angle <= {HIT_DEG} deg and offset <= {HIT_PX} px at the image centre; "
          "FP = a line on a no-tape frame; 'frames' = with tape + without\n")
    for line in group_table(results, args.markdown):
        print(line)
    print()
    for line in error_table(results, args.markdown):
        print(line)
    print()
    print(f"steady frame time on {cv2.getNumThreads()} OpenCV thread(s), load average "
          f"{os.getloadavg()[0]:.1f}; CPU = this thread's time (without the hypervisor's steal)")
    for line in timing_table(results, args.markdown):
        print(line)
    if args.slowest:
        for line in slowest(results, args.slowest):
            print(line)
    print()
    for line in reliability(results, args.markdown,
                            tuple(m for m in ("shipped", "told", "previous") if m in results)):
        print(line)
    return 0


if __name__ == "__main__":
    if "--legacy" in sys.argv:
        raise SystemExit(legacy_main([a for a in sys.argv[1:] if a != "--legacy"]))
    raise SystemExit(main())
