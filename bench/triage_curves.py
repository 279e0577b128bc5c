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
Classify the misses of this tree's detector on curved tapes (arcs, S-bends) of a cached set.

    .venv/bin/python bench/triage_curves.py CACHE.pickle [--shapes arc,s-bend] [--frames N]
        [--list] [--ceiling] [--coverage]

CACHE is a floors benchmark cache (``--cache`` of bench_detector_floors.py or
bench_detector_node.py). Each frame runs as ``bench/detector_worker.py`` runs it (width and
height unknown; the first, scored pass). A miss is ``none:<reason>`` (no line), else ``off``
split by where it comes from, in this order: ``wrong tape`` (the found centre points lie off
the true path by more than half a tape width), ``mount off`` (a "mount:off" frame: the true
path over the found span as the told mount sees it misses, the same span on the true floor
hits: the mount's error, not the detector's), ``extrapolation`` (the true path over the found
span, fed to the same features, misses too), ``points`` (the true span hits: the found points
are off). The true path is compared where the detector can see it: a tilted frame's where its
told mount puts it (a "mount:off" camera's 0.5-2 deg move a far point by more than a narrow
tape's width), a downward frame's in the image plane, the floor path placed on the truth's
reference point and tangent (the camera's up to 2 deg tilt). Tags:
``near part missed`` (a tilted frame: more than 3 tape widths of visible tape before the found
span; ``whole: hit`` when the true visible path's features hit), ``partial`` (the span covers
less than half of the visible tape); (theta / rho / theta+rho): which tolerance is missed.
``--ceiling``: no image, the features of the true visible path (tilted frames; STATIONS
points), the centre line stage's own misses. ``--list``: every miss with its numbers.
``--coverage``: the reported covariance against the errors, on hits, on the extrapolation
class and on the other misses (``--shapes all``: every tape frame): the share of theta and rho
errors within 2 sigma, of (rho, theta) within the 95 % ellipse, the |z(theta)| histogram, the
median sigma(theta); an honest covariance holds about 95 % on hits and extrapolations.
"""
from __future__ import annotations

import argparse
import collections
import math
import pickle
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from bench_detector_floors import (feature_errors, intrinsics, projection_of,  # noqa: E402
                                   tolerance)
from detector_worker import load_yaml_section, Runner  # noqa: E402
from visionpf_ros.core.geometry.mount import CameraExtrinsics, GroundProjection  # noqa: E402
from visionpf_ros.core.vision.centreline import (_near_window,  # noqa: E402
                                                 centreline_features)


STATIONS = 16   # the finder's stations along a tape (Tuning.stations)


def _features(det, points: np.ndarray, width_m: float):
    """Return the detector's tangent of some centre points (its _features' fits, no re-read)."""
    plan = det._plan
    window = 2.0 * det._mount.window / plan.gamma
    line = centreline_features(points, plan.gamma, width_m, False, math.inf,
                               plan.metres_per_px, False)
    curve = centreline_features(points, plan.gamma, width_m, False, window,
                                plan.metres_per_px, True, 0.0, True) or line
    if curve is not None and curve.kappa == 0.0 and centreline_features(
            points, plan.gamma, width_m, False, math.inf, plan.metres_per_px, True).kappa == 0:
        curve = line
    return curve


def _polynomial(points: np.ndarray, degree: int) -> SimpleNamespace | None:
    """
    Return the (rho, theta) of a polynomial through points, continued to nearest the origin.

    The polynomial is y(x) in the frame of the points' chord; its tangent at its point nearest
    the origin (within ten spans of the points) gives the features.
    """
    if len(points) <= degree + 1:
        return None
    chord = points[-1] - points[0]
    length = math.hypot(*chord)
    if length <= 0.0:
        return None
    t = chord / length
    n = np.array([-t[1], t[0]])
    x, y = (points - points[0]) @ t, (points - points[0]) @ n
    poly = np.polynomial.Polynomial.fit(x, y, degree)
    xs = np.linspace(-10.0 * length, 11.0 * length, 20001)
    curve = points[0] + np.outer(xs, t) + np.outer(poly(xs), n)
    i = int(np.argmin(np.hypot(*curve.T)))
    tangent = t + poly.deriv()(xs[i]) * n
    theta = math.atan2(tangent[1], tangent[0])
    return SimpleNamespace(rho=-math.sin(theta) * curve[i, 0] + math.cos(theta) * curve[i, 1],
                           theta=theta)


def _extrapolations(det, points: np.ndarray, width_m: float) -> dict:
    """
    Return the features of some centre points by several extrapolations to the reference point.

    "window": the detector's (its curve window, the near part's circle when one circle
    misfits); "near circle": always the near part's circle; "one circle": a circle through all
    the points; "line": a straight line; "quadratic", "cubic": a polynomial in the chord's frame.
    """
    plan = det._plan
    gamma, mpp = plan.gamma, plan.metres_per_px
    near = _near_window(points, width_m)
    found = {"window": _features(det, points, width_m),
             "near circle": (centreline_features(points, gamma, width_m, False, near, mpp, True)
                             if math.isfinite(near) else None),
             "one circle": centreline_features(points, gamma, width_m, False, math.inf, mpp,
                                               True),
             "line": centreline_features(points, gamma, width_m, False, math.inf, mpp, False),
             "quadratic": _polynomial(points, 2), "cubic": _polynomial(points, 3)}
    return {k: v for k, v in found.items() if v is not None}


def extrapolation_cause(det, span: np.ndarray, whole: np.ndarray | None, width_m: float,
                        frame) -> str:
    """
    Return why the true path's span, fed to the features, misses the truth.

    ``method: NAME``: another extrapolation of the same points hits (the centre line stage's
    own error, NAME the first that hits); ``span``: none does, but one of the whole visible
    true path does (the found span is too short); ``inherent``: none of the visible tape does
    (the view does not show enough of it).
    """
    for name, features in _extrapolations(det, span, width_m).items():
        if name != "window" and _hits(features, frame):
            return "method: " + name
    if whole is not None and len(whole) >= 3 and any(
            _hits(f, frame) for f in _extrapolations(det, whole, width_m).values()):
        return "span"
    return "inherent"


def _mount_off(frame) -> bool:
    """Return whether a tilted frame's true camera is not where its told mount says."""
    return frame.tilted and "mount:off" in frame.groups


