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
- :meth:`Path.from_waypoints`: a polyline whose corners are rounded by fillets, one radius
  for all corners or one per corner, each optionally entered and left through clothoid
  transitions (curvature linear in arc length), open or closed (a rectangle of width 2R with
  fillets R is an oval of two straights and two half circles);
- :meth:`Path.from_pieces`: a chain of straights, arcs and clothoids from a start pose;
- :meth:`Path.from_svg`: SVG path data (M, L, H, V, A, C, Q, Z; y flipped to point up).

A clothoid is stored as ``CLOTHOID_STEPS`` (or more) arcs of stepped curvature with the
clothoid's exact total turn, so every segment stays a line or an arc. A path may cross itself
(a figure-eight, a crossing of a track): :attr:`Path.crossings` lists where, and
:meth:`Path.nearest_in` finds the nearest point within a window of arc length, which keeps a
follower on its branch. Sharp corners (a tangent jump) are allowed only when asked for
(``sharp_corners``, SVG path data).

Invalid input raises ValueError naming the field: fewer than two waypoints, NaN, a fillet
that does not fit in its segments, a corner without a fillet.

Conventions (docs/conventions.md, docs/curved_paths.md): the signed cross-track distance of a
point is positive when the path lies to its left (seen along the travel), the same sign as
rho; the features of the nearest point are rho = gamma d, theta = psi(s) - yaw - beta and the
image-plane curvature kappa / gamma.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .camera import CameraMount, wrap_angle

