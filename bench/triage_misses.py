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
Classify the tape frames this tree's detector misses (no hit, no false line) by the stage.

    .venv/bin/python bench/triage_misses.py CACHE.pickle [CACHE.pickle ...] [--frames N]
        [--list] [--draw FOLDER] [--by floor,width,mount,path]

CACHE is a floors benchmark cache (``--cache`` of bench_detector_floors.py or
bench_detector_node.py). Each frame runs as ``bench/detector_worker.py`` runs it (width and
height unknown; the first, scored pass: :func:`triage_curves.cold`). A tape frame that is
neither a hit nor a false line (:mod:`triage_false`'s classes) is a miss. A miss without a
line is classified by the first stage of the tape finder that loses the true tape, measured
on the floor view and prior the detector's ``find_tape`` was given, searched again in full
(every channel, polarity and scale; :func:`probe`). A candidate is *on the path* when most of
its points lie within half a tape width of the true path (where the detector's features
camera sees it: :func:`triage_curves._seen_path`) over a few tape widths along it:

- ``no ridge``: no ridge component on the path at any scale, even before the per-scale cap
  (the response stage: ridges.py);
- ``ranked out: cap``: one only among the components the per-scale cap
  (``candidates_per_scale``) drops;
- ``ranked out: off view``: the path's ridge lies off the view's valid floor;
- ``ranked out: first look``: the path's ridge is scored but its first (chord) confidence is
  not among the few refined (``refined_candidates``);
- ``ranked out: curve``: refined, but its curve leaves the path (the robust fit follows
  something else, or a chord's line across a bend); ``ranked out: width``: its curve is on
  the path, its width measured at the edges is not the tape's;
- ``ranked out: <rejector>``: refined, then rejected (``off_view``, ``twin``, ``grid``,
  ``thin``, ``wide``);
- ``gated``: refined, not rejected, its confidence under the gate (``min_confidence``); tagged
  ``(outranked)`` when a candidate off the path scores higher;
- ``dropped: <reason>``: the finder's full search finds it above the gate, the detector still
  reports none (its early stop, the near part, the features' reasons).

A miss with a line (within 5x the hit tolerance) is ``near: <what>``:
:func:`triage_curves.classify`'s ``wrong tape`` (its centre points off the true path),
``points``, ``extrapolation [cause]``, ``mount off``, and which feature is off (theta / rho).
Counts per floor type, tape width, mount and path shape (``--by``). ``--list``: every miss.
``--draw``: a PNG per miss, the found points in red, the true path in green, the best
candidate on the path in blue (as far as it goes).
"""
from __future__ import annotations

import argparse
import collections
import math
import pickle
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from bench_detector_floors import score  # noqa: E402
from detector_worker import load_yaml_section, Runner  # noqa: E402
from triage_curves import _seen_path, classify  # noqa: E402
from visionpf_ros.core.vision import detector as detector_module  # noqa: E402
from visionpf_ros.core.vision.tape import finder  # noqa: E402

ON_PATH_SHARE = 0.7         # of a candidate's points within the tolerance of the true path
ON_PATH_WIDTHS = 0.5        # the tolerance: half a tape width (at least the level's pixel)
ON_PATH_MIN_WIDTHS = 3.0    # and the points on it span this many tape widths along it
ON_PATH_MIN_SHARE = 0.3     # or this share of the path in view, whichever is shorter
ON_PATH_WIDTH_RATIO = 2.5   # and its width within this factor of the tape's (it measures it)


@dataclass
class Path_:
    """The true tape in a floor view: its dense centre points [view px], its width [px]."""

    points: np.ndarray
    width_px: float
    step_px: float        # between the points

    def along(self, points: np.ndarray, level: int = 0, width_px: float = math.nan) -> float:
        """
        Return the length [px] of the true path that (N, 2) points lie on (0: they do not).

        A candidate of ``width_px`` (NaN: not known) far from the tape's width is not on it.
        """
        if len(points) == 0 or len(self.points) < 2 or \
                abs(math.log(max(width_px, 1e-6) / self.width_px)) > math.log(ON_PATH_WIDTH_RATIO):
            return 0.0
        tol = max(ON_PATH_WIDTHS * self.width_px, 2.0 ** level, 1.0)
        d = np.linalg.norm(points[:, None, :] - self.points[None, :, :], axis=2)
        nearest, index = d.min(axis=1), d.argmin(axis=1)
        on = nearest <= tol
        if on.mean() < ON_PATH_SHARE:
            return 0.0
        return float(index[on].max() - index[on].min()) * self.step_px

    def needed(self, in_view_px: float) -> float:
        """Return the length [px] along the path a candidate must cover to be on it."""
        return max(min(ON_PATH_MIN_WIDTHS * self.width_px, ON_PATH_MIN_SHARE * in_view_px), 2.0)


def path_in_view(view, path_m: np.ndarray, width_m: float, spacing_px: float = 1.0) -> Path_:
    """Return the true path (floor metres of the view's frame) as a dense path in view pixels."""
    uv = view.to_pixels(path_m)
    uv = uv[np.isfinite(uv).all(axis=1)]
    if len(uv) < 2:
        return Path_(uv, width_m / view.metres_per_px, 1.0)
    seg = np.hypot(*np.diff(uv, axis=0).T)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    dense = np.arange(0.0, s[-1], spacing_px)
    pts = np.column_stack((np.interp(dense, s, uv[:, 0]), np.interp(dense, s, uv[:, 1])))
    h, w = view.valid.shape
    u, v = np.rint(pts[:, 0]).astype(int), np.rint(pts[:, 1]).astype(int)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    ok[ok] = view.valid[v[ok], u[ok]]
    # the path where the view sees it, with a margin of a few pixels beyond (a ridge's end)
    keep = np.convolve(ok.astype(float), np.ones(9), mode='same') > 0
    return Path_(pts[keep], width_m / view.metres_per_px, spacing_px)


class _Recorded(finder._Search):
    """A search that keeps every ridge it scores, and every component before the cap."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.ridges: list = []          # (ridge, channel) into _score (after the merge)
        self.uncapped: list = []        # every component of every level, before the cap

    def _score(self, ridges, channel):
        self.ridges += [(r, channel) for r in ridges]
        return super()._score(ridges, channel)


def probe(view, prior, tuning, path: Path_) -> tuple[str, dict]:
    """
    Return the first stage of the tape finder that loses the true path, and some numbers.

    The view is searched in full (every stage of :func:`finder._stages`, no early stop). The
    class is ``found`` when the path's candidate is the best and above the gate.
    """
    search = _Recorded(np.asarray(view.image), view.valid, tuning,
                       finder._expected_px(prior, view.metres_per_px), finder._reference(view),
                       finder._max_width_px(prior, view.metres_per_px, tuning))
    components = finder.point_components

    def every_component(vs, us, resp, sign, channel, min_px, keep):
        found = components(vs, us, resp, sign, channel, min_px, 10 ** 9)
        search.uncapped += found
        return found[:keep]
    finder.point_components = every_component
    try:
        for channel, levels, signs in finder._stages(search, prior, view.metres_per_px):
            if levels:
                search.run(channel, levels, signs)
        best = search.best()
    finally:
        finder.point_components = components
    in_view = len(path.points) * path.step_px
    need = path.needed(in_view)
    info = dict(in_view_px=in_view, width_px=path.width_px, best_conf=math.nan,
                path_conf=math.nan, path_points=None)
    if best is not None:
        info["best_conf"] = best.confidence
    if len(path.points) < 2:
        return "no path in view", info

    def on(points, level, width_px):
        return path.along(points, level, width_px) >= need
    # a scored candidate's ridge is on the path at its level's width; its curve and its
    # width measured at the edges are the refinement's
    level_widths = search.level_widths()
    scored = [s for s in search.scored if s.points is not None
              and on(s.points, s.level, level_widths[s.level])]
    if scored:
        def rank(s):
            curve = path.along(s.curve.sample(32)[0], s.level, s.width_px) >= need
            return (curve, not s.rejected, s.confidence)
        top = max(scored, key=rank)
        info.update(path_conf=top.confidence, path_points=top.curve.sample(32)[0],
                    path_width_px=top.width_px, path_level=top.level,
                    path_channel=top.channel, path_sign=top.sign)
        if not rank(top)[0]:
            follows = path.along(top.curve.sample(32)[0], top.level, level_widths[top.level])
            return "ranked out: " + ("width" if follows >= need else "curve"), info
        if top.rejected:
            return "ranked out: " + top.rejected, info
        if top.confidence < tuning.accept:
            return "gated" + (" (outranked)" if best is not None and best is not top
                              and best.confidence > top.confidence else ""), info
        if best is not top:
            return "ranked out: outranked", info
        return "found", info
    ridges = [(r, c) for r, c in search.ridges if on(r.points, r.level, r.width_px)]
    if ridges:
        r, _ = max(ridges, key=lambda rc: rc[0].weights.sum())
        info.update(path_points=r.points, path_width_px=r.width_px, path_level=r.level)
        if not on(finder._on_floor(r, view.valid).points, r.level, r.width_px):
            return "ranked out: off view", info
        return "ranked out: first look", info
    pieces = [r for r in search.uncapped if on(r.points, r.level, r.width_px)]
    if pieces:
        r = max(pieces, key=lambda r: r.weights.sum())
        info.update(path_points=r.points, path_width_px=r.width_px, path_level=r.level)
        return "ranked out: cap", info
    return "no ridge", info


class _Capture:
    """Keep the arguments and result of the detector's last ``find_tape`` call."""

    def __init__(self) -> None:
        self.args = None
        self.result = None
        self.original = detector_module.find_tape

    def __call__(self, view, prior, track, tuning=finder.TUNING, forward_hint=0.0):
        self.args = (view, prior, track, tuning, forward_hint)
        self.result = self.original(view, prior, track, tuning, forward_hint)
        return self.result


CAPTURE = _Capture()     # installed by main(): the detector's find_tape in this process


def _detector(runner: Runner, frame):
    _, det = runner._get(frame)
    return det.detector if hasattr(det, "detector") else det


def width_bin(width_m: float) -> str:
    """Return a tape width's bin: 1-2, 2-3, 3-4, 4-5 cm (the realistic set's 1-5 cm)."""
    cm = width_m * 100.0
    lo = int(min(max(math.floor(cm), 1), 4))
    return f"{lo}-{lo + 1} cm"


def keys_of(frame) -> dict:
    """Return a frame's breakdown keys: floor type, tape width, mount, path shape."""
    floor = next((g.split(":", 1)[1] for g in frame.groups if g.startswith("floor:")), "?")
    mount = "tilted" if frame.tilted else "down"
    if "mount:off" in frame.groups:
        mount += " (off)"
    return dict(floor=floor, width=width_bin(frame.truth.width_m), mount=mount,
                path=frame.truth.shape)


def examine(runner: Runner, frame) -> tuple[str, dict]:
    """Return a tape frame's class (``hit``, ``false``, a miss's) and its numbers."""
    kind, row = classify(runner, frame)
    s = score(frame, row["found"], row["rho"], row["theta"])
    det = _detector(runner, frame)
    view, prior, _, tuning, _ = CAPTURE.args
    path = path_in_view(view, _seen_path(frame) / det._plan.gamma,
                        frame.truth.width_m * frame.truth.gamma / det._plan.gamma)
    row["view"], row["path_px"] = view, path.points
    if s["hit"]:
        return "hit", row
    if row["found"] and s["far"]:
        return "false", row
    if row["found"]:
        name = kind.split(":", 1)[1]
        if det.last_tape is not None:
            row.update(deviations(view, path, np.asarray(det.last_tape.points_m)))
        return "near: " + name.replace(" near part missed", "").replace(" (whole: hit)", "") \
            .replace(" (whole: miss)", "").replace(" partial", ""), row
    stage, info = probe(view, prior, tuning, path)
    row.update(info)
    if stage == "found":   # the finder finds it: the detector's run lost it on the way
        reason = CAPTURE.result[2] if CAPTURE.result is not None else row["reason"]
        stage = "dropped: " + (reason if CAPTURE.result and CAPTURE.result[0] is None
                               else row["reason"]).split(" (")[0].split(",")[0][:40]
    return stage, row


def deviations(view, path: Path_, points_m: np.ndarray) -> dict:
    """
    Return how far a found tape's points lie off the true path [tape widths], and where.

    ``dev_near`` / ``dev_mid`` / ``dev_far``: the largest distance over the third of the
    points nearest the view's reference point (the robot), the middle, the farthest third;
    ``covered``: the share of the path in view the points span.
    """
    uv = view.to_pixels(points_m)
    if len(uv) < 3 or len(path.points) < 2:
        return {}
    ref = finder._reference(view)
    if np.linalg.norm(uv[-1] - ref) < np.linalg.norm(uv[0] - ref):
        uv = uv[::-1]
    d = np.linalg.norm(uv[:, None, :] - path.points[None, :, :], axis=2)
    dist, index = d.min(axis=1) / path.width_px, d.argmin(axis=1)
    thirds = np.array_split(dist, 3)
    return dict(dev_near=float(thirds[0].max()), dev_mid=float(thirds[1].max()),
                dev_far=float(thirds[2].max()),
                covered=float(index.max() - index.min()) / max(len(path.points) - 1, 1))


def draw(folder: Path, name: str, row: dict, frame, det) -> None:
    """Write the floor view: found points red, true path green, the path's candidate blue."""
    import cv2

    view = row["view"]
    img = np.asarray(view.image)
    img = np.array(img if img.ndim == 3 else cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    img[~view.valid] //= 2
    paths = [(row["path_px"], (0, 200, 0))]
    if row.get("path_points") is not None:
        paths.append((np.asarray(row["path_points"]), (255, 0, 0)))
    if det.last_tape is not None:
        paths.append((view.to_pixels(np.asarray(det.last_tape.points_m)), (0, 0, 255)))
    for px, colour in paths:
        px = px[np.isfinite(px).all(axis=1)]
        if colour[0] == 255 and len(px) != 32:     # a ridge's points (raster order): dots
            img[np.clip(np.rint(px[:, 1]).astype(int), 0, img.shape[0] - 1),
                np.clip(np.rint(px[:, 0]).astype(int), 0, img.shape[1] - 1)] = colour
        elif len(px) >= 2:
            cv2.polylines(img, [px.round().astype(np.int32)], False, colour, 1, cv2.LINE_AA)
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / f"{name}.png"), img)


def table(rows: list[dict], by: list[str]) -> list[str]:
    """Return the misses' classes counted overall and per breakdown key."""
    misses = [r for r in rows if r["class"] not in ("hit", "false")]
    lines = []
    classes = collections.Counter(r["class"] for r in misses)
    lines.append(f"  {len(rows)} tape frames: hit {sum(r['class'] == 'hit' for r in rows)}, "
                 f"false {sum(r['class'] == 'false' for r in rows)}, misses {len(misses)}")
    for kind, n in classes.most_common():
        lines.append(f"    {n:4d}  {kind}")
    stages = collections.Counter(r["class"].split(" (")[0].split(":")[0] for r in misses)
    lines.append("  by stage: " + ", ".join(f"{k} {n}" for k, n in stages.most_common()))
    for key in by:
        lines.append(f"  per {key} (misses / tape frames: the largest classes):")
        groups = collections.defaultdict(list)
        for r in rows:
            groups[r["keys"][key]].append(r)
        for value in sorted(groups):
            grp = groups[value]
            gm = [r for r in grp if r["class"] not in ("hit", "false")]
            top = collections.Counter(r["class"] for r in gm).most_common(3)
            lines.append(f"    {value:16s} {len(gm):3d} / {len(grp):3d}  "
                         + ", ".join(f"{k} {n}" for k, n in top))
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("caches", nargs="+")
    parser.add_argument("--frames", type=int, default=0)
    parser.add_argument("--list", action="store_true", help="print every miss")
    parser.add_argument("--indices", default="", help="only these frames (comma separated)")
    parser.add_argument("--draw", default="", help="folder for a PNG per miss")
    parser.add_argument("--by", default="floor,width,mount,path",
                        help="breakdown keys (floor, width, mount, path)")
    args = parser.parse_args()
    by = [k for k in args.by.split(",") if k]
    detector_module.find_tape = CAPTURE
    runner = Runner(load_yaml_section(ROOT / "config" / "paper.yaml"), "unknown")
    for cache in args.caches:
        with open(cache, "rb") as f:
            frames = pickle.load(f)
        if args.frames:
            frames = frames[:args.frames]
        if args.indices:
            wanted = {int(i) for i in args.indices.split(",")}
            frames = [f for f in frames if f.index in wanted]
        set_name = Path(cache).name.split("_57")[0].split("_eee")[0]
        rows = []
        for frame in frames:
            if not frame.has_tape or frame.truth is None:   # no tape, or a pixel-line truth
                continue
            kind, row = examine(runner, frame)
            row.update({"class": kind, "keys": keys_of(frame), "index": frame.index})
            if kind not in ("hit", "false"):
                if args.list:
                    print(f"{set_name} {frame.index} {row['keys']} {kind} "
                          f"best={row.get('best_conf', math.nan):.2f} "
                          f"path={row.get('path_conf', math.nan):.2f} "
                          f"w={row.get('path_width_px', math.nan):.1f}px "
                          f"(true {row.get('width_px', math.nan):.1f}) "
                          + (f"dev near/mid/far {row['dev_near']:.2f}/{row['dev_mid']:.2f}/"
                             f"{row['dev_far']:.2f} w, covered {row['covered']:.2f} "
                             if 'dev_near' in row else "")
                          + (f"ang {row['ang']:.2f} off {row['off']:.4g} (true span: "
                             f"{row.get('ideal_ang', math.nan):.2f} "
                             f"{row.get('ideal_off', math.nan):.4g}) " if 'ang' in row else "")
                          + f"{row['reason'][:60]}", flush=True)
                if args.draw:
                    cls = kind.replace(":", "").replace(" ", "_").replace("(", "") \
                        .replace(")", "").replace("[", "").replace("]", "")
                    draw(Path(args.draw), f"{set_name}_{frame.index}_{cls}", row, frame,
                         _detector(runner, frame))
            row.pop("view", None)
            row.pop("path_px", None)
            rows.append(row)
        print(f"{set_name}:")
        print("\n".join(table(rows, by)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