def _true_projection(frame) -> GroundProjection:
    """Return a tilted frame's true camera's ground projection (its told mount when not off)."""
    if not _mount_off(frame):
        return projection_of(frame)
    pitch = math.pi / 2 - math.radians(frame.info["tilt_deg"])
    return GroundProjection(CameraExtrinsics(frame.mount["camera_d"], 0.0, frame.camera_height,
                                             0.0, pitch, 0.0), intrinsics(frame))


def as_told(frame, floor_m: np.ndarray) -> np.ndarray:
    """
    Return true floor points where the told mount sees them (a tilted frame; else as they are).

    A "mount:off" frame's camera is 0.5-1.5 cm and 0.5-2 deg off the told mount: the detector
    can only find the tape where the told mount puts its pixels, about 10 % further or nearer
    at 0.5 m, which is more than a tape width off the true path on a narrow tape.
    """
    if not _mount_off(frame):
        return floor_m
    n, _ = _true_projection(frame).ground_to_normalized_points(floor_m)
    seen, hits = projection_of(frame).normalized_to_ground_points(n)
    return np.where(hits[:, None], seen, np.nan)


def _seen_path(frame) -> np.ndarray:
    """
    Return the true path in image-plane units where the detector's features camera sees it.

    Tilted: where the told mount puts it (:func:`as_told`). Downward: the floor path turned and
    moved onto the truth's reference point and tangent; the floor metres leave out the camera's
    up to 2 deg tilt, which moves the image by more than a tape width at 1 m.
    """
    truth = frame.truth
    path = truth.path_m * truth.gamma
    if frame.tilted:
        return as_told(frame, truth.path_m) * truth.gamma
    ref = np.asarray(truth.reference_m) * truth.gamma
    i = int(np.argmin(np.hypot(*(path - ref).T)))
    tangent = path[min(i + 1, len(path) - 1)] - path[max(i - 1, 0)]
    turn = truth.theta - math.atan2(tangent[1], tangent[0])
    c, s = math.cos(turn), math.sin(turn)
    foot = truth.rho * np.array([-math.sin(truth.theta), math.cos(truth.theta)])
    return (path - ref) @ np.array([[c, s], [-s, c]]) + foot


