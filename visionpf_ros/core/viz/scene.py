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
What the 3D view shows, as plain floor geometry (no ROS): the visualizer node's core.

Everything lives on the floor plane (z = 0) of one fixed frame: ``odom`` (poses from
odometry) or ``world`` (the simulator's ground truth). The shapes:

- detected line: the detector's (rho, theta) of the physical camera projected to the floor
  through the pose at the frame's stamp (:func:`line_from_features`, the inverse of
  ``camera.line_features``);
- predicted line: the controller's predicted features (virtual centred camera, published at
  100 Hz on ``controller/state``) projected through the current pose, i.e. where the controller
  believes the line is between frames;
- desired path (world only): the simulator's true features projected through the true pose;
- trace: the robot's positions (one point per ``trace_step`` metres), sent every
  ``trace_period`` (it grows by a few points per second and is the one long marker; a viewer
  keeps a marker until it is replaced);
- footprint: the robot's outline;
- approach direction: an arrow at the robot along yaw + e (e = theta - delta), the heading
  the approach angle delta(rho) asks for (psi - delta, docs/conventions.md).

The node turns each :class:`Shape` into a ``visualization_msgs/Marker``.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Optional, Sequence

from ..geometry.camera import CameraMount, GroundLine
from ..geometry.mount import mount_specs
from ..parameters import ParameterSet, ParamSpec, spec_defaults

Point = tuple[float, float, float]
RGBA = tuple[float, float, float, float]

# marker namespaces (one marker each, id 0), in drawing order
DESIRED_PATH, TRACE, FOOTPRINT, DETECTED_LINE, PREDICTED_LINE, APPROACH = (
    "desired_path", "trace", "footprint", "detected_line", "predicted_line", "approach")
NAMESPACES = (DESIRED_PATH, TRACE, FOOTPRINT, DETECTED_LINE, PREDICTED_LINE, APPROACH)
COLORS: dict[str, RGBA] = {
    DESIRED_PATH: (0.2, 0.8, 0.2, 0.8), TRACE: (0.2, 0.4, 1.0, 1.0),
    FOOTPRINT: (0.9, 0.9, 0.9, 1.0), DETECTED_LINE: (1.0, 0.2, 0.2, 1.0),
    PREDICTED_LINE: (1.0, 0.6, 0.0, 1.0), APPROACH: (1.0, 0.0, 1.0, 1.0),
}
LINE_STRIP, ARROW = "line_strip", "arrow"


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: position [m] and yaw [rad] in one fixed frame."""

    x: float
    y: float
    yaw: float

    def apply(self, bx: float, by: float) -> tuple[float, float]:
        """Transform a body-frame point to the fixed frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * bx - s * by, self.y + s * bx + c * by


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a quaternion (rotation about z for planar poses)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def line_from_features(pose: Pose2D, rho: float, theta: float,
                       mount: CameraMount = CameraMount()) -> GroundLine:
    """
    Return the floor line whose features from ``pose`` are (rho, theta).

    Inverse of ``camera.line_features`` (the line passes at rho h from the optical centre along
    the left normal of heading theta + yaw + beta).
    """
    cam_x, cam_y = pose.apply(mount.d * math.cos(mount.phi), mount.d * math.sin(mount.phi))
    heading = theta + pose.yaw + mount.beta
    dist = rho * mount.height
    return GroundLine(cam_x - dist * math.sin(heading), cam_y + dist * math.cos(heading),
                      heading)


def segment(line: GroundLine, x: float, y: float, half_length: float) -> tuple[Point, Point]:
    """
    Return the part of ``line`` near the foot of the perpendicular from (x, y).

    The segment spans ``half_length`` either side of that foot, in the direction of travel.
    """
    cx, cy = math.cos(line.heading), math.sin(line.heading)
    along = cx * (x - line.x0) + cy * (y - line.y0)
    fx, fy = line.x0 + along * cx, line.y0 + along * cy
    return ((fx - half_length * cx, fy - half_length * cy, 0.0),
            (fx + half_length * cx, fy + half_length * cy, 0.0))


def footprint(pose: Pose2D, length: float, width: float) -> tuple[Point, ...]:
    """
    Return the closed outline of the robot.

    A rectangle centred on the body origin, with a notch at the front so that the heading reads.
    """
    hl, hw = 0.5 * length, 0.5 * width
    body = ((hl, 0.0), (hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw), (hl, 0.0), (0.6 * hl, 0.0))
    return tuple((*pose.apply(bx, by), 0.0) for bx, by in body)


