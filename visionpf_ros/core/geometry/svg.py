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
SVG path data (the ``d`` attribute) to drawing primitives, for ``Path.from_svg`` (no rclpy).

Commands M L H V A C Q Z, absolute (upper case) or relative (lower case), implicit repeats
included; one subpath (a second M after drawing is refused). Primitives, in SVG coordinates:
``("line", [p0, p1])``, ``("circle", [p0, p1, centre], sweep, span)`` for an arc with
rx = ry (sweep +1: SVG's positive-angle direction; span [rad]) and ``("curve", points)`` for a
Bezier curve or an elliptical arc sampled densely.
"""
from __future__ import annotations

import math
import re

import numpy as np

_TOKEN = re.compile(r"[MmLlHhVvAaCcQqZz]|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_ARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "A": 7, "C": 6, "Q": 4, "Z": 0}
SAMPLES = 200  # points per Bezier curve or elliptical arc


def svg_primitives(data: str) -> tuple[list[tuple], bool]:
    """Return (primitives, closed) of SVG path data; ValueError naming what is wrong."""
    if not isinstance(data, str) or not data.strip():
        raise ValueError("svg: empty path data")
    text = data.replace(",", " ")
    tokens = _TOKEN.findall(text)
    if re.sub(r"\s+", "", text) != "".join(tokens):
        bad = re.sub(_TOKEN, " ", text).split()
        raise ValueError(f"svg: cannot read {bad[0]!r} (commands M L H V A C Q Z and numbers)")
    prims: list[tuple] = []
    pos = start = None
    closed = False
    i, cmd = 0, None
    while i < len(tokens):
        tok = tokens[i]
        if tok.isalpha():
            cmd, i = tok, i + 1
        elif cmd is None:
            raise ValueError("svg: path data must start with M")
        if closed:
            raise ValueError("svg: nothing may follow Z (one closed subpath)")
        up = cmd.upper()
        if pos is None and up != "M":
            raise ValueError("svg: path data must start with M")
        if up == "Z":
            if pos != start:
                prims.append(("line", [pos, start]))
            closed, pos = True, start
            continue
        n = _ARGS[up]
        args = tokens[i:i + n]
        if len(args) < n or any(a.isalpha() for a in args):
            raise ValueError(f"svg: command {cmd} needs {n} numbers")
        v = [float(a) for a in args]
        i += n
        rel = cmd.islower() and pos is not None
        ox, oy = pos if rel else (0.0, 0.0)
        if up == "M":
            if prims:
                raise ValueError("svg: one subpath only (a second M after drawing)")
            pos = start = (ox + v[0], oy + v[1])
            cmd = "l" if cmd == "m" else "L"  # implicit line-tos after a move-to
            continue
        if up == "H":
            end = ((pos[0] if rel else 0.0) + v[0], pos[1])
        elif up == "V":
            end = (pos[0], (pos[1] if rel else 0.0) + v[0])
        else:
            end = (ox + v[-2], oy + v[-1])
        if up in ("L", "H", "V"):
            prims.append(("line", [pos, end]))
        elif up == "C":
            prims.append(("curve", _bezier([pos, (ox + v[0], oy + v[1]),
                                            (ox + v[2], oy + v[3]), end])))
        elif up == "Q":
            prims.append(("curve", _bezier([pos, (ox + v[0], oy + v[1]), end])))
        else:
            prims.append(_arc(pos, end, *v[:5]))
        pos = end
    return [p for p in prims if p is not None], closed


def _bezier(ctrl: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Points of the Bezier curve of the control points (Bernstein form)."""
    t = np.linspace(0.0, 1.0, SAMPLES + 1)
    n = len(ctrl) - 1
    pts = np.zeros((len(t), 2))
    for k, (px, py) in enumerate(ctrl):
        w = math.comb(n, k) * t ** k * (1.0 - t) ** (n - k)
        pts[:, 0] += w * px
        pts[:, 1] += w * py
    return [(float(x), float(y)) for x, y in pts]


def _arc(p0, p1, rx, ry, rotation_deg, large, sweep):
    """The SVG endpoint arc to a primitive (SVG 1.1 implementation notes, F.6.5)."""
    if p0 == p1:
        return None
    rx, ry = abs(rx), abs(ry)
    if rx == 0.0 or ry == 0.0:
        return ("line", [p0, p1])
    phi = math.radians(rotation_deg)
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = (p0[0] - p1[0]) / 2.0, (p0[1] - p1[1]) / 2.0
    x1, y1 = c * dx + s * dy, -s * dx + c * dy
    lam = (x1 / rx) ** 2 + (y1 / ry) ** 2
    if lam > 1.0:  # radii too small: scaled up until the arc fits
        rx, ry = rx * math.sqrt(lam), ry * math.sqrt(lam)
    num = rx * rx * ry * ry - rx * rx * y1 * y1 - ry * ry * x1 * x1
    den = rx * rx * y1 * y1 + ry * ry * x1 * x1
    coef = math.sqrt(max(num, 0.0) / den) * (-1.0 if bool(large) == bool(sweep) else 1.0)
    cx1, cy1 = coef * rx * y1 / ry, -coef * ry * x1 / rx
    cx = c * cx1 - s * cy1 + (p0[0] + p1[0]) / 2.0
    cy = s * cx1 + c * cy1 + (p0[1] + p1[1]) / 2.0
    t0 = math.atan2((y1 - cy1) / ry, (x1 - cx1) / rx)
    t1 = math.atan2((-y1 - cy1) / ry, (-x1 - cx1) / rx)
    span = t1 - t0
    if sweep and span < 0.0:
        span += 2.0 * math.pi
    elif not sweep and span > 0.0:
        span -= 2.0 * math.pi
    if abs(rx - ry) <= 1e-9 * max(rx, ry):
        return ("circle", [p0, p1, (cx, cy)], 1.0 if span > 0 else -1.0, span)
    t = t0 + span * np.linspace(0.0, 1.0, SAMPLES + 1)
    ex, ey = rx * np.cos(t), ry * np.sin(t)
    return ("curve", [(float(cx + c * a - s * b), float(cy + s * a + c * b))
                      for a, b in zip(ex, ey)])