def _visible(frame) -> np.ndarray | None:
    """Return the indices of a tilted frame's true path samples in its image."""
    if not frame.tilted:
        return None
    n, front = _true_projection(frame).ground_to_normalized_points(frame.truth.path_m)
    k = frame.k
    u, v = k[0] * n[:, 0] + k[2], k[4] * n[:, 1] + k[5]
    with np.errstate(invalid="ignore"):
        return np.nonzero(front & (u >= 0) & (u < frame.width) & (v >= 0)
                          & (v < frame.height))[0]


def cold(runner: Runner, frame) -> dict:
    """Run a frame as the worker does; leave the detector as the first, scored pass left it."""
    row = runner.run(frame)
    kind, det = runner._get(frame)
    intr = runner.intrinsics_type.from_camera_info(frame.width, frame.height, frame.k, frame.d)
    det.reset()
    data = frame.image.tobytes()
    if kind == "pipeline":
        image, order = det.decode(data, frame.width, frame.height, frame.step, frame.encoding)
        det.line(image, intr, 0.0, order or "rgb")
    else:
        det.process_image(data, frame.width, frame.height, frame.step, frame.encoding, intr,
                          stamp=0.0)
    return row


def classify(runner: Runner, frame) -> tuple[str, dict]:
    """Return a frame's class and some numbers."""
    row = cold(runner, frame)
    deg, dist = tolerance(frame)
    if not row["found"]:
        reason = row["reason"].split("(")[0].strip() + (
            " (" + row["reason"].split("(")[1].split()[0] if "(" in row["reason"] else "")
        return "none:" + reason, row
    ang, off = feature_errors(row["rho"], row["theta"], frame)
    row.update(ang=ang, off=off)
    if ang <= deg and off <= dist:
        return "hit", row
    _, det = runner._get(frame)
    det = det.detector if hasattr(det, "detector") else det
    tape = det.last_tape
    truth = frame.truth
    g_det, g_true = det._plan.gamma, truth.gamma
    found = np.asarray(tape.points_m) * g_det               # image-plane units
    path = _seen_path(frame)                                   # where the detector can see it
    width = truth.width_m * g_true
    d = np.linalg.norm(found[:, None, :] - path[None, :, :], axis=2)
    d[np.isnan(d)] = np.inf
    nearest = d.argmin(axis=1)
    row.update(dist_w=float(np.median(d.min(axis=1)) / width),
               theta_bad=ang > deg, rho_bad=off > dist)
    what = ("theta+rho" if ang > deg and off > dist else "theta" if ang > deg else "rho")
    if row["dist_w"] > 0.5:
        return f"off:wrong tape ({what})", row
    lo, hi = sorted((int(nearest[0]), int(nearest[-1])))
    span = path[lo:hi + 1]
    step = float(np.median(np.hypot(*np.diff(truth.path_m, axis=0).T)))
    covered = (hi - lo) * step / max(truth.visible_length_m, 1e-9)
    row["covered"] = covered
    tag = ""
    visible = _visible(frame)
    if visible is not None and len(visible):
        # the visible tape before the found span's near end [tape widths]
        row["near_missed_w"] = (lo - int(visible.min())) * step / truth.width_m
        if row["near_missed_w"] > 3.0:
            tag = " near part missed"
            whole = path[int(visible.min()):int(visible.max()) + 1] / g_det
            whole = whole[np.isfinite(whole).all(axis=1)]
            ideal = _features(det, whole, tape.width_m)
            if ideal is not None:
                ia, io = feature_errors(ideal.rho, ideal.theta, frame)
                row.update(whole_ang=ia, whole_off=io)
                tag += " (whole: hit)" if ia <= deg and io <= dist else " (whole: miss)"
    if not tag and covered < 0.5:
        tag = " partial"
    if len(span) >= 3:
        sign = 1 if nearest[-1] >= nearest[0] else -1
        pts = span[::sign][np.isfinite(span[::sign]).all(axis=1)] / g_det
        ideal = _features(det, pts, tape.width_m)
        if ideal is not None:
            ia, io = feature_errors(ideal.rho, ideal.theta, frame)
            row.update(ideal_ang=ia, ideal_off=io)
            if ia > deg or io > dist:
                true_span = truth.path_m[lo:hi + 1][::sign] * g_true / g_det
                exact = _features(det, true_span, tape.width_m)
                if _mount_off(frame) and exact is not None and _hits(exact, frame):
                    return f"off:mount off{tag} ({what})", row
                whole = None
                if visible is not None and len(visible):
                    whole = path[int(visible.min()):int(visible.max()) + 1][::sign] / g_det
                    whole = whole[np.isfinite(whole).all(axis=1)]
                cause = extrapolation_cause(det, pts, whole, tape.width_m, frame)
                return f"off:extrapolation [{cause}]{tag} ({what})", row
    return f"off:points{tag} ({what})", row


