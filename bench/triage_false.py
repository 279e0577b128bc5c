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
Classify the false lines of this tree's detector on cached floor sets, and what would reject them.

    .venv/bin/python bench/triage_false.py CACHE.pickle [CACHE.pickle ...] [--frames N]
        [--list] [--stages] [--draw FOLDER] [--save ROWS.pickle] [--what-if-max-width M]
        [--tuning FIELD=VALUE ...]

CACHE is a floors benchmark cache (``--cache`` of bench_detector_floors.py or
bench_detector_node.py). Each frame runs as ``bench/detector_worker.py`` runs it (width and
height unknown; the first, scored pass). A false line is a line on a no-tape frame or one beyond
5x the hit tolerance on a tape frame (the bench's ``far``). Classes:

- ``no tape: <what>``: the frame has no tape; ``<what>`` is what the scene draws that can look
  like a tape: ``box edge`` (occlusion), ``shadow``, ``highlight`` (specular), ``distractor``
  (a tape-like strip), else the floor's own structure (``grout`` on tiles, ``seam`` on wood,
  ``texture (floor)``);
- ``far: wrong tape``: the found centre points lie off the true path (median more than half a
  tape width), ``far: extrapolated``: they lie on the tape but its features are far off (a
  curve continued wrong, :mod:`triage_curves`' ``extrapolation`` / ``points`` / ``mount off``).

``--stages``: each far line on a tape frame is also given the stage that errs (the table per
mount), measured with :mod:`triage_misses`' tools on the floor view the detector's
``find_tape`` got:

- ``choice: wrong tape (<where the true tape is>)``: the found points lie off the true path;
  the true path's own candidate, searched again in full (:func:`triage_misses.probe`), is
  ``outranked`` (refined, above the gate, a wrong one scores higher: the ranking),
  ``found`` (the full search picks it: the early stop took the wrong one), ``gated``,
  ``ranked out: ...`` or ``no ridge`` (the candidates);
- ``choice: near part missed``: the points lie on the tape but start more than 3 tape widths
  beyond its visible near end (a tilted view) and span less than 80 % of the tape in the
  floor view; ``(whole: hit)`` when the whole visible tape's features hit; ``view: near part
  out of the floor view`` when they span the floor view's tape (the view leaves it out);
- ``points: end off`` / ``points: bow``: on the tape (median within half a width) but its
  nearest or farthest third strays beyond half a width (an end onto an occluder or a strip)
  or its middle does (the curve model's bow); ``points: close`` when every third is within
  half a width (a tilt of a few pixels that the extrapolation amplifies);
- ``centreline: method <name>``: the true span fed to the features misses, another
  extrapolation of it hits (centreline.py); ``centreline: span``: none does, the whole
  visible tape does (the span is short); ``view: inherent``: no extrapolation of the visible
  tape hits;
- ``camera: mount off``: the true span as the told mount sees it misses, on the true floor
  it hits (the virtual camera's mount, not the detector).

Then, per evidence feature, the values of the false lines against those of the hits: the
threshold at the hits' 2nd (98th) percentile and how many false lines and hits it removes (a
threshold's measured potential, not a tuned rule); the same for the reported theta's standard
deviation (the centreline's covariance) per mount, and for the confidence. ``--list``: every
false line with its confidence and features. ``--draw``: a PNG per false line, the found
points in red, the true path in green. ``--what-if-max-width M``: the same with candidates
wider than M metres rejected on tilted views (their scale is known from the told mount), to
measure that rule. ``--tuning FIELD=VALUE``: the detector's tape finder with a ``Tuning``
field changed (a flag off, to measure a rule per frame: ``anchor_correction_ends=0``).
"""
from __future__ import annotations

import argparse
import collections
import math
import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from bench_detector_floors import projection_of, score  # noqa: E402
from detector_worker import load_yaml_section, Runner  # noqa: E402
from triage_curves import _seen_path, classify  # noqa: E402
import triage_misses  # noqa: E402
from visionpf_ros.core.vision.tape.evidence import FEATURES  # noqa: E402

# the scene's nuisances (sim_node.floors.NUISANCES) that draw something tape-like
LOOKALIKES = (("occlusion", "box edge"), ("shadow", "shadow"), ("specular", "highlight"),
              ("distractor", "distractor"))
FLOOR_STRUCTURE = {"tiles": "grout", "wood": "seam"}   # a floor's own tape-like lines
COVERED_VIEW = 0.8   # a found tape spanning this share of the floor view's path covers the view


def lookalike(frame) -> str:
    """Return what a no-tape frame draws that can look like a tape (its groups' nuisances)."""
    groups = set(frame.groups)
    found = [name for nuisance, name in LOOKALIKES if nuisance in groups]
    if found:
        return " + ".join(sorted(set(found)))
    floor = next((g.split(":", 1)[1] for g in frame.groups if g.startswith("floor:")), "")
    return FLOOR_STRUCTURE.get(floor, f"texture ({floor})")


def _tape(runner: Runner, frame):
    """Return the tape the detector's scored pass found (:func:`triage_curves.cold` ran it)."""
    _, det = runner._get(frame)
    det = det.detector if hasattr(det, "detector") else det
    return det, det.last_tape


def _pixels(frame, det, points_m: np.ndarray) -> np.ndarray:
    """Return a tape's centre points in the frame's (undistorted) pixels, for drawing."""
    k = frame.k
    if frame.tilted:
        scale = det._plan.gamma / (frame.truth.gamma if frame.truth is not None else 1.0)
        n, front = projection_of(frame).ground_to_normalized_points(points_m * scale)
        n = np.where(front[:, None], n, np.nan)
        return np.column_stack((k[0] * n[:, 0] + k[2], k[4] * n[:, 1] + k[5]))
    im = points_m * det._plan.gamma
    return np.column_stack((-im[:, 1] * k[0] + k[2], -im[:, 0] * k[4] + k[5]))


def draw(folder: Path, name: str, frame, det, tape) -> None:
    """Write a frame with the found points (red) and, on a tape frame, the true path (green)."""
    import cv2

    img = frame.image if frame.image.ndim == 3 else cv2.cvtColor(frame.image, cv2.COLOR_GRAY2BGR)
    img = np.ascontiguousarray(img.copy())
    paths = [(_pixels(frame, det, np.asarray(tape.points_m)), (0, 0, 255))]
    if frame.truth is not None:
        seen = _seen_path(frame) / det._plan.gamma
        paths.append((_pixels(frame, det, seen), (0, 200, 0)))
    for px, colour in paths:
        px = px[np.isfinite(px).all(axis=1)]
        if len(px) >= 2:
            cv2.polylines(img, [px.round().astype(np.int32)], False, colour, 1, cv2.LINE_AA)
    folder.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(folder / f"{name}.png"), img)


def examine(runner: Runner, frame) -> tuple[str, dict]:
    """Return a frame's class (``hit``, ``miss``, ``none`` or a false line's) and its row."""
    kind, row = classify(runner, frame) if frame.has_tape and frame.truth is not None \
        else (None, None)
    if row is None:     # no tape, or the straight set's pixel truth
        from triage_curves import cold
        row = cold(runner, frame)
    s = score(frame, row["found"], row["rho"], row["theta"])
    row.update(hit=s["hit"], far=s["far"])
    if not row["found"]:
        return "none", row
    if not frame.has_tape:
        return "no tape: " + lookalike(frame), row
    if s["hit"]:
        return "hit", row
    if not s["far"]:
        return "miss", row
    if kind is None:    # the straight set: a pixel-line truth, no path to compare with
        return "far: straight set (" + lookalike(frame) + ")", row
    if "wrong tape" in kind:
        return "far: wrong tape (" + lookalike(frame) + ")", row
    return "far: extrapolated (" + kind.split(":", 1)[1].split(" (")[0] + ")", row


def stage_of(runner: Runner, frame, kind: str, row: dict) -> str:
    """Return the stage a far line on a tape frame errs in (``--stages``), and add numbers."""
    det = _detector_of(runner, frame)
    view, prior, _, tuning, _ = triage_misses.CAPTURE.args
    path = triage_misses.path_in_view(view, _seen_path(frame) / det._plan.gamma,
                                      frame.truth.width_m * frame.truth.gamma
                                      / det._plan.gamma)
    if det.last_tape is not None:
        row.update(triage_misses.deviations(view, path, np.asarray(det.last_tape.points_m)))
    if "wrong tape" in kind:
        found, info = triage_misses.probe(view, prior, tuning, path)
        row.update(path_conf=info["path_conf"], best_conf=info["best_conf"])
        if found == "ranked out: outranked":
            found = "outranked"
        return f"choice: wrong tape ({found})"
    if "near part missed" in kind:
        whole = " (whole: hit)" if "whole: hit" in kind else ""
        if row.get("covered", 0.0) >= COVERED_VIEW:
            return "view: near part out of the floor view" + whole
        return "choice: near part missed" + whole
    if "mount off" in kind:
        return "camera: mount off"
    if "points" in kind:
        if "dev_near" not in row:
            return "points: ?"
        ends, mid = max(row["dev_near"], row["dev_far"]), row["dev_mid"]
        if max(ends, mid) <= 0.5:
            return "points: close"
        return "points: end off" if ends >= mid else "points: bow"
    cause = kind.split("[", 1)[1].split("]")[0] if "[" in kind else "?"
    if cause == "inherent":
        return "view: inherent"
    return "centreline: " + cause


def _detector_of(runner: Runner, frame):
    _, det = runner._get(frame)
    return det.detector if hasattr(det, "detector") else det


def set_tuning(changes: list[str]) -> None:
    """Give the detector's tape finder ``Tuning`` fields changed (``FIELD=VALUE`` each)."""
    import dataclasses

    from visionpf_ros.core.vision import detector

    fields = {f.name: f for f in dataclasses.fields(detector.TUNING)}
    values = {}
    for change in changes:
        name, _, text = change.partition("=")
        if name not in fields:
            raise SystemExit(f"--tuning: no Tuning field {name!r}")
        kind = type(getattr(detector.TUNING, name))
        values[name] = bool(int(text)) if kind is bool else kind(text)
    detector.TUNING = dataclasses.replace(detector.TUNING, **values)


def what_if_max_width(metres: float) -> None:
    """
    Reject, on a tilted (metric) view, a candidate wider than ``metres`` (a measurement).

    Patches the finder's floor structure rejector in this process: a what-if of a physical
    width limit where the view's scale is known (a told mount), not a shipped rule.
    """
    from visionpf_ros.core.vision.tape import finder

    state = {"metres_per_px": 0.0, "on": False}
    find_tape, structure, examined = finder.find_tape, finder.floor_structure, examine

    def find(view, *args, **kwargs):
        state["metres_per_px"] = view.metres_per_px
        return find_tape(view, *args, **kwargs)

    def wide_too(directions, centres, widths, *args, **kwargs):
        names = structure(directions, centres, widths, *args, **kwargs)
        if state["on"]:
            names[(names == '') & (np.asarray(widths) * state["metres_per_px"] > metres)] = \
                'wide'
        return names

    def examine_metric(runner, frame):
        state["on"] = frame.tilted
        return examined(runner, frame)

    finder.floor_structure = wide_too
    for module in list(sys.modules.values()):
        if getattr(module, "find_tape", None) is find_tape:
            module.find_tape = find
    globals()["examine"] = examine_metric


def stage_table(rows: list[dict]) -> list[str]:
    """Return the far lines' stages counted per mount (``--stages``)."""
    staged = [r for r in rows if "stage" in r]
    lines = ["  far lines by stage (down / tilted / all):"]
    for stage, n in collections.Counter(r["stage"] for r in staged).most_common():
        per = [sum(r["stage"] == stage and r["mode"] == m for r in staged)
               for m in ("down", "tilted")]
        lines.append(f"    {per[0]:3d} {per[1]:3d} {n:3d}  {stage}")
    return lines


def potential(rows: list[dict]) -> list[str]:
    """Per feature: false lines and hits a threshold at the hits' 2nd / 98th percentile removes."""
    hits = np.array([r["features"] for r in rows if r["class"] == "hit"
                     and len(r["features"]) == len(FEATURES)])
    false = np.array([r["features"] for r in rows if r["false"]
                      and len(r["features"]) == len(FEATURES)])
    if not len(hits) or not len(false):
        return []
    lines = [f"feature thresholds at the hits' 2 / 98 % ({len(hits)} hits, {len(false)} false):",
             f"  {'feature':18s} {'hits p2..p98':>20s} {'false median':>12s}"
             f" {'false < p2':>10s} {'false > p98':>11s}"]
    for j, name in enumerate(FEATURES):
        h, f = hits[:, j], false[:, j]
        h = h[np.isfinite(h)]
        if not len(h):
            continue
        lo, hi = np.percentile(h, 2), np.percentile(h, 98)
        lines.append(f"  {name:18s} {lo:9.3g}..{hi:<9.3g} {np.nanmedian(f):12.3g}"
                     f" {int((f < lo).sum()):10d} {int((f > hi).sum()):11d}")
    for mode, limits in (("down", (0.5, 1.0, 1.5)), ("tilted", (10.0, 30.0, 45.0))):
        sigma = {c: np.array([r["sigma_theta_deg"] for r in rows if r["mode"] == mode
                              and "sigma_theta_deg" in r and c(r)])
                 for c in (lambda r: r["class"] == "hit", lambda r: r["false"])}
        hit_s, false_s = sigma.values()
        for limit in limits:
            lines.append(f"  {mode} sigma(theta) > {limit:g} deg: removes "
                         f"{int((false_s > limit).sum())} of {len(false_s)} false, "
                         f"{int((hit_s > limit).sum())} of {len(hit_s)} hits")
    conf_h = np.array([r["confidence"] for r in rows if r["class"] == "hit"])
    conf_f = np.array([r["confidence"] for r in rows if r["false"]])
    for q in (0.3, 0.4, 0.5, 0.6):
        lines.append(f"  confidence < {q}: removes {int((conf_f < q).sum())} of {len(conf_f)}"
                     f" false, {int((conf_h < q).sum())} of {len(conf_h)} hits")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("caches", nargs="+")
    parser.add_argument("--frames", type=int, default=0)
    parser.add_argument("--list", action="store_true", help="print every false line")
    parser.add_argument("--stages", action="store_true",
                        help="the stage each far line on a tape frame errs in")
    parser.add_argument("--draw", default="", help="folder for a PNG per false line")
    parser.add_argument("--save", default="", help="pickle of every frame's row, to study")
    parser.add_argument("--what-if-max-width", type=float, default=0.0, metavar="M",
                        help="reject candidates wider than M metres on tilted views")
    parser.add_argument("--tuning", nargs="*", default=[], metavar="FIELD=VALUE",
                        help="change Tuning fields of the detector's tape finder")
    args = parser.parse_args()
    if args.tuning:
        set_tuning(args.tuning)
    if args.what_if_max_width > 0:
        what_if_max_width(args.what_if_max_width)
    if args.stages:
        triage_misses.detector_module.find_tape = triage_misses.CAPTURE
    runner = Runner(load_yaml_section(ROOT / "config" / "paper.yaml"), "unknown")
    every: list[dict] = []
    for cache in args.caches:
        with open(cache, "rb") as f:
            frames = pickle.load(f)
        if args.frames:
            frames = frames[:args.frames]
        set_name = Path(cache).name.split("_57")[0].split("_eee")[0]
        counts: collections.Counter = collections.Counter()
        rows = []
        for frame in frames:
            kind, row = examine(runner, frame)
            mode = "tilted" if frame.tilted else "down"
            row.update({"class": kind, "false": kind.startswith(("no tape", "far")),
                        "mode": mode, "set": set_name})
            counts[kind] += 1
            rows.append(row)
            if args.stages and kind.startswith("far") and frame.truth is not None:
                row["stage"] = stage_of(runner, frame, kind, row)
            det, tape = _tape(runner, frame)
            if row["found"] and tape is not None:
                pts = np.asarray(tape.points_m)
                row.update(width_mm=1e3 * tape.width_m, polarity=tape.polarity,
                           length_mm=1e3 * float(np.hypot(*np.diff(pts, axis=0).T).sum()),
                           groups=frame.groups, index=frame.index)
                curve = getattr(det, "last_curve", None)
                if getattr(curve, "covariance", None) is not None:
                    row["sigma_theta_deg"] = math.degrees(
                        math.sqrt(max(float(curve.covariance[1, 1]), 0.0)))
                if args.draw and row["false"]:
                    draw(Path(args.draw), f"{set_name}_{frame.index}", frame, det, tape)
            if not row["false"]:
                continue
            if args.list:
                feats = " ".join(f"{n}={v:.3g}" for n, v in zip(FEATURES, row["features"]))
                print(f"{set_name} {frame.index} {mode} {kind} conf={row['confidence']:.2f} "
                      f"w={row.get('width_mm', math.nan):.1f}mm "
                      f"L={row.get('length_mm', math.nan):.0f}mm {row.get('polarity', '')} "
                      f"groups={'|'.join(g for g in frame.groups if g != 'all')} {feats}"
                      + (f" stage={row['stage']}" if "stage" in row else "")
                      + "".join(f" {k}={row[k]:.2f}" for k in
                                ("dist_w", "dev_near", "dev_mid", "dev_far", "covered",
                                 "near_missed_w", "ang", "off", "ideal_ang", "path_conf",
                                 "best_conf") if isinstance(row.get(k), float)))
        false = [r for r in rows if r["false"]]
        print(f"{set_name}: {len(rows)} frames, hit {counts['hit']}, false {len(false)}")
        for kind, n in counts.most_common():
            if kind.startswith(("no tape", "far")):
                print(f"    {n:4d}  {kind}")
        if args.stages:
            print("\n".join(stage_table(rows)))
        every += rows
    print("\n".join(potential(every)))
    if args.save:
        keep = ("set", "index", "mode", "class", "false", "found", "confidence", "features",
                "width_mm", "length_mm", "polarity", "groups", "sigma_theta_deg", "stage",
                "dev_near", "dev_mid", "dev_far", "ang", "off", "ideal_ang")
        with open(args.save, "wb") as f:
            pickle.dump([{k: r.get(k) for k in keep} for r in every], f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
