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
The Foxglove layout of config/foxglove_layout.json, and the same panels drawn from a bag.

``layout()`` builds the layout (Foxglove: Layouts > Import from file, then open the bag):
the detector's debug image (the camera image with the detection drawn on it, stored by the
recorder as ``line_detector/debug_image/compressed``, see docs/recording.md), rho and theta
against the simulator's ground truth, the wheel torques, the estimates, the 3D markers in
``world`` and the diagnostics. ``/controller/state`` is a labelled JointState, so its fields
are addressed by index; the indices come from ``supervisor.STATE_NAMES``, and a test checks
that the committed file is what this module builds.

Foxglove does not run here, so ``render(bag, png)`` draws the same panels from the bag with
matplotlib (the README's picture):

    ./run.sh python -m visionpf_ros.experiment.foxglove layout config/foxglove_layout.json
    ./run.sh python -m visionpf_ros.experiment.foxglove render results/<run>/bags/adaptive out.png
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Optional, Sequence

from visionpf_ros import topics
from visionpf_ros.core.control.supervisor import STATE_NAMES

ESTIMATES = ("gamma", "q1", "q2", "q3", "q4")
PANELS = ("Image!camera", "3D!world", "Plot!rho", "Plot!theta", "Plot!torques",
          "Plot!estimates", "DiagnosticSummary!all", "DiagnosticStatusPanel!detail")


COMPRESSED = "/compressed"  # the recorder's topic of a compressed image stream (image_transport)


def _abs(name: str) -> str:
    return topics.absolute(name)


def _path(value: str, label: str) -> dict[str, Any]:
    return {"value": value, "enabled": True, "timestampMethod": "receiveTime", "label": label}


def state_path(field: str) -> str:
    """Foxglove message path of one labelled scalar of /controller/state."""
    return f"{_abs(topics.CONTROLLER_STATE)}.position[{STATE_NAMES.index(field)}]"


def _plot(title: str, paths: list[dict[str, Any]]) -> dict[str, Any]:
    return {"title": title, "paths": paths, "showXAxisLabels": True, "showYAxisLabels": True,
            "showLegend": True, "legendDisplay": "floating", "isSynced": True,
            "xAxisVal": "timestamp", "foxglovePanelTitle": title}


def layout() -> dict[str, Any]:
    """Return the layout as Foxglove's JSON."""
    feat, truth = _abs(topics.LINE_FEATURES), _abs(topics.GROUND_TRUTH_FEATURES)
    torques = _abs(topics.WHEEL_TORQUES)
    config = {
        "Image!camera": {
            "foxglovePanelTitle": "camera + detection (line_detector/debug_image)",
            "cameraState": {}, "followMode": "follow-pose", "scene": {}, "transforms": {},
            "topics": {}, "layers": {}, "publish": {"type": "point"},
            "imageMode": {"imageTopic": _abs(topics.DETECTOR_DEBUG_IMAGE) + COMPRESSED}},
        "3D!world": {
            "foxglovePanelTitle": "markers in world (visualizer)",
            "cameraState": {"distance": 12.0, "perspective": False, "phi": 0.0,
                            "targetOffset": [3.0, 1.0, 0.0], "thetaOffset": 0.0,
                            "fovy": 45.0, "near": 0.5, "far": 5000.0},
            "followMode": "follow-none", "followTf": "world",
            "scene": {"enableStats": False},
            "transforms": {}, "layers": {
                "grid": {"visible": True, "frameLocked": True, "label": "Grid",
                         "instanceId": "grid", "layerId": "foxglove.Grid", "size": 20,
                         "divisions": 20, "position": [0, 0, 0], "rotation": [0, 0, 0]}},
            "topics": {_abs(topics.MARKERS_WORLD): {"visible": True},
                       _abs(topics.MARKERS_ODOM): {"visible": False}},
            "publish": {"type": "point"}, "imageMode": {}},
        "Plot!rho": _plot("rho: detected vs ground truth", [
            _path(f"{feat}.point.x", "rho (detector)"),
            _path(f"{truth}.point.x", "rho (ground truth)"),
            _path(state_path("rho"), "rho (predicted, 100 Hz)")]),
        "Plot!theta": _plot("theta [rad]: detected vs ground truth", [
            _path(f"{feat}.point.y", "theta (detector)"),
            _path(f"{truth}.point.y", "theta (ground truth)"),
            _path(state_path("delta"), "delta(rho) (approach)")]),
        "Plot!torques": _plot("wheel torques [N m]", [
            _path(f"{torques}.data[0]", "tau_left"), _path(f"{torques}.data[1]", "tau_right")]),
        "Plot!estimates": _plot("estimates", [_path(state_path(n), n) for n in ESTIMATES]),
        "DiagnosticSummary!all": {"minLevel": 0, "pinnedIds": [], "hardwareIdFilter": "",
                                  "topicToRender": topics.DIAGNOSTICS, "sortByLevel": True},
        "DiagnosticStatusPanel!detail": {"topicToRender": topics.DIAGNOSTICS,
                                         "collapsedSections": [],
                                         "selectedHardwareId": "/controller",
                                         "selectedName": "controller: control"},
    }
    tree = {
        "direction": "row", "splitPercentage": 38,
        "first": {"direction": "column", "splitPercentage": 50,
                  "first": "Image!camera", "second": "3D!world"},
        "second": {"direction": "row", "splitPercentage": 62,
                   "first": {"direction": "column",
                             "first": {"direction": "column", "first": "Plot!rho",
                                       "second": "Plot!theta"},
                             "second": {"direction": "column", "first": "Plot!torques",
                                        "second": "Plot!estimates"}},
                   "second": {"direction": "column", "splitPercentage": 45,
                              "first": "DiagnosticSummary!all",
                              "second": "DiagnosticStatusPanel!detail"}},
    }
    return {"configById": config, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": tree}


def layout_text() -> str:
    return json.dumps(layout(), indent=2) + "\n"


# ---- the same panels with matplotlib --------------------------------------------------------
_LEVEL = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
_LEVEL_COLOR = {0: "#2e7d32", 1: "#f9a825", 2: "#c62828", 3: "#757575"}


def _level(raw: Any) -> int:
    return raw[0] if isinstance(raw, (bytes, bytearray)) else int(raw)


def read_panels(bag: str | Path, at: Optional[float] = None) -> dict[str, Any]:
    """
    Read what the panels show, from a bag.

    Series over the run, and the image, markers and diagnostics at sim time ``at`` (default:
    two thirds of the run).
    """
    import numpy as np

    from visionpf_ros.recording.bag_reader import read_bag

    names = {_abs(t): t for t in (topics.LINE_FEATURES, topics.GROUND_TRUTH_FEATURES,
                                  topics.WHEEL_TORQUES, topics.CONTROLLER_STATE,
                                  topics.DETECTOR_DEBUG_IMAGE, topics.IMAGE,
                                  topics.MARKERS_WORLD)}
    for image in (topics.DETECTOR_DEBUG_IMAGE, topics.IMAGE):  # raw or compressed in the bag
        names[_abs(image) + COMPRESSED] = image
    names[topics.DIAGNOSTICS] = topics.DIAGNOSTICS
    series: dict[str, list] = {k: [] for k in ("feat", "truth", "torques", "state")}
    images: dict[str, list] = {topics.DETECTOR_DEBUG_IMAGE: [], topics.IMAGE: []}
    markers: list = []
    diags: list = []
    for m in read_bag(bag, list(names)):
        t = m.log_time_ns * 1e-9
        kind = names[m.topic]
        if kind == topics.LINE_FEATURES:
            series["feat"].append((t, m.msg.point.x, m.msg.point.y))
        elif kind == topics.GROUND_TRUTH_FEATURES:
            series["truth"].append((t, m.msg.point.x, m.msg.point.y))
        elif kind == topics.WHEEL_TORQUES:
            series["torques"].append((t, *m.msg.data[:2]))
        elif kind == topics.CONTROLLER_STATE:
            series["state"].append((t, *m.msg.position))
        elif kind in images:
            images[kind].append((t, m.msg))
        elif kind == topics.MARKERS_WORLD:
            markers.append((t, m.msg))
        elif kind == topics.DIAGNOSTICS:
            diags.append((t, m.msg))
    arrays = {k: np.array(v, dtype=float) if v else np.zeros((0, 3)) for k, v in series.items()}
    end = max((a[-1, 0] for a in arrays.values() if len(a)), default=0.0)
    at = 2.0 * end / 3.0 if at is None else at

    def latest(items: list) -> Any:
        before = [msg for t, msg in items if t <= at]
        return before[-1] if before else (items[0][1] if items else None)

    def scene() -> Any:  # as a viewer shows it at ``at``: each marker as last added
        shown: dict[tuple[str, int], Any] = {}
        for t, array in markers:
            if t > at and shown:
                break
            for m in array.markers:
                if m.action == 3:  # DELETEALL
                    shown.clear()
                elif m.action == 2:  # DELETE
                    shown.pop((m.ns, m.id), None)
                else:
                    shown[m.ns, m.id] = m
        return SimpleNamespace(markers=list(shown.values())) if markers else None

    image_topic = topics.DETECTOR_DEBUG_IMAGE if images[topics.DETECTOR_DEBUG_IMAGE] \
        else topics.IMAGE
    statuses: dict[str, Any] = {}
    for t, msg in diags:
        if t <= at:
            for s in msg.status:
                statuses[s.name] = s
    return {"series": arrays, "at": at, "end": end, "image_topic": image_topic,
            "image": latest(images[image_topic]), "markers": scene(),
            "trace_markers": markers, "statuses": statuses}


def _image_array(msg: Any) -> Any:
    import numpy as np

    if hasattr(msg, "format"):  # sensor_msgs/CompressedImage
        from visionpf_ros.core.vision.image_codec import decode

        msg = decode(msg.format, bytes(msg.data))
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if msg.encoding == "mono8":
        return data.reshape(msg.height, msg.step)[:, :msg.width]
    img = data.reshape(msg.height, msg.step)[:, :msg.width * 3].reshape(msg.height, msg.width, 3)
    return img[..., ::-1] if msg.encoding == "bgr8" else img


def render(bag: str | Path, out: str | Path, at: Optional[float] = None) -> Path:
    """Draw the layout's panels from ``bag`` into ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = read_panels(bag, at)
    s, at = p["series"], p["at"]
    fig = plt.figure(figsize=(16, 9), dpi=100)
    fig.suptitle(f"config/foxglove_layout.json panels, drawn with matplotlib from "
                 f"{Path(bag).name} (t = {at:.1f} s)", fontsize=11)
    grid = fig.add_gridspec(4, 3, width_ratios=[1.15, 1.2, 0.9], hspace=0.55, wspace=0.25)

    ax = fig.add_subplot(grid[0:2, 0])
    if p["image"] is not None:
        ax.imshow(_image_array(p["image"]), cmap="gray", vmin=0, vmax=255)
    ax.set_title(f"camera + detection ({_abs(p['image_topic'])})", fontsize=9)
    ax.axis("off")

    ax = fig.add_subplot(grid[2:4, 0])
    _draw_markers(ax, p["markers"])
    ax.set_title(f"3D: {_abs(topics.MARKERS_WORLD)} (frame world, top view)", fontsize=9)

    def plot(row: int, title: str, lines: Sequence[tuple[Any, Any, str]]) -> None:
        ax = fig.add_subplot(grid[row, 1])
        for x, y, label in lines:
            ax.plot(x, y, label=label, lw=1.0)
        ax.axvline(at, color="k", lw=0.6, ls=":")
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, loc="upper right")

    feat, truth, tau, st = s["feat"], s["truth"], s["torques"], s["state"]
    col = {n: 1 + STATE_NAMES.index(n) for n in ("rho", "delta", *ESTIMATES)}
    plot(0, "rho: detected vs ground truth", [
        (feat[:, 0], feat[:, 1], "rho (detector)"), (truth[:, 0], truth[:, 1], "rho (truth)")])
    plot(1, "theta [rad]: detected vs ground truth", [
        (feat[:, 0], feat[:, 2], "theta (detector)"), (truth[:, 0], truth[:, 2], "theta (truth)")]
        + ([(st[:, 0], st[:, col["delta"]], "delta(rho)")] if len(st) else []))
    plot(2, "wheel torques [N m]", [(tau[:, 0], tau[:, 1], "tau_left"),
                                    (tau[:, 0], tau[:, 2], "tau_right")])
    plot(3, "estimates", [(st[:, 0], st[:, col[n]], n) for n in ESTIMATES] if len(st) else [])

    ax = fig.add_subplot(grid[:, 2])
    _draw_diagnostics(ax, p["statuses"])
    out = Path(out)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def _draw_markers(ax: Any, array: Any) -> None:
    if array is None:
        ax.text(0.5, 0.5, "no markers in this bag", ha="center", transform=ax.transAxes)
        return
    centre = None
    for m in array.markers:
        if not m.points:
            continue
        if m.ns == "footprint":
            centre = (sum(q.x for q in m.points[1:5]) / 4, sum(q.y for q in m.points[1:5]) / 4)
        xs, ys = [q.x for q in m.points], [q.y for q in m.points]
        color = (m.color.r, m.color.g, m.color.b)
        if m.type == 0:  # ARROW
            ax.annotate("", xy=(xs[1], ys[1]), xytext=(xs[0], ys[0]),
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.5))
        else:
            ax.plot(xs, ys, color=color if m.ns != "footprint" else "0.3", lw=1.2, label=m.ns)
    if centre is not None:  # the robot's surroundings, as the 3D panel's camera shows them
        ax.set_xlim(centre[0] - 3.0, centre[0] + 3.0)
        ax.set_ylim(centre[1] - 2.5, centre[1] + 2.5)
    ax.set_aspect("equal")
    ax.legend(fontsize=6, loc="lower right")
    ax.tick_params(labelsize=7)
    ax.grid(True, lw=0.3)


def _draw_diagnostics(ax: Any, statuses: dict[str, Any]) -> None:
    ax.axis("off")
    ax.set_title(f"diagnostics ({topics.DIAGNOSTICS})", fontsize=9)
    y = 0.98
    for name in sorted(statuses):
        s = statuses[name]
        level = _level(s.level)
        ax.text(0.0, y, f"{_LEVEL[level]:5s} {name}: {s.message}", fontsize=7,
                color=_LEVEL_COLOR[level], family="monospace", transform=ax.transAxes,
                va="top", weight="bold")
        y -= 0.028
        for kv in s.values[:14]:
            ax.text(0.03, y, f"{kv.key}: {kv.value}", fontsize=6, family="monospace",
                    transform=ax.transAxes, va="top")
            y -= 0.019
        y -= 0.01
        if y < 0.02:
            break
    if not statuses:
        ax.text(0.0, y, "no /diagnostics in this bag", fontsize=8, transform=ax.transAxes)


def main(args: Optional[Sequence[str]] = None) -> int:
    """``layout FILE`` writes the layout; ``render BAG PNG [--at T]`` draws the panels."""
    parser = argparse.ArgumentParser(prog="python -m visionpf_ros.experiment.foxglove",
                                     description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    lay = sub.add_parser("layout", help="write the Foxglove layout JSON")
    lay.add_argument("file", type=Path)
    ren = sub.add_parser("render", help="draw the layout's panels from a bag (matplotlib)")
    ren.add_argument("bag", type=Path)
    ren.add_argument("png", type=Path)
    ren.add_argument("--at", type=float, default=None, help="sim time [s] of the image")
    options = parser.parse_args(args)
    if options.command == "layout":
        options.file.write_text(layout_text(), encoding="utf-8")
        print(options.file)
    else:
        print(render(options.bag, options.png, options.at))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