def _hits(features, frame) -> bool:
    """Return whether some features are within the frame's hit tolerance."""
    deg, dist = tolerance(frame)
    ang, off = feature_errors(features.rho, features.theta, frame)
    return ang <= deg and off <= dist


def ceiling(runner: Runner, frame) -> tuple[str, dict]:
    """Return whether the features of the true visible path (STATIONS points) hit."""
    kind, det = runner._get(frame)
    det = det.detector if kind == "pipeline" else det
    if det._plan is None:
        det.prepare(runner.intrinsics_type.from_camera_info(frame.width, frame.height,
                                                            frame.k, frame.d))
    truth = frame.truth
    if frame.tilted:
        visible = _visible(frame)
        scale = 1.0
    else:   # the physical camera: image-plane points of the floor, the plan's metres
        k = frame.k
        im = truth.path_m * truth.gamma
        u, v = -im[:, 1] * k[0] + k[2], -im[:, 0] * k[4] + k[5]
        visible = np.nonzero((u >= 0) & (u < frame.width) & (v >= 0) & (v < frame.height))[0]
        scale = truth.gamma / det._plan.gamma
    if len(visible) < 4:
        return "ceiling:not visible", {}
    step = float(np.median(np.hypot(*np.diff(truth.path_m, axis=0).T)))
    first = int(visible.min())
    run = truth.path_m[first:first + int(truth.visible_length_m / step) + 1] * scale
    pts = run[np.linspace(0, len(run) - 1, STATIONS).round().astype(int)]
    deg, dist = tolerance(frame)
    f = _features(det, pts, truth.width_m * scale)
    if f is None:
        return "ceiling:none", {}
    ang, off = feature_errors(f.rho, f.theta, frame)
    row = dict(ang=ang, off=off, reason="")
    return ("hit" if ang <= deg and off <= dist else "ceiling:miss"), row


Z_BINS = (0.0, 1.0, 2.0, 3.0, 5.0, 10.0, math.inf)   # |z| histogram's bin edges
CHI2_2DOF_95 = 5.991   # the 95 % ellipse of a 2-d Gaussian: squared Mahalanobis distance