def approach_arrow(pose: Pose2D, e: float, length: float) -> tuple[Point, Point]:
    """Arrow from the robot along yaw + e: the approach direction delta(rho) asks for."""
    heading = pose.yaw + e
    return ((pose.x, pose.y, 0.0),
            (pose.x + length * math.cos(heading), pose.y + length * math.sin(heading), 0.0))


class Trace:
    """The robot's path, one point per ``step`` metres, at most ``max_points`` (oldest go)."""

    def __init__(self, step: float, max_points: int) -> None:
        self.step = step
        self._points: deque[Point] = deque(maxlen=max_points)
        self.appended = 0   # points appended since the last clear (a converter's new ones)
        self.clears = 0     # times cleared (a converter starts again)

    def add(self, x: float, y: float) -> None:
        if self._points:
            px, py, _ = self._points[-1]
            if math.hypot(x - px, y - py) < self.step:
                return
        self._points.append((x, y, 0.0))
        self.appended += 1

    def clear(self) -> None:
        self._points.clear()
        self.appended = 0
        self.clears += 1

    def __len__(self) -> int:
        return len(self._points)

    def newest(self, count: int) -> tuple[Point, ...]:
        """Return the newest ``count`` points, oldest first."""
        count = min(count, len(self._points))
        return tuple(self._points[i] for i in range(len(self._points) - count,
                                                    len(self._points)))

    @property
    def points(self) -> tuple[Point, ...]:
        return tuple(self._points)


class ConvertedTrace:
    """A trace's points, each converted once by ``convert`` (the node's message type)."""

    def __init__(self, convert: Callable[[Point], Any]) -> None:
        self._convert = convert
        self._items: list[Any] = []
        self._appended = self._clears = 0

    def of(self, trace: Trace) -> list[Any]:
        """Return the converted points of ``trace`` now, oldest first (a new list)."""
        if trace.clears != self._clears:
            self._items, self._appended, self._clears = [], 0, trace.clears
        self._items += map(self._convert, trace.newest(trace.appended - self._appended))
        self._appended = trace.appended
        del self._items[:len(self._items) - len(trace)]  # the oldest were dropped
        return list(self._items)


class Periodic:
    """Tells, for times t on one clock, whether ``period`` has passed since the last yes."""

    def __init__(self, period: float) -> None:
        """``period`` in the unit of the times (integer nanoseconds: no rounding drift)."""
        self.period = period
        self._due: Optional[float] = None

    def __call__(self, t: float) -> bool:
        if self._due is None or t >= self._due or t < self._due - self.period:
            self._due = t + self.period  # (before the last yes: time went back, a new run)
            return True
        return False


class PoseHistory:
    """
    Recent stamped poses.

    :meth:`at` gives the newest one not after a stamp (frames are projected through the pose of
    their capture time).
    """

    def __init__(self, max_len: int = 500) -> None:
        self._items: deque[tuple[int, Pose2D]] = deque(maxlen=max_len)

    def add(self, stamp_ns: int, pose: Pose2D) -> None:
        if self._items and stamp_ns < self._items[-1][0]:
            self._items.clear()  # time went backwards (a new run): forget the old one
        self._items.append((stamp_ns, pose))

    @property
    def latest(self) -> Optional[Pose2D]:
        return self._items[-1][1] if self._items else None

    def at(self, stamp_ns: int) -> Optional[Pose2D]:
        for stamp, pose in reversed(self._items):
            if stamp <= stamp_ns:
                return pose
        return None

    def clear(self) -> None:
        self._items.clear()


@dataclass(frozen=True)
class Shape:
    """
    One marker: namespace, kind (line strip or arrow), points, colour, line width [m].

    No points means: delete the marker (nothing to show yet, e.g. no line in view).
    """

    ns: str
    kind: str
    points: tuple[Point, ...]
    color: RGBA
    width: float


