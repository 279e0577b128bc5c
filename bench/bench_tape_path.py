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
The camera's bend preview (/tape_path) in the regulated speed, on the worlds (issue 30).

The core closed loop (``sim_node/closed_loop.py``: simulator, the floor pipeline, the
supervisor) on config/worlds/scurve.yaml and tight_loop.yaml over their track.yaml with
``line_detector.detector_pipeline: floor``; "preview off" is the same run with the tape path
not handed to the supervisor (what the controller did before it subscribed /tape_path).

    .venv/bin/python bench/bench_tape_path.py [--cases scurve:0.3 tight_loop:1.0 ...]
        [--floor-contrast 6]

``--ideal``: instead, bench_controller.py's core supervisor and reference plant with
ground-truth features (no camera), the preview taken three ways: off, the path's true
curvature (bench_controller's ``bend_preview``) and ``speed_regulation.bend_preview`` of
the true tape in view sampled as the detector's 16 centre points with central-difference
yaws (what /tape_path would carry from a perfect detector).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

CASES = ("scurve:0.3", "scurve:0.5", "scurve:1.0", "tight_loop:1.0")
DURATION = {"scurve": lambda v: 6.3 / v + 8.0, "tight_loop": lambda v: 40.0}


def world_file(world: str, contrast: float | None) -> str:
    """Return the world's file, or a copy of it with the uniform floor's texture ``contrast``."""
    source = REPO / "config" / "worlds" / f"{world}.yaml"
    if contrast is None:
        return str(source)
    import tempfile

    import yaml

    data = yaml.safe_load(source.read_text())
    data["params_file"] = str((source.parent / data["params_file"]).resolve())
    data["floor"] = {**data.get("floor", {}), "contrast": contrast}
    folder = Path(tempfile.mkdtemp(prefix="bench_tape_path_"))
    (folder / source.name).write_text(yaml.safe_dump(data))
    return str(folder / source.name)


def run_case(world: str, v_d: float, preview: bool, duration: float,
             contrast: float | None = None) -> dict:
    """Run one case through the core loop; return its figures."""
    from sim_node import closed_loop
    from visionpf_ros.bringup.params import load_parameter_file
    from visionpf_ros.core.control.supervisor import ControllerSupervisor
    from visionpf_ros.core.run_metrics import trace_metrics, unwrapped_arc_length
    from visionpf_ros.experiment.track import tape_path
    from visionpf_ros.sweep.spec import node_values

    tree = load_parameter_file(REPO / "config" / "track.yaml")
    sim = {**node_values(tree, "sim_node"), "duration": duration,
           "world_file": world_file(world, contrast)}
    detector = {**node_values(tree, "line_detector"), "detector_pipeline": "floor"}
    controller = {**node_values(tree, "controller"), "v_d": v_d}
    original = ControllerSupervisor.on_tape_path
    if not preview:
        ControllerSupervisor.on_tape_path = lambda self, stamp, points, now: None
    try:
        started = time.monotonic()
        trace = closed_loop.run(sim, detector, controller)
        wall = time.monotonic() - started
    finally:
        ControllerSupervisor.on_tape_path = original
    path = tape_path(sim)
    m = trace_metrics(trace, f"{world}:{v_d}", path)
    tau = np.hypot(np.asarray(trace.torque_left), np.asarray(trace.torque_right)) / math.sqrt(2)
    out = {"xt_rms_cm": m.cross_track_rms_cm, "xt_max_cm": m.cross_track_max_cm,
           "sat_pct": m.saturated_ticks_pct, "tau_rms": float(np.sqrt(np.mean(tau ** 2))),
           "overshoot_m": m.end_overshoot_m, "line_frames": trace.frames_with_line,
           "frames": trace.frames, "wall_s": wall, "lost": m.line_lost_events,
           "estimates": dict(trace.estimates)}
    if path is not None and path.closed:
        t = np.asarray(trace.truth_t_ns, dtype=np.int64) * 1e-9
        s = unwrapped_arc_length(np.asarray(trace.path_s, dtype=float), path)
        s = s - s[np.flatnonzero(np.isfinite(s))[0]]
        count = int(np.nanmax(s) // path.length)
        laps = [t[np.argmax(s >= k * path.length)] for k in range(1, count + 1)]
        out["laps"] = len(laps)
        out["lap_s"] = float(np.median(np.diff([0.0, *laps]))) if laps else math.nan
    return out


def ideal(duration: float) -> None:
    """Print issue 30's cases with a perfect detector: the preview off, true, from poses."""
    sys.path.insert(0, str(REPO / "bench"))
    import bench_controller as bc
    from visionpf_ros.core.control import speed_regulation as sr

    truth = bc.bend_preview

    def from_poses(path, s, decel, lateral, ahead=bc.VISIBLE_LENGTH, floor=0.1):
        d = np.linspace(0.0, ahead, 16)
        if not path.closed:
            d = d[s + d <= path.length]
        if len(d) < 2:
            return None
        x, y = path.points(s + d)
        yaw = np.unwrap(np.arctan2(np.gradient(y, d), np.gradient(x, d)))
        settings = sr.RegulationSettings(regulate_curvature=True, max_lateral_accel=lateral,
                                         regulation_decel=decel, min_regulated_speed=floor)
        return sr.bend_preview(np.column_stack((x, y, yaw)), settings)

    cases = [(bc.scurve_path(), v, None) for v in (0.3, 0.5, 1.0)]
    cases.append((bc.tight_loop_path(), 1.0, duration))
    for path, v_d, seconds in cases:
        name = "tight loop" if path.closed else "S-curve"
        for label, preview in (("off", None), ("true", truth), ("/tape_path", from_poses)):
            bc.bend_preview = preview or truth
            r = bc.run_track(path, bc.track_values(v_d=v_d), seconds or path.length / v_d + 12.0,
                             preview=preview is not None)
            f = bc.track_figures(r, path, settle=5.0 if path.closed else 0.0)
            tail = (f"lap {f.get('lap_s', math.nan):5.2f} s ({len(r['laps'])} laps)"
                    if path.closed else f"overshoot {f['overshoot_cm']:5.1f} cm")
            print(f"{name:10s} {v_d:3.1f} m/s preview {label:10s} x-track RMS "
                  f"{f['xt_rms_cm']:5.2f} max {f['xt_max_cm']:5.2f} cm  sat {f['sat_pct']:5.2f} %"
                  f"  tau RMS {f['tau_rms']:5.2f} N m  {tail}", flush=True)
    bc.bend_preview = truth


def main(argv: list[str] | None = None) -> int:
    """Print the cases with the preview on and off."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=list(CASES), help="world:v_d")
    parser.add_argument("--duration", type=float, default=0.0, help="sim s (0: per world)")
    parser.add_argument("--floor-contrast", type=float, default=None,
                        help="texture std of the worlds' uniform floor [grey levels] (default: "
                        "the world's, 25)")
    parser.add_argument("--keep-twins", action="store_true", help="the tape finder's twin and "
                        "grid rejectors off (a closed loop's parallel sides in view are twins)")
    parser.add_argument("--ideal", action="store_true", help="a perfect detector instead "
                        "(bench_controller's core loop), the preview off, true, from poses")
    args = parser.parse_args(argv)
    if args.ideal:
        ideal(args.duration or 40.0)
        return 0
    if args.keep_twins:
        import dataclasses

        from visionpf_ros.core.vision import detector

        detector.TUNING = dataclasses.replace(detector.TUNING, reject_twins=False,
                                              reject_grid=False)
    for case in args.cases:
        world, v = case.split(":")
        v_d = float(v)
        duration = args.duration or DURATION[world](v_d)
        for preview in (True, False):
            f = run_case(world, v_d, preview, duration, args.floor_contrast)
            laps = (f"  lap {f['lap_s']:5.2f} s ({f['laps']} laps)" if "laps" in f else
                    f"  end overshoot {100 * f['overshoot_m']:6.1f} cm")
            print(f"{world:10s} {v_d:3.1f} m/s preview {'on ' if preview else 'off'}  "
                  f"x-track RMS {f['xt_rms_cm']:5.2f} max {f['xt_max_cm']:5.2f} cm  "
                  f"sat {f['sat_pct']:5.2f} %  tau RMS {f['tau_rms']:5.2f} N m{laps}  "
                  f"lost {f['lost']}  line {f['line_frames']}/{f['frames']}  "
                  f"({f['wall_s']:.0f} s wall)", flush=True)
            print("    final estimates: " + ", ".join(f"{k} {v:.3g}" for k, v in
                                                      f["estimates"].items()), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