def signed_errors(rho: float, theta: float, frame) -> tuple[float, float]:
    """Return the (rho, theta) errors, image-plane units and rad, signed as the covariance's."""
    truth = frame.truth
    e_theta = math.remainder(theta - truth.theta, 2.0 * math.pi)
    n_true = np.array([-math.sin(truth.theta), math.cos(truth.theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    denom = float(n @ n_true)
    e_rho = (rho - truth.rho * denom) / denom if abs(denom) > 1e-9 else math.inf
    return e_rho, e_theta


def coverage(runner: Runner, frame) -> tuple[str, dict]:
    """
    Return a found line's class and its errors' z-scores under its covariance.

    The class: ``hit``, ``extrapolation`` (:func:`classify`'s: the true span misses too, so the
    covariance should say so), ``miss`` (the found points are off: wrong tape, points, mount).
    """
    kind, row = classify(runner, frame)
    if not row["found"]:
        return "none", row
    _, det = runner._get(frame)
    det = det.detector if hasattr(det, "detector") else det
    curve = det.last_curve
    if curve is None or curve.covariance is None:
        return "none", row
    deg, dist = tolerance(frame)
    ang, off = feature_errors(curve.rho, curve.theta, frame)
    e_rho, e_theta = signed_errors(curve.rho, curve.theta, frame)
    cov = np.asarray(curve.covariance, float)[:2, :2]
    sig_rho, sig_theta = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    err = np.array([e_rho, e_theta])
    d2 = float(err @ np.linalg.pinv(cov) @ err) if np.all(np.isfinite(err)) else math.inf
    row.update(z_rho=abs(e_rho) / sig_rho, z_theta=abs(e_theta) / sig_theta, d2=d2,
               sigma_theta_deg=math.degrees(sig_theta), ang=ang, off=off)
    if ang <= deg and off <= dist:
        return "hit", row
    return ("extrapolation" if "extrapolation" in kind else "miss"), row


def coverage_lines(rows: dict) -> list[str]:
    """Return the coverage table: per group and class, 2-sigma shares and the |z| histogram."""
    bins = " ".join(f"<{b:g}" for b in Z_BINS[1:-1]) + " more"
    out = [f"coverage: share within 2 sigma (theta, rho), within the 95 % ellipse; "
           f"|z(theta)| histogram ({bins}); median sigma(theta) [deg]"]
    for key in sorted(rows):
        r = rows[key]
        z_t = np.array([x["z_theta"] for x in r])
        z_r = np.array([x["z_rho"] for x in r])
        d2 = np.array([x["d2"] for x in r])
        hist = np.histogram(np.minimum(z_t, 1e300), bins=Z_BINS)[0]
        sig = np.median([x["sigma_theta_deg"] for x in r])
        out.append(f"  {key:28s} n {len(r):4d}  theta {np.mean(z_t <= 2):5.1%}"
                   f"  rho {np.mean(z_r <= 2):5.1%}  ellipse {np.mean(d2 <= CHI2_2DOF_95):5.1%}"
                   f"  |z| {' '.join(f'{h:3d}' for h in hist)}  sigma {sig:6.3g}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("cache")
    parser.add_argument("--shapes", default="arc,s-bend")
    parser.add_argument("--frames", type=int, default=0)
    parser.add_argument("--list", action="store_true", help="print every miss")
    parser.add_argument("--ceiling", action="store_true",
                        help="the features of the true visible path (no image): the "
                             "centreline stage's own misses")
    parser.add_argument("--coverage", action="store_true",
                        help="the covariance against the errors (hits, misses)")
    args = parser.parse_args()
    with open(args.cache, "rb") as f:
        frames = pickle.load(f)
    if args.frames:
        frames = frames[:args.frames]
    shapes = args.shapes.split(",")
    runner = Runner(load_yaml_section(ROOT / "config" / "paper.yaml"), "unknown")
    counts: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    zs: dict[str, list] = collections.defaultdict(list)
    for frame in frames:
        if not frame.has_tape or frame.truth is None or (
                "all" not in shapes and frame.truth.shape not in shapes):
            continue
        if args.coverage:
            kind, row = coverage(runner, frame)
            if kind != "none":
                mode = "tilted" if frame.tilted else "down"
                for key in (f"{mode}/{kind}", f"{frame.truth.shape}/{mode}/{kind}",
                            f"all/{kind}"):
                    zs[key].append(row)
                if args.list and kind != "hit":
                    print(frame.index, frame.truth.shape, mode, kind, {
                        k: round(float(row[k]), 3) for k in (
                            "ang", "off", "z_theta", "z_rho", "sigma_theta_deg")})
            continue
        kind, row = ceiling(runner, frame) if args.ceiling else classify(runner, frame)
        key = f"{frame.truth.shape}/{'tilted' if frame.tilted else 'down'}"
        counts[key][kind] += 1
        counts["all"][kind] += 1
        if args.list and kind != "hit":
            extra = {k: round(v, 3) for k, v in row.items() if k in (
                "ang", "off", "dist_w", "covered", "ideal_ang", "ideal_off", "near_missed_w",
                "whole_ang")}
            print(frame.index, key, kind, extra, row["reason"][:60])
    if args.coverage:
        print("\n".join(coverage_lines(zs)))
    for key in sorted(counts):
        total = sum(counts[key].values())
        print(f"{key}: {total} frames, hit {counts[key]['hit']}")
        classes = collections.Counter()   # the class without its tags
        causes = collections.Counter()    # the extrapolation class's causes
        for kind, n in counts[key].items():
            name = kind.split(":", 1)[-1].split(" (")[0] if kind.startswith("off") else kind
            if " [" in name:
                name, cause = name.split(" [", 1)
                causes[cause.split("]")[0]] += n
            classes[name.replace(" near part missed", "").replace(" partial", "")
                    .split(":")[0]] += n
        print("    classes: " + ", ".join(f"{c} {n}" for c, n in classes.most_common()))
        if causes:
            print("    extrapolation: " + ", ".join(f"{c} {n}" for c, n in causes.most_common()))
        for kind, n in counts[key].most_common():
            if kind != "hit":
                print(f"    {n:4d}  {kind}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
