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
Smooth floor paths: straight segments and circular arcs joined with a continuous tangent.

ROS-free geometry shared by the simulator (rendering, ground truth) and the tests.

A :class:`Path` is a chain of :class:`Segment` s, each given by its start point, start heading,
length and constant curvature kappa [1/m] (positive: turning left, counter-clockwise). It is
built from

- :meth:`Path.arc`: a circle or an arc (centre, radius, start angle, swept angle; a full
  turn is a closed path);
- :meth:`Path.from_waypoints`: a polyline whose corners are rounded by fillets of a given
  radius, open or closed (a rectangle of width 2R with fillets R is an oval of two
  straights and two half circles).

Invalid input raises ValueError naming the field: fewer than two waypoints, NaN, a fillet
that does not fit in its segments, a self-intersection (the nearest path point would be
ambiguous on both branches).

Conventions (docs/conventions.md, docs/curved_paths.md): the signed cross-track distance of a
point is positive when the path lies to its left (seen along the travel), the same sign as
rho; the features of the nearest point are rho = gamma d, theta = psi(s) - yaw - beta and the
image-plane curvature kappa / gamma.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .camera import CameraMount, wrap_angle

# geometric tolerance [m] of the fillet fit and the closure checks
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Segment:
    """A straight segment (kappa = 0) or a circular arc of a path."""

    x0: float
    y0: float
    heading: float   # [rad] at the start
    length: float    # [m], > 0
    kappa: float     # [1/m], 0 for a straight segment

    def point(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Point at arc length s from the segment's start (array or scalar)."""
        s = np.asarray(s, dtype=float)
        c, sn = math.cos(self.heading), math.sin(self.heading)
        if self.kappa == 0.0:
            a, b = s, np.zeros_like(s)
        else:
            a = np.sin(self.kappa * s) / self.kappa
            b = (1.0 - np.cos(self.kappa * s)) / self.kappa
        return self.x0 + c * a - sn * b, self.y0 + sn * a + c * b

    def heading_at(self, s: np.ndarray | float) -> np.ndarray | float:
        return self.heading + self.kappa * s

    @property
    def end(self) -> tuple[float, float, float]:
        """(x, y, heading) at the segment's end."""
        x, y = self.point(self.length)
        return float(x), float(y), self.heading + self.kappa * self.length

    @property
    def centre(self) -> tuple[float, float]:
        """Centre of curvature (arcs only)."""
        r = 1.0 / self.kappa
        return (self.x0 - r * math.sin(self.heading), self.y0 + r * math.cos(self.heading))

    def project(self, px: np.ndarray, py: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        (signed distance, arc length of the nearest point clamped to [0, length], along).

        Signed distance positive when the segment lies to the point's left; ``along`` is
        the unclamped arc-length coordinate (< 0 before the start, > length after the end;
        for arcs the angle times the radius, in (-pi R, pi R] around the middle).
        """
        c, sn = math.cos(self.heading), math.sin(self.heading)
        dx, dy = px - self.x0, py - self.y0
        if self.kappa == 0.0:
            along = c * dx + sn * dy
            s = np.clip(along, 0.0, self.length)
            qx, qy = self.x0 + c * s, self.y0 + sn * s
            lateral = -sn * (qx - px) + c * (qy - py)
            dist = np.hypot(qx - px, qy - py)
            signed = np.where(lateral >= 0.0, dist, -dist)
            return signed, s, along
        cx, cy = self.centre
        r = 1.0 / abs(self.kappa)
        rx, ry = px - cx, py - cy
        # angle of the point around the centre, measured from the start point, in travel sense
        u0x, u0y = (self.x0 - cx) / r, (self.y0 - cy) / r
        sign = 1.0 if self.kappa > 0.0 else -1.0
        ang = np.arctan2(sign * (u0x * ry - u0y * rx), u0x * rx + u0y * ry)
        span = self.length / r
        # measure the angle around the arc's middle so that points just before the start
        # come out negative
        ang = np.mod(ang - 0.5 * span + math.pi, 2.0 * math.pi) - math.pi + 0.5 * span
        along = ang * r
        s = np.clip(along, 0.0, self.length)
        qx, qy = self.point(s)
        dist = np.hypot(qx - px, qy - py)
        # the centre of curvature is on the travel's left for kappa > 0, so a point inside
        # has the path on its right
        inside = np.hypot(rx, ry) < r
        left = ~inside if self.kappa > 0.0 else inside
        on_arc = (along >= 0.0) & (along <= self.length)
        # off the arc's ends the nearest point is an end point: side from its tangent
        ex, ey = qx - px, qy - py
        h = self.heading_at(s)
        lateral = -np.sin(h) * ex + np.cos(h) * ey
        left = np.where(on_arc, left, lateral >= 0.0)
        return np.where(left, dist, -dist), s, along


@dataclass(frozen=True)
class PathPoint:
    """The nearest path point to a query point."""

    s: float          # arc length from the path's start [m]
    x: float
    y: float
    heading: float    # tangent heading psi [rad]
    kappa: float      # curvature [1/m]
    distance: float   # signed cross-track distance [m], positive when the path is to the left
    beyond_end: float  # [m] how far past an open path's end (or before its start); 0 on it


class Path:
    """A G1 chain of segments, open or closed."""

    def __init__(self, segments: Sequence[Segment], closed: bool) -> None:
        if not segments:
            raise ValueError("path: no segment")
        self.segments = tuple(segments)
        self.closed = bool(closed)
        self._starts = np.concatenate(([0.0], np.cumsum([g.length for g in self.segments])))
        self._check_continuity()
        self._check_self_intersection()

    @property
    def length(self) -> float:
        return float(self._starts[-1])

    # --- construction ---------------------------------------------------------------------
    @classmethod
    def arc(cls, centre_x: float, centre_y: float, radius: float, start_angle: float = 0.0,
            swept: float = 2.0 * math.pi) -> "Path":
        """
        Circle (|swept| = 2 pi, closed) or arc of ``radius`` around the centre.

        Starts at angle ``start_angle`` on the circle and sweeps ``swept`` [rad] (negative:
        clockwise).
        """
        _finite(path_circle_center=(centre_x, centre_y), path_arc_start=start_angle,
                path_arc_angle=swept)
        if not radius > 0.0 or not math.isfinite(radius):
            raise ValueError(f"path_circle_radius must be > 0, got {radius}")
        if swept == 0.0 or abs(swept) > 2.0 * math.pi + TOLERANCE:
            raise ValueError("path_arc_angle must be non-zero and at most 2 pi in size, "
                             f"got {swept}")
        sign = 1.0 if swept > 0.0 else -1.0
        x0 = centre_x + radius * math.cos(start_angle)
        y0 = centre_y + radius * math.sin(start_angle)
        heading = start_angle + sign * 0.5 * math.pi
        seg = Segment(x0, y0, heading, abs(swept) * radius, sign / radius)
        return cls([seg], closed=abs(abs(swept) - 2.0 * math.pi) <= TOLERANCE)

    @classmethod
    def from_waypoints(cls, points: Sequence[float] | np.ndarray, fillet_radius: float,
                       closed: bool) -> "Path":
        """
        Polyline through the waypoints with every corner rounded by a fillet arc.

        ``points``: N x 2 or a flat [x0, y0, x1, y1, ...]; travelled in the given order. A
        closed path also joins the last point to the first and rounds that corner too.
        """
        pts = np.asarray(points, dtype=float)
        if pts.ndim == 1:
            if pts.size % 2:
                raise ValueError(f"path_waypoints needs x, y pairs, got {pts.size} numbers")
            pts = pts.reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            raise ValueError("path_waypoints must be finite (NaN or inf found)")
        if len(pts) < (3 if closed else 2):
            raise ValueError(f"path_waypoints needs at least {3 if closed else 2} points for a "
                             f"{'closed' if closed else 'open'} path, got {len(pts)}")
        if not (math.isfinite(fillet_radius) and fillet_radius >= 0.0):
            raise ValueError(f"path_fillet_radius must be >= 0, got {fillet_radius}")
        if closed and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]  # the closing point repeated
        n = len(pts)
        edges = (np.roll(pts, -1, axis=0) - pts) if closed else np.diff(pts, axis=0)
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        if np.any(lengths <= TOLERANCE):
            k = int(np.argmax(lengths <= TOLERANCE))
            raise ValueError(f"path_waypoints: points {k} and {(k + 1) % n} coincide")
        headings = np.arctan2(edges[:, 1], edges[:, 0])
        n_edges = len(edges)
        # corner i sits at waypoint i between edge i-1 and edge i
        corners = range(n) if closed else range(1, n - 1)
        turn = {}
        cut = np.zeros((n_edges, 2))  # tangent length taken from each edge's start and end
        for i in corners:
            a = wrap_angle(headings[i % n_edges] - headings[i - 1])
            if abs(abs(a) - math.pi) < 1e-9:
                raise ValueError(f"path_waypoints: the path turns back on itself at point {i}")
            t = fillet_radius * math.tan(abs(a) / 2.0)
            turn[i] = (a, t)
            cut[i - 1, 1] = t
            cut[i % n_edges, 0] = t
        for k in range(n_edges):
            if cut[k].sum() > lengths[k] * (1.0 + 1e-9) + TOLERANCE:
                raise ValueError(
                    f"path_fillet_radius {fillet_radius} m is too large for the segment from "
                    f"point {k} to point {(k + 1) % n} ({lengths[k]:.3g} m long, fillets need "
                    f"{cut[k].sum():.3g} m)")
        segments: list[Segment] = []
        for k in range(n_edges):
            x0, y0 = pts[k] + (edges[k] / lengths[k]) * cut[k, 0]
            straight = lengths[k] - cut[k].sum()
            if straight > TOLERANCE:
                segments.append(Segment(float(x0), float(y0), float(headings[k]),
                                        float(straight), 0.0))
            end = (k + 1) % n if closed else k + 1
            if end in turn and turn[end][0] != 0.0 and fillet_radius > 0.0:
                a, t = turn[end]
                sx, sy = pts[end] - (edges[k] / lengths[k]) * t
                sign = 1.0 if a > 0.0 else -1.0
                segments.append(Segment(float(sx), float(sy), float(headings[k]),
                                        float(abs(a) * fillet_radius), sign / fillet_radius))
        segments = _merge_arcs(segments)
        if fillet_radius == 0.0 and any(a != 0.0 for a, _ in turn.values()):
            raise ValueError("path_fillet_radius must be > 0: the waypoints have corners, "
                             "where the tangent would jump")
        return cls(segments, closed=closed)

    # --- checks ---------------------------------------------------------------------------
    def _check_continuity(self) -> None:
        pairs = list(zip(self.segments[:-1], self.segments[1:]))
        if self.closed:
            pairs.append((self.segments[-1], self.segments[0]))
        for a, b in pairs:
            x, y, h = a.end
            if math.hypot(x - b.x0, y - b.y0) > 1e-6 or abs(wrap_angle(h - b.heading)) > 1e-6:
                raise ValueError("path: segments do not join with a continuous tangent")

    def _check_self_intersection(self) -> None:
        """Check that a polyline approximation does not cross itself away from neighbours."""
        if len(self.segments) == 1:
            return  # a straight piece or an arc of at most one turn never crosses itself
        step = min(0.02, self.length / 400.0)
        s = np.linspace(0.0, self.length, max(int(self.length / step) + 1, 8))
        x, y = self.points(s)
        ax, ay, bx, by = x[:-1], y[:-1], x[1:], y[1:]
        n = len(ax)
        gap = 2  # consecutive edges share an end point: never a proper crossing
        for i in range(n):
            j = np.arange(i + gap, n)
            if self.closed:
                j = j[(j - i) < n - gap]
            if j.size == 0:
                continue
            if np.any(_crosses(ax[i], ay[i], bx[i], by[i], ax[j], ay[j], bx[j], by[j])):
                raise ValueError(f"path intersects itself (near s = {s[i]:.2f} m): the nearest "
                                 "point would be ambiguous")

    def bounding_circle(self, index: int) -> tuple[float, float, float]:
        """(x, y, radius) of a circle that contains segment ``index``."""
        g = self.segments[index]
        if g.kappa == 0.0 or g.length * abs(g.kappa) < math.pi:
            x1, y1, _ = g.end
            mx, my = g.point(0.5 * g.length)
            cx, cy = 0.5 * (g.x0 + x1), 0.5 * (g.y0 + y1)
            return cx, cy, max(0.5 * math.hypot(x1 - g.x0, y1 - g.y0),
                               math.hypot(float(mx) - cx, float(my) - cy)) * 1.0001 + 1e-9
        cx, cy = g.centre
        return cx, cy, 1.0 / abs(g.kappa)

    # --- queries --------------------------------------------------------------------------
    def points(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points at arc lengths s (wrapped on a closed path, clamped on an open one)."""
        s = np.asarray(s, dtype=float)
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        k = np.clip(np.searchsorted(self._starts, s, side="right") - 1, 0, len(self.segments) - 1)
        x, y = np.empty_like(s), np.empty_like(s)
        for i, g in enumerate(self.segments):
            m = k == i
            if np.any(m):
                x[m], y[m] = g.point(s[m] - self._starts[i])
        return x, y

    def distance_field(self, px: np.ndarray, py: np.ndarray, half_width: float,
                       view: tuple[float, float, float] | None = None) -> np.ndarray:
        """
        Unsigned distance [m] of every point to the tape's centre line, for rendering.

        The min over segments (corners and self-approach handled); at an open path's ends
        the tape stops square: beyond the end the value is at least half_width plus the
        distance past it. ``view`` = (x, y, radius): a circle containing every point; the
        segments farther than that (plus a margin) are skipped. Points far from every
        segment get a large value.
        """
        best = np.full(np.shape(px), 1e6, dtype=np.float64)
        last = len(self.segments) - 1
        for i, g in enumerate(self.segments):
            if view is not None:
                bx, by, br = self.bounding_circle(i)
                if math.hypot(bx - view[0], by - view[1]) > br + view[2] + 4.0 * half_width:
                    continue
            signed, _, along = g.project(px, py)
            d = np.abs(signed)
            if not self.closed and i == 0:
                d = np.maximum(d, half_width - along)
            if not self.closed and i == last:
                d = np.maximum(d, half_width + along - g.length)
            np.minimum(best, d, out=best)
        return best

    def nearest(self, x: float, y: float) -> PathPoint:
        """Return the nearest path point to (x, y)."""
        px, py = np.array([float(x)]), np.array([float(y)])
        best: PathPoint | None = None
        last = len(self.segments) - 1
        for i, g in enumerate(self.segments):
            signed, s, along = g.project(px, py)
            d, s, along = float(signed[0]), float(s[0]), float(along[0])
            beyond = 0.0
            if not self.closed and i == 0 and along < 0.0:
                beyond = -along
            if not self.closed and i == last and along > g.length:
                beyond = along - g.length
            if best is None or abs(d) < abs(best.distance) - 1e-12:
                qx, qy = g.point(s)
                best = PathPoint(float(self._starts[i] + s), float(qx), float(qy),
                                 float(g.heading_at(s)), g.kappa, d, beyond)
        assert best is not None
        return best

    def features(self, x: float, y: float, yaw: float,
                 mount: CameraMount = CameraMount()) -> tuple[float, float, float, PathPoint]:
        """
        Return the true image-plane rho, theta and kappa_im of the path point nearest the camera.

        For the robot pose (x, y, yaw) and the camera on ``mount`` (pointing straight down);
        also the nearest point itself.
        """
        cam_x = x + mount.d * math.cos(yaw + mount.phi)
        cam_y = y + mount.d * math.sin(yaw + mount.phi)
        p = self.nearest(cam_x, cam_y)
        return (mount.gamma * p.distance, wrap_angle(p.heading - yaw - mount.beta),
                p.kappa / mount.gamma, p)


PATH_TYPES = ("line", "arc", "waypoints")
# defaults of the simulator's path_* parameters (sim_node/config.py declares them); the
# waypoints are config/track.yaml's oval: 3 m straights and 1 m bends
PATH_DEFAULTS = {
    "path_type": "line",
    "path_circle_center": [0.0, 0.0],
    "path_circle_radius": 1.0,
    "path_arc_start": 0.0,
    "path_arc_angle": 2.0 * math.pi,
    "path_waypoints": [-2.5, -1.0, 2.5, -1.0, 2.5, 1.0, -2.5, 1.0],
    "path_fillet_radius": 1.0,
    "path_closed": True,
}


def path_from_parameters(v) -> "Path | None":
    """
    Build the curved path of the simulator's path_* parameters; None for path_type line.

    ``v`` maps path_type, path_circle_center, path_circle_radius, path_arc_start,
    path_arc_angle, path_waypoints, path_fillet_radius and path_closed (the sim_node
    parameters, docs/simulator.md). ValueError naming the field for an invalid path.
    """
    v = {**PATH_DEFAULTS, **{k: v[k] for k in PATH_DEFAULTS if k in v}}
    kind = v["path_type"]
    if kind == "arc":
        cx, cy = v["path_circle_center"]
        return Path.arc(cx, cy, v["path_circle_radius"], v["path_arc_start"], v["path_arc_angle"])
    if kind == "waypoints":
        return Path.from_waypoints(v["path_waypoints"], v["path_fillet_radius"],
                                   v["path_closed"])
    if kind != "line":
        raise ValueError(f"path_type must be one of {PATH_TYPES}, got {kind!r}")
    return None


def _merge_arcs(segments: list[Segment]) -> list[Segment]:
    """Consecutive fillets of the same curvature as one arc (an oval's two quarter circles)."""
    merged: list[Segment] = []
    for g in segments:
        last = merged[-1] if merged else None
        if last is not None and g.kappa != 0.0 and g.kappa == last.kappa:
            merged[-1] = Segment(last.x0, last.y0, last.heading, last.length + g.length,
                                 last.kappa)
        else:
            merged.append(g)
    return merged


def _finite(**groups) -> None:
    for name, values in groups.items():
        vals = values if isinstance(values, (tuple, list)) else (values,)
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f"{name} must be finite, got {values}")


def _crosses(ax, ay, bx, by, cx, cy, dx, dy) -> np.ndarray:
    """Proper intersection of segment AB with each segment CD (arrays for C, D)."""
    def orient(px, py, qx, qy, rx, ry):
        return (qx - px) * (ry - py) - (qy - py) * (rx - px)
    o1 = orient(ax, ay, bx, by, cx, cy)
    o2 = orient(ax, ay, bx, by, dx, dy)
    o3 = orient(cx, cy, dx, dy, ax, ay)
    o4 = orient(cx, cy, dx, dy, bx, by)
    return (o1 * o2 < 0.0) & (o3 * o4 < 0.0)