# geometric tolerance [m] of the fillet fit and the closure checks
TOLERANCE = 1e-9
CLOTHOID_STEP = 0.02  # [m] longest arc of a clothoid's stepped-curvature approximation
CLOTHOID_STEPS = 8    # fewest arcs per clothoid
CURVE_STEP = 0.05     # [m] chord of the arc spline through SVG Bezier curves and ellipses
FAR_FIELD = 1e6       # [m] distance field value where no segment is near
FIELD_CHUNK = 1 << 18  # point-segment pairs evaluated at once by Path.distance_field
CHAIN = 8             # consecutive segments culled together first by the distance field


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

    def __init__(self, segments: Sequence[Segment], closed: bool,
                 sharp_corners: bool = False) -> None:
        if not segments:
            raise ValueError("path: no segment")
        self.segments = tuple(segments)
        self.closed = bool(closed)
        self.sharp_corners = bool(sharp_corners)
        self._starts = np.concatenate(([0.0], np.cumsum([g.length for g in self.segments])))
        self._check_continuity()
        self._crossings: tuple[tuple[float, float], ...] | None = None
        self._segment_table: _SegmentTable | None = None

    @property
    def starts(self) -> np.ndarray:
        """Arc length [m] at the start of every segment, and the total length last."""
        return self._starts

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
    def from_waypoints(cls, points: Sequence[float] | np.ndarray,
                       fillet_radius: float | Sequence[float], closed: bool,
                       transition: float | Sequence[float] = 0.0) -> "Path":
        """
        Polyline through the waypoints with every corner rounded by a fillet arc.

        ``points``: N x 2 or a flat [x0, y0, x1, y1, ...]; travelled in the given order. A
        closed path also joins the last point to the first and rounds that corner too.
        ``fillet_radius`` and ``transition`` (the length [m] of the clothoid that enters and
        of the one that leaves each fillet; 0 = none): one value for every corner, or one per
        corner in travel order (corners 1 .. N-2 of an open path, 0 .. N-1 of a closed one).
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
        if closed and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]  # the closing point repeated
        n = len(pts)
        corners = list(range(n) if closed else range(1, n - 1))
        radii = _per_corner("path_fillet_radius", fillet_radius, len(corners))
        spirals = _per_corner("path_transition", transition, len(corners))
        radius_of = dict(zip(corners, radii))
        spiral_of = dict(zip(corners, spirals))
        edges = (np.roll(pts, -1, axis=0) - pts) if closed else np.diff(pts, axis=0)
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        if np.any(lengths <= TOLERANCE):
            k = int(np.argmax(lengths <= TOLERANCE))
            raise ValueError(f"path_waypoints: points {k} and {(k + 1) % n} coincide")
        headings = np.arctan2(edges[:, 1], edges[:, 0])
        n_edges = len(edges)
        # corner i sits at waypoint i between edge i-1 and edge i
        turn = {}
        cut = np.zeros((n_edges, 2))  # tangent length taken from each edge's start and end
        for i in corners:
            a = wrap_angle(headings[i % n_edges] - headings[i - 1])
            if abs(abs(a) - math.pi) < 1e-9:
                raise ValueError(f"path_waypoints: the path turns back on itself at point {i}")
            pieces, t = _corner(a, radius_of[i], spiral_of[i], i)
            turn[i] = (a, t, pieces)
            cut[i - 1, 1] = t
            cut[i % n_edges, 0] = t
        for k in range(n_edges):
            if cut[k].sum() > lengths[k] * (1.0 + 1e-9) + TOLERANCE:
                name = "path_fillet_radius"
                raise ValueError(
                    f"{name} {_radius_text(radius_of, k, n, closed)} m is too large for the "
                    f"segment from point {k} to point {(k + 1) % n} ({lengths[k]:.3g} m long, "
                    f"fillets need {cut[k].sum():.3g} m)")
        segments: list[Segment] = []
        for k in range(n_edges):
            x0, y0 = pts[k] + (edges[k] / lengths[k]) * cut[k, 0]
            straight = lengths[k] - cut[k].sum()
            if straight > TOLERANCE:
                segments.append(Segment(float(x0), float(y0), float(headings[k]),
                                        float(straight), 0.0))
            end = (k + 1) % n if closed else k + 1
            if end in turn and turn[end][0] != 0.0 and radius_of[end] > 0.0:
                a, t, pieces = turn[end]
                sx, sy = pts[end] - (edges[k] / lengths[k]) * t
                segments.extend(_chain(float(sx), float(sy), float(headings[k]), pieces))
        segments = _merge_arcs(segments)
        if any(a != 0.0 and radius_of[i] == 0.0 for i, (a, _, _) in turn.items()):
            raise ValueError("path_fillet_radius must be > 0: the waypoints have corners, "
                             "where the tangent would jump")
        return cls(segments, closed=closed)

    @classmethod
    def from_pieces(cls, x: float, y: float, heading: float,
                    pieces: Sequence[tuple[float, float, float]], closed: bool = False) -> "Path":
        """
        Chain of pieces (length [m], curvature at its start, curvature at its end [1/m]).

        From the pose (x, y, heading); a piece whose two curvatures are equal is a straight
        (0) or an arc, else a clothoid. A closed chain must end where it started.
        """
        _finite(path_start=(x, y, heading))
        for i, (length, k0, k1) in enumerate(pieces):
            _finite(**{f"pieces[{i}]": (length, k0, k1)})
            if not length > 0.0:
                raise ValueError(f"pieces[{i}]: length must be > 0, got {length}")
        segments = _chain(float(x), float(y), float(heading),
                          [(float(a), float(b), float(c)) for a, b, c in pieces])
        return cls(_merge_arcs(segments), closed=closed)

    @classmethod
    def from_svg(cls, data: str, scale: float = 1.0) -> "Path":
        """
        Path of SVG path data ``d`` (one subpath), ``scale`` metres per SVG unit.

        Commands M L H V A C Q Z, absolute or relative; SVG's y points down, so it is flipped
        (a drawing's left turn is the path's left turn). Circular arcs (rx = ry) stay exact
        arcs; Bezier curves and elliptical arcs become an arc spline through points about
        ``CURVE_STEP`` apart. Where the tangent jumps the tape has a sharp corner; Z closes it.
        """
        from .svg import svg_primitives

        if not (math.isfinite(scale) and scale > 0.0):
            raise ValueError(f"scale must be > 0, got {scale}")
        prims, closed = svg_primitives(data)
        segments: list[Segment] = []
        for prim in prims:
            segments.extend(_primitive_segments(prim, scale))
        if not segments:
            raise ValueError("svg: the path data draws nothing")
        return cls(_merge_arcs(segments), closed=closed, sharp_corners=True)

    # --- checks ---------------------------------------------------------------------------
    def _check_continuity(self) -> None:
        pairs = list(zip(self.segments[:-1], self.segments[1:]))
        if self.closed:
            pairs.append((self.segments[-1], self.segments[0]))
        for a, b in pairs:
            x, y, h = a.end
            if math.hypot(x - b.x0, y - b.y0) > 1e-6:
                raise ValueError("path: segments do not join")
            if not self.sharp_corners and abs(wrap_angle(h - b.heading)) > 1e-6:
                raise ValueError("path: segments do not join with a continuous tangent")

    @property
    def crossings(self) -> tuple[tuple[float, float], ...]:
        """
        Return the arc lengths (s1, s2), s1 < s2, of every place where the path crosses itself.

        From a polyline sampled every <= 2 cm, checked twice with samples shifted by a third
        of a step, so that a crossing on a sample (a figure-eight that starts at its
        crossing) is found too. Accurate to about one step.
        """
        if self._crossings is None:
            found: list[tuple[float, float]] = []
            if len(self.segments) > 1:  # one line or arc of at most one turn never crosses
                step = min(0.02, self.length / 400.0)
                n = max(int(self.length / step) + 1, 8)
                for shift in (0.0, 1.0 / 3.0):
                    s = np.linspace(0.0, self.length, n) + shift * self.length / (n - 1)
                    if not self.closed:
                        s = np.clip(s, 0.0, self.length)
                    for pair in self._polyline_crossings(s):
                        if all(abs(pair[0] - a) + abs(pair[1] - b) > 4 * step
                               for a, b in found):
                            found.append(pair)
            self._crossings = tuple(sorted(found))
        return self._crossings

    def _polyline_crossings(self, s: np.ndarray) -> list[tuple[float, float]]:
        x, y = self.points(s)
        ax, ay, bx, by = x[:-1], y[:-1], x[1:], y[1:]
        n = len(ax)
        gap = 2  # consecutive edges share an end point: never a proper crossing
        out = []
        for i in range(n):
            j = np.arange(i + gap, n)
            if self.closed:
                j = j[(j - i) < n - gap]
            if j.size == 0:
                continue
            hit = _crosses(ax[i], ay[i], bx[i], by[i], ax[j], ay[j], bx[j], by[j])
            out.extend((float(s[i]) % self.length if self.closed else float(s[i]),
                        float(s[k]) % self.length if self.closed else float(s[k]))
                       for k in j[hit])
        return [tuple(sorted(p)) for p in out]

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
                       view: tuple[float, float, float] | None = None,
                       gaps: Sequence[tuple[float, float]] = (),
                       below: float | None = None) -> np.ndarray:
        """
        Unsigned distance [m] of every point to the tape's centre line, for rendering.

        The min over segments (corners and self-approach handled); at an open path's ends
        the tape stops square: beyond the end the value is at least half_width plus the
        distance past it. ``view`` = (x, y, radius): a circle containing every point; the
        segments farther than that (plus a margin) are skipped. Points far from every
        segment get a large value. ``gaps``: intervals (s0, s1) of arc length without tape
        (square ends as at an open end; on a closed path s is taken modulo its length).

        Evaluated on all points and segments at once; a segment is evaluated at a point only
        where its bounding circle could hold the nearest (the result is the same min).
        ``below``: only values under it are needed; the value is then exact where it is under
        ``below`` and at least ``below`` elsewhere (``FAR_FIELD`` where no segment is near;
        ``view`` is then not needed); :meth:`block_distance_field` does it for groups of
        points.
        """
        px, py = np.asarray(px, dtype=float), np.asarray(py, dtype=float)
        intervals = self.gap_intervals(gaps)
        table = self._table
        keep = np.arange(len(self.segments))
        if view is not None:
            keep = keep[np.hypot(table.bx - view[0], table.by - view[1])
                        <= table.br + view[2] + 4.0 * half_width]
        if below is not None:  # every point a group of one
            flat_x, flat_y = px.reshape(-1, 1), py.reshape(-1, 1)
            return self._field_below(
                flat_x[:, 0], flat_y[:, 0], np.zeros(flat_x.shape[0]),
                lambda rows: (flat_x[rows], flat_y[rows]), flat_x.shape, half_width,
                intervals, float(below)).reshape(px.shape)
        shape = px.shape
        px, py = px.ravel(), py.ravel()
        best = np.full(px.shape, FAR_FIELD, dtype=np.float64)
        if keep.size == 0 or px.size == 0:
            return best.reshape(shape)
        if keep.size == 1:
            index = np.full(px.size, keep[0], dtype=np.intp)
            d = self.pair_distance(index, px, py, half_width, intervals)
            return np.minimum(best, d, out=best).reshape(shape)
        chunk = max(1, FIELD_CHUNK // keep.size)
        for lo in range(0, px.size, chunk):
            qx, qy = px[lo:lo + chunk], py[lo:lo + chunk]
            # lower bound of every segment's value: the distance to its bounding circle
            bound = np.hypot(qx[:, None] - table.bx[keep], qy[:, None] - table.by[keep]) \
                - table.br[keep]
            first = keep[np.argmin(bound, axis=1)]
            limit = self.pair_distance(first, qx, qy, half_width, intervals)
            pick, col = np.nonzero(bound <= limit[:, None] + TOLERANCE)
            values = np.full(bound.shape, np.inf)
            values[pick, col] = self.pair_distance(keep[col], qx[pick], qy[pick], half_width,
                                                   intervals)
            np.minimum(best[lo:lo + chunk], values.min(axis=1), out=best[lo:lo + chunk])
        return best.reshape(shape)

    def block_distance_field(self, px: np.ndarray, py: np.ndarray,
                             centres: tuple[np.ndarray, np.ndarray, np.ndarray],
                             pose: tuple[float, float, float], half_width: float, below: float,
                             gaps: Sequence[tuple[float, float]] = (), far: float = FAR_FIELD,
                             dtype: type = np.float64) -> np.ndarray:
        """
        :meth:`distance_field` with ``below`` of G groups of K points (G x K) in a moving frame.

        ``px``, ``py`` and ``centres`` = (x, y, radius) of a circle around each group are in
        a frame at ``pose`` = (x, y, yaw) in the world (a camera's pixel blocks); only the
        groups a segment can reach are placed in the world. Values are capped at ``far``
        (and are ``far`` where no segment is near), returned as ``dtype``.
        """
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        lx, ly, radius = centres
        gx, gy = x + c * lx - s * ly, y + s * lx + c * ly

        def place(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            qx, qy = px[rows], py[rows]
            return x + c * qx - s * qy, y + s * qx + c * qy

        return self._field_below(gx, gy, radius, place, px.shape, half_width,
                                 self.gap_intervals(gaps), float(below), far, dtype)

    def _field_below(self, gx: np.ndarray, gy: np.ndarray, radius: np.ndarray,
                     place: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                     shape: tuple[int, int], half_width: float,
                     intervals: list[tuple[float, float]], below: float,
                     far: float = FAR_FIELD, dtype: type = np.float64) -> np.ndarray:
        """
        Compute :meth:`distance_field` exact under ``below`` for groups of points (G x K).

        The groups lie in circles (gx, gy, radius) in the world; ``place(rows)`` gives the
        world coordinates of those groups' points (len(rows) x K).
        """
        out = np.full(shape, far, dtype=dtype)
        if out.size == 0:
            return out
        t = self._table
        # groups a segment can reach: by its chain's bounding circle, its own, then by the
        # distance of the group's centre (squared distances: no square roots)
        reach = radius + (below + TOLERANCE)
        group, chain = np.nonzero((gx[:, None] - t.chain_x) ** 2 + (gy[:, None] - t.chain_y) ** 2
                                  <= (reach[:, None] + t.chain_r) ** 2)
        size = t.chain_size[chain]
        group = np.repeat(group, size)
        index = np.repeat(t.chain_first[chain] - np.cumsum(size) + size, size) \
            + np.arange(group.size)
        near = (gx[group] - t.bx[index]) ** 2 + (gy[group] - t.by[index]) ** 2 \
            <= (reach[group] + t.br[index]) ** 2
        group, index = group[near], index[near]
        near = self.pair_project(index, gx[group], gy[group], signed=False)[0] <= reach[group]
        group, index = group[near], index[near]
        if group.size == 0:
            return out
        # the pairs come sorted by group: one min per group over its segments
        starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
        rows = group[starts]
        qx, qy = place(rows)
        k = shape[1]
        member = np.tile(np.arange(k), group.size)
        where = np.repeat(np.searchsorted(rows, group), k) * k + member
        values = self.pair_distance(np.repeat(index, k), qx.ravel()[where], qy.ravel()[where],
                                    half_width, intervals).reshape(-1, k)
        out[rows] = np.minimum(np.minimum.reduceat(values, starts, axis=0), far)
        return out

    def segment_distance(self, i: int, px: np.ndarray, py: np.ndarray, half_width: float,
                         intervals: Sequence[tuple[float, float]] = ()) -> np.ndarray:
        """Segment ``i``'s part of :meth:`distance_field` (``intervals``: its gaps, split)."""
        px, py = np.asarray(px, dtype=float), np.asarray(py, dtype=float)
        index = np.full(px.size, i, dtype=np.intp)
        return self.pair_distance(index, px.ravel(), py.ravel(), half_width,
                                  intervals).reshape(px.shape)

    def pair_distance(self, index: np.ndarray, px: np.ndarray, py: np.ndarray,
                      half_width: float,
                      intervals: Sequence[tuple[float, float]] = ()) -> np.ndarray:
        """
        Segment ``index[k]``'s part of :meth:`distance_field` at point k (1-D arrays).

        The unsigned distance, raised at an open path's square ends and in the gaps
        ``intervals`` (:meth:`gap_intervals`).
        """
        t = self._table
        d, _, along = self.pair_project(index, px, py, signed=False)
        length = t.length[index]
        if not self.closed:
            last = len(self.segments) - 1
            d = np.where(index == 0, np.maximum(d, half_width - along), d)
            d = np.where(index == last, np.maximum(d, half_width + along - length), d)
        if intervals:
            start = t.start[index]
            s = start + along
            end = start + length
            for a, b in intervals:
                near = ~((b < start - 4.0 * half_width) | (a > end + 4.0 * half_width))
                inside = near & (s > a) & (s < b)
                d = np.where(inside, np.maximum(d, half_width + np.minimum(s - a, b - s)), d)
        return d

    def pair_project(self, index: np.ndarray, px: np.ndarray, py: np.ndarray,
                     signed: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        :meth:`Segment.project` of point k on segment ``index[k]`` (1-D arrays).

        With ``signed`` False the distance is unsigned (cheaper).
        """
        t = self._table
        signed_ = signed
        index = np.asarray(index, dtype=np.intp)
        signed, s, along = (np.empty(index.shape) for _ in range(3))
        arc = t.arc[index]
        for mask, kernel in ((~arc, _project_lines), (arc, _project_arcs)):
            if mask.all():
                signed, s, along = kernel(t, index, px, py, signed=signed_)
            elif mask.any():
                signed[mask], s[mask], along[mask] = kernel(t, index[mask], px[mask], py[mask],
                                                            signed=signed_)
        return signed, s, along

    @property
    def _table(self) -> "_SegmentTable":
        if self._segment_table is None:
            self._segment_table = _SegmentTable(self)
        return self._segment_table

    def gap_intervals(self, gaps: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
        """Gaps as intervals of the path's own arc length (a closed path's wrap split)."""
        out: list[tuple[float, float]] = []
        length = self.length
        for a, b in gaps:
            if self.closed:
                a = a % length
                b = a + (b - a) % length if (b - a) % length else a
                out.append((a, b))
                if b > length:  # wraps past the start: also as seen from the start
                    out.append((a - length, b - length))
            else:
                out.append((a, b))
        return out

    def nearest_in(self, x: float, y: float, s_lo: float, s_hi: float) -> PathPoint:
        """
        Return the nearest point to (x, y) among those with arc length in [s_lo, s_hi].

        On a closed path the window is taken modulo the length (at most one lap); on an open
        one it is clipped to the path, and ``beyond_end`` says how far past an end the point
        is when the window holds that end. Keeps a follower on its branch at a crossing.
        """
        length = self.length
        if self.closed:
            if s_hi - s_lo >= length:
                return self.nearest(x, y)
            shift = math.floor(s_lo / length) * length
            windows = [(s_lo - shift, s_hi - shift)]
            if windows[0][1] > length:
                windows.append((0.0, windows[0][1] - length))
        else:
            windows = [(max(s_lo, 0.0), min(s_hi, length))]
        px, py = np.array([float(x)]), np.array([float(y)])
        best: PathPoint | None = None
        last = len(self.segments) - 1
        for lo, hi in windows:
            for i, g in enumerate(self.segments):
                a = max(lo, self._starts[i]) - self._starts[i]
                b = min(hi, self._starts[i + 1]) - self._starts[i]
                if b < a:
                    continue
                sx, sy = g.point(a)
                sub = Segment(float(sx), float(sy), float(g.heading_at(a)), max(b - a, 1e-12),
                              g.kappa)
                signed, s, along = sub.project(px, py)
                d, s, along = float(signed[0]), float(s[0]), float(along[0])
                beyond = 0.0
                if not self.closed and i == 0 and a == 0.0 and along < 0.0:
                    beyond = -along
                if not self.closed and i == last and b >= g.length and along > sub.length:
                    beyond = along - sub.length
                if best is None or abs(d) < abs(best.distance) - 1e-12:
                    qx, qy = sub.point(s)
                    best = PathPoint(float(self._starts[i] + a + s), float(qx), float(qy),
                                     float(sub.heading_at(s)), g.kappa, d, beyond)
        if best is None:
            raise ValueError(f"nearest_in: the window [{s_lo}, {s_hi}] misses the path")
        return best

    def nearest_aligned(self, x: float, y: float, yaw: float, tolerance: float) -> PathPoint:
        """
        Return the nearest point whose tangent is best aligned with ``yaw``.

        Among the nearest points of every segment within ``tolerance`` [m] of the nearest
        distance: at a crossing, the branch the robot heads along.
        """
        candidates = self._projections(x, y)
        nearest = min(abs(c[1]) for c in candidates)
        close = [c for c in candidates if abs(c[1]) <= nearest + tolerance]
        return self._path_point(*max(close, key=lambda c: (math.cos(
            self.segments[c[0]].heading_at(c[2]) - yaw), -abs(c[1]))))

    def _projections(self, x: float, y: float) -> list[tuple[int, float, float, float]]:
        """(segment, signed distance, s on it, distance beyond an open end) for each segment."""
        n = len(self.segments)
        signed, s, along = self.pair_project(np.arange(n), np.full(n, float(x)),
                                             np.full(n, float(y)))
        beyond = np.zeros(n)
        if not self.closed:
            if along[0] < 0.0:
                beyond[0] = -along[0]
            if along[-1] > self._table.length[-1]:
                beyond[-1] = along[-1] - self._table.length[-1]
        return list(zip(range(n), signed.tolist(), s.tolist(), beyond.tolist()))

    def _path_point(self, i: int, d: float, s: float, beyond: float) -> PathPoint:
        g = self.segments[i]
        qx, qy = g.point(s)
        return PathPoint(float(self._starts[i] + s), float(qx), float(qy),
                         float(g.heading_at(s)), g.kappa, d, beyond)

    def nearest(self, x: float, y: float) -> PathPoint:
        """Return the nearest path point to (x, y)."""
        best = None
        for candidate in self._projections(x, y):  # the first of equally near ones
            if best is None or abs(candidate[1]) < abs(best[1]) - 1e-12:
                best = candidate
        assert best is not None
        return self._path_point(*best)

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


class _SegmentTable:
    """A path's segments as arrays, for :meth:`Path.pair_project` (the same arithmetic)."""

    def __init__(self, path: Path) -> None:
        segs = path.segments
        self.x0 = np.array([g.x0 for g in segs])
        self.y0 = np.array([g.y0 for g in segs])
        self.heading = np.array([g.heading for g in segs])
        self.cos = np.array([math.cos(g.heading) for g in segs])
        self.sin = np.array([math.sin(g.heading) for g in segs])
        self.length = np.array([g.length for g in segs])
        self.kappa = np.array([g.kappa for g in segs])
        self.arc = self.kappa != 0.0
        self.start = np.asarray(path.starts[:-1], dtype=float)
        centres = [g.centre if g.kappa != 0.0 else (0.0, 0.0) for g in segs]
        self.cx = np.array([c[0] for c in centres])
        self.cy = np.array([c[1] for c in centres])
        self.r = np.array([1.0 / abs(g.kappa) if g.kappa != 0.0 else 1.0 for g in segs])
        self.u0x = (self.x0 - self.cx) / self.r
        self.u0y = (self.y0 - self.cy) / self.r
        self.sign = np.where(self.kappa > 0.0, 1.0, -1.0)
        self.span = self.length / self.r
        circles = [path.bounding_circle(i) for i in range(len(segs))]
        self.bx = np.array([c[0] for c in circles])
        self.by = np.array([c[1] for c in circles])
        self.br = np.array([c[2] for c in circles])
        # runs of CHAIN consecutive segments and a circle around each (a coarse cull first)
        first = np.arange(0, len(segs), CHAIN)
        self.chain_first = first
        self.chain_size = np.minimum(first + CHAIN, len(segs)) - first
        self.chain_x = np.array([self.bx[a:a + CHAIN].mean() for a in first])
        self.chain_y = np.array([self.by[a:a + CHAIN].mean() for a in first])
        self.chain_r = np.array([
            np.max(np.hypot(self.bx[a:a + CHAIN] - x, self.by[a:a + CHAIN] - y)
                   + self.br[a:a + CHAIN])
            for a, x, y in zip(first, self.chain_x, self.chain_y)]) * 1.0001 + 1e-9


def _project_lines(t: _SegmentTable, i: np.ndarray, px: np.ndarray, py: np.ndarray,
                   signed: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment.project of straight segments ``i`` (one per point); unsigned if not ``signed``."""
    c, sn, x0, y0 = t.cos[i], t.sin[i], t.x0[i], t.y0[i]
    dx, dy = px - x0, py - y0
    along = c * dx + sn * dy
    s = np.clip(along, 0.0, t.length[i])
    qx, qy = x0 + c * s, y0 + sn * s
    dist = np.hypot(qx - px, qy - py)
    if not signed:
        return dist, s, along
    lateral = -sn * (qx - px) + c * (qy - py)
    return np.where(lateral >= 0.0, dist, -dist), s, along


def _project_arcs(t: _SegmentTable, i: np.ndarray, px: np.ndarray, py: np.ndarray,
                  signed: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment.project of arcs ``i`` (one per point); unsigned if not ``signed``."""
    r, kappa, length = t.r[i], t.kappa[i], t.length[i]
    rx, ry = px - t.cx[i], py - t.cy[i]
    u0x, u0y = t.u0x[i], t.u0y[i]
    ang = np.arctan2(t.sign[i] * (u0x * ry - u0y * rx), u0x * rx + u0y * ry)
    half_span = 0.5 * t.span[i]
    ang = np.mod(ang - half_span + math.pi, 2.0 * math.pi) - math.pi + half_span
    along = ang * r
    s = np.clip(along, 0.0, length)
    c, sn = t.cos[i], t.sin[i]
    a = np.sin(kappa * s) / kappa
    b = (1.0 - np.cos(kappa * s)) / kappa
    qx, qy = t.x0[i] + c * a - sn * b, t.y0[i] + sn * a + c * b
    ex, ey = qx - px, qy - py
    dist = np.hypot(ex, ey)
    if not signed:
        return dist, s, along
    # inside the circle the path is on the right for kappa > 0 (Segment.project)
    left = (np.hypot(rx, ry) < r) != (kappa > 0.0)
    on_arc = (along >= 0.0) & (along <= length)
    h = t.heading[i] + kappa * s
    lateral = -np.sin(h) * ex + np.cos(h) * ey
    left = np.where(on_arc, left, lateral >= 0.0)
    return np.where(left, dist, -dist), s, along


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


def _per_corner(name: str, value, corners: int) -> list[float]:
    """One value per corner from a scalar or a per-corner list; ValueError naming ``name``."""
    values = [float(value)] * corners if np.ndim(value) == 0 else [float(v) for v in value]
    if len(values) != corners:
        raise ValueError(f"{name} needs one value or one per corner ({corners}), "
                         f"got {len(values)}")
    if not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise ValueError(f"{name} must be >= 0, got {value}")
    return values


def _radius_text(radius_of: dict, edge: int, n: int, closed: bool) -> str:
    """Radius (or the two radii) of the corners at an edge's ends, for a message."""
    ends = [c for c in (edge, (edge + 1) % n if closed else edge + 1) if c in radius_of]
    values = sorted({radius_of[c] for c in ends})
    return " and ".join(f"{v:g}" for v in values)


def _corner(turn: float, radius: float, spiral: float,
            index: int) -> tuple[list[tuple[float, float, float]], float]:
    """
    Pieces (length, kappa0, kappa1) of a corner turning by ``turn`` and its tangent length.

    A fillet of ``radius``, entered and left through clothoids of length ``spiral``; the
    tangent length is how far before (and after) the polyline's corner the pieces start (end).
    """
    sign = 1.0 if turn > 0.0 else -1.0
    if radius == 0.0 or turn == 0.0:
        return [], 0.0
    if spiral == 0.0:
        tangent = radius * math.tan(abs(turn) / 2.0)
        return [(abs(turn) * radius, sign / radius, sign / radius)], tangent
    arc = abs(turn) - spiral / radius  # the two clothoids each turn by spiral / (2 radius)
    if arc < -1e-12:
        raise ValueError(f"path_transition {spiral:g} m at point {index} is too long for its "
                         f"{math.degrees(abs(turn)):.3g} deg turn with radius {radius:g} m "
                         f"(at most {abs(turn) * radius:.3g} m)")
    k = sign / radius
    pieces = [(spiral, 0.0, k)]
    if arc * radius > TOLERANCE:
        pieces.append((arc * radius, k, k))
    pieces.append((spiral, k, 0.0))
    segs = _chain(0.0, 0.0, 0.0, pieces)
    ex, ey, _ = segs[-1].end
    u = -ey / math.sin(turn)  # the outgoing tangent line meets the incoming one (y = 0) here
    return pieces, ex + u * math.cos(turn)


def _chain(x: float, y: float, heading: float,
           pieces: Sequence[tuple[float, float, float]]) -> list[Segment]:
    """Segments of pieces (length, kappa0, kappa1) chained from a pose; clothoids as arcs."""
    out: list[Segment] = []
    for length, k0, k1 in pieces:
        if k0 == k1:
            steps = 1
        else:
            steps = max(CLOTHOID_STEPS, int(math.ceil(length / CLOTHOID_STEP)))
        for j in range(steps):
            kappa = k0 if steps == 1 else k0 + (k1 - k0) * (j + 0.5) / steps
            g = Segment(x, y, heading, length / steps, kappa)
            out.append(g)
            x, y, heading = g.end
    return out


def _primitive_segments(prim: tuple, scale: float) -> list[Segment]:
    """Segments of one SVG primitive (svg.svg_primitives), scaled, with y flipped."""
    kind, pts = prim[0], [(scale * px, -scale * py) for px, py in prim[1]]
    if kind == "line":
        (x0, y0), (x1, y1) = pts
        length = math.hypot(x1 - x0, y1 - y0)
        if length <= TOLERANCE:
            return []
        return [Segment(x0, y0, math.atan2(y1 - y0, x1 - x0), length, 0.0)]
    if kind == "circle":  # (start, end, centre) and the sweep sign in SVG coordinates
        (x0, y0), (x1, y1), (cx, cy) = pts
        sweep = -prim[2]  # the flip turns clockwise into counter-clockwise
        r = math.hypot(x0 - cx, y0 - cy)
        a0 = math.atan2(y0 - cy, x0 - cx)
        span = abs(prim[3])
        sign = 1.0 if sweep > 0 else -1.0
        return [Segment(x0, y0, a0 + sign * 0.5 * math.pi, span * r, sign / r)]
    # a sampled curve: an arc spline from the exact start tangent through the samples
    xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    chord = np.hypot(np.diff(xs), np.diff(ys))
    keep = np.concatenate(([True], np.cumsum(chord) > 0))
    xs, ys = xs[keep], ys[keep]
    total = float(np.sum(np.hypot(np.diff(xs), np.diff(ys))))
    if total <= TOLERANCE:
        return []
    n = max(2, int(math.ceil(total / CURVE_STEP)))
    t = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(xs), np.diff(ys))))) / total
    u = np.linspace(0.0, 1.0, n + 1)
    sx, sy = np.interp(u, t, xs), np.interp(u, t, ys)
    heading = math.atan2(ys[1] - ys[0], xs[1] - xs[0])
    out = []
    for i in range(n):
        dx, dy = sx[i + 1] - sx[i], sy[i + 1] - sy[i]
        c = math.hypot(dx, dy)
        phi = wrap_angle(math.atan2(dy, dx) - heading)
        kappa = 2.0 * math.sin(phi) / c
        length = c if abs(phi) < 1e-12 else c * phi / math.sin(phi)
        g = Segment(float(sx[i]), float(sy[i]), heading, length, 0.0 if abs(phi) < 1e-12
                    else kappa)
        out.append(g)
        heading = g.end[2]
    return out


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