VISUALIZER_PARAMETERS: ParameterSet[VisualizerConfig] = ParameterSet((
    *mount_specs("camera_height", "camera_d", "camera_phi", "camera_beta", read_only=False),
    ParamSpec("footprint_length", 0.8, "length of the drawn robot outline", "m", 0.01, 100.0),
    ParamSpec("footprint_width", 1.0, "width of the drawn robot outline (the paper's track "
              "2 l = 1 m)", "m", 0.01, 100.0),
    ParamSpec("line_half_length", 1.0, "half length of the detected and predicted line "
              "segments", "m", 0.01, 100.0),
    ParamSpec("path_half_length", 10.0, "half length of the desired path segment", "m", 0.01,
              1e4),
    ParamSpec("arrow_length", 0.6, "length of the approach-direction arrow", "m", 0.01, 100.0),
    ParamSpec("trace_step", 0.02, "distance between two points of the trace", "m", 1e-4, 10.0),
    ParamSpec("trace_max_points", 20000, "points kept in the trace (oldest dropped)", "", 2,
              10 ** 7, read_only=True),
    ParamSpec("publish_period", 0.1, "period of the MarkerArrays (node clock)", "s", 0.01,
              10.0, read_only=True),
    # system cost, round 6: the trace is the one long marker and changes slowly
    ParamSpec("trace_period", 1.0, "period of the trace marker (node clock; the arrays in "
              "between leave it out, a viewer keeps the last one)", "s", 0.01, 60.0,
              read_only=True),
), lambda values: VisualizerConfig(**values))


@dataclass(frozen=True)
@spec_defaults(VISUALIZER_PARAMETERS)
class VisualizerConfig:
    """The visualizer's mount, robot outline, shape sizes and rate: VISUALIZER_PARAMETERS."""

    camera_height: float
    camera_d: float
    camera_phi: float
    camera_beta: float
    footprint_length: float
    footprint_width: float
    line_half_length: float
    path_half_length: float
    arrow_length: float
    trace_step: float
    trace_max_points: int
    publish_period: float
    trace_period: float

    def __post_init__(self) -> None:
        VISUALIZER_PARAMETERS.check_fields(self)
        _ = self.mount  # CameraMount's checks (height > 0, d >= 0) name the field

    @property
    def mount(self) -> CameraMount:
        return CameraMount(height=self.camera_height, d=self.camera_d, phi=self.camera_phi,
                           beta=self.camera_beta)


@dataclass(frozen=True)
class SceneInput:
    """What one frame of the view is drawn from (None: not known yet)."""

    pose: Optional[Pose2D]
    trace: Sequence[Point] = ()
    detected: Optional[GroundLine] = None      # at the pose of the frame's stamp
    detected_from: Optional[Pose2D] = None
    predicted: Optional[GroundLine] = None
    desired: Optional[GroundLine] = None
    approach_e: Optional[float] = None


def scene_shapes(scene: SceneInput, config: VisualizerConfig,
                 namespaces: Iterable[str] = NAMESPACES) -> list[Shape]:
    """Build the shapes of ``namespaces`` for one frame (empty points: delete that marker)."""
    pose = scene.pose
    mount = config.mount
    out = []
    for ns in namespaces:
        points: tuple[Point, ...] = ()
        kind, width = LINE_STRIP, 0.03
        if ns == DESIRED_PATH and scene.desired is not None and pose is not None:
            points = segment(scene.desired, pose.x, pose.y, config.path_half_length)
            width = 0.05
        elif ns == TRACE and len(scene.trace) >= 2:
            points, width = tuple(scene.trace), 0.02
        elif ns == FOOTPRINT and pose is not None:
            points = footprint(pose, config.footprint_length, config.footprint_width)
        elif ns == DETECTED_LINE and scene.detected is not None \
                and scene.detected_from is not None:
            src = scene.detected_from
            cx, cy = src.apply(mount.d * math.cos(mount.phi), mount.d * math.sin(mount.phi))
            points, width = segment(scene.detected, cx, cy, config.line_half_length), 0.04
        elif ns == PREDICTED_LINE and scene.predicted is not None and pose is not None:
            points = segment(scene.predicted, pose.x, pose.y, config.line_half_length)
        elif ns == APPROACH and scene.approach_e is not None and pose is not None \
                and math.isfinite(scene.approach_e):
            points, kind, width = approach_arrow(pose, scene.approach_e,
                                                 config.arrow_length), ARROW, 0.04
        out.append(Shape(ns, kind, points, COLORS[ns], width))
    return out
