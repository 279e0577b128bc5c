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
World files: the floor, the tapes, the lighting, the camera's effects and the robots (no rclpy).

A world file (YAML, docs/worlds.md) is read and checked completely by :func:`load_world`
before anything starts; whatever is wrong raises :class:`WorldError`, one line naming the file,
the key path and what is wrong (``config/worlds/x.yaml: tapes[1].radius: must be >= 0, got
-1``). The result is plain frozen dataclasses: the tapes' geometry is already built
(``visionpf_ros.core.geometry.path``), relative file names are resolved against the world
file's folder. Angles in world files are in degrees; lengths in metres; colours (R, G, B) in
[0, 255].

:data:`PAPER_WORLD` is the world of the simulator's default parameters (the paper's line
y = x on today's uniform floor); ``config/worlds/paper.yaml`` writes it out.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any, Callable, Optional

import yaml

from visionpf_ros.core.geometry.camera import GroundLine
from visionpf_ros.core.geometry.path import Path

PROCEDURAL_FLOORS = ("wood", "tiles", "carpet", "concrete", "terrazzo", "vinyl")
FLOOR_TYPES = ("uniform", *PROCEDURAL_FLOORS, "image")
TAPE_TYPES = ("line", "arc", "waypoints", "pieces", "csv", "svg")
PAPER_FLOOR_RGB = (170.0, 170.0, 170.0)
PAPER_TAPE_RGB = (40.0, 40.0, 40.0)


class WorldError(ValueError):
    """A world file that cannot be used; the message is the one line to show."""


@dataclass(frozen=True)
class Floor:
    """The floor: ``uniform`` (today's smooth noise), a procedural kind, or an image."""

    type: str = "uniform"
    colour: tuple[float, float, float] = PAPER_FLOOR_RGB
    contrast: float = 25.0        # uniform: std of the texture [grey levels]
    texture_scale: float = 0.05   # uniform: blotch size [m]
    tile_size: float = 0.0        # uniform: tiles with dark joints [m]; 0 = none
    seed: int = 0                 # procedural: the floor's own random draws
    image: Optional[str] = None   # image: the file (absolute)
    metres_per_pixel: float = 0.0  # image
    origin: tuple[float, float] = (0.0, 0.0)  # image: world (x, y) of its lower-left corner


@dataclass(frozen=True)
class Tape:
    """One tape: its centre line (an infinite straight ``line`` or a ``path``) and its look."""

    name: str
    line: Optional[GroundLine]
    path: Optional[Path]
    width: float = 0.05
    colour: tuple[float, float, float] = PAPER_TAPE_RGB
    wear: float = 0.0             # 0 = new; 1 = worn through in patches
    gaps: tuple[tuple[float, float], ...] = ()  # arc-length intervals without tape [m]
    line_parameters: tuple[float, float, int] = (1.0, 0.0, 1)  # line: (a, b, direction)


@dataclass(frozen=True)
class Shadow:
    """A shadow fixed in the world: a polygon, how much light it takes, its soft edge."""

    polygon: tuple[tuple[float, float], ...]
    darkness: float = 0.4   # fraction of the light taken
    softness: float = 0.03  # [m] width of the penumbra


@dataclass(frozen=True)
class Spot:
    """A static specular highlight: a Gaussian bright spot on the floor."""

    centre: tuple[float, float]
    radius: float = 0.2       # [m] standard deviation
    intensity: float = 80.0   # [grey levels] added at its centre


@dataclass(frozen=True)
class Lighting:
    """Static light: a linear gain gradient over the world, shadows and specular spots."""

    gradient: tuple[float, float] = (0.0, 0.0)  # gain change per metre along x and y
    shadows: tuple[Shadow, ...] = ()
    spots: tuple[Spot, ...] = ()

    @property
    def is_uniform(self) -> bool:
        return self.gradient == (0.0, 0.0) and not self.shadows and not self.spots


@dataclass(frozen=True)
class CameraEffects:
    """What the camera adds: noise, blur, vignetting and the lens distortion it reports."""

    noise_sigma: float = 3.0     # [grey levels] std of the signal-independent noise
    shot_noise: float = 0.0      # [grey levels] noise variance per grey level of signal
    blur_sigma: float = 0.0      # [px] Gaussian optical blur
    motion_blur: float = 0.0     # [s] exposure: the robot's motion during it blurs the image
    vignetting: float = 0.0      # relative darkening at the image corners
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)  # plumb_bob, in CameraInfo


@dataclass(frozen=True)
class RobotStart:
    """A robot's name and start pose (yaw in radians here; degrees in the file)."""

    name: str
    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class World:
    """A checked world file."""

    source: str  # the file ("" for the built-in paper world)
    name: str
    floor: Floor
    tapes: tuple[Tape, ...]
    lighting: Lighting = field(default_factory=Lighting)
    camera_effects: CameraEffects = field(default_factory=CameraEffects)
    robots: tuple[RobotStart, ...] = (RobotStart("robot1", 0.0, -2.0, 0.0),)
    params_file: Optional[str] = None  # absolute

    @property
    def main_tape(self) -> Tape:
        """Return the first tape: the one the simulator's single-tape parameters describe."""
        return self.tapes[0]

    @property
    def is_single_tape_world(self) -> bool:
        """
        Tell whether today's renderer draws it exactly (uniform floor, one plain tape, no light).

        Then the world is the simulator's parameters and nothing more (bit-identical images).
        """
        t, e = self.main_tape, self.camera_effects
        return (self.floor.type == "uniform" and len(self.tapes) == 1 and t.wear == 0.0
                and not t.gaps and self.lighting.is_uniform and e.shot_noise == 0.0
                and e.motion_blur == 0.0 and e.vignetting == 0.0)


class _Node:
    """A mapping of the file with its key path, for messages naming the key."""

    def __init__(self, data: Any, where: str, source: str) -> None:
        self.where, self.source = where, source
        if not isinstance(data, dict):
            self.fail(f"must be a mapping of keys, got {type(data).__name__}")
        self.data = data
        self.used: set[str] = set()

    def fail(self, what: str, key: str | None = None) -> None:
        path = self.where if key is None else (f"{self.where}.{key}" if self.where else key)
        raise WorldError(f"{self.source}: {path or '(top level)'}: {what}")

    def child(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                self.fail("missing (required)", key)
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., low: float | None = None,
               high: float | None = None, above: float | None = None) -> float:
        value = self.raw(key, default)
        return _number(value, lambda w: self.fail(w, key), low, high, above)

    def integer(self, key: str, default: Any = ...) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"must be an integer, got {value!r}", key)
        return int(value)

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(f"must be true or false, got {value!r}", key)
        return value

    def text(self, key: str, default: Any = ..., choices: tuple[str, ...] = ()) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            self.fail(f"must be a string, got {value!r}", key)
        if choices and value not in choices:
            self.fail(f"must be one of {', '.join(choices)}, got {value!r}", key)
        return value

    def numbers(self, key: str, default: Any = ..., length: tuple[int, ...] = (),
                low: float | None = None, high: float | None = None) -> tuple[float, ...]:
        value = self.raw(key, default)
        if not isinstance(value, (list, tuple)):
            self.fail(f"must be a list of numbers, got {value!r}", key)
        if length and len(value) not in length:
            self.fail(f"needs {' or '.join(map(str, length))} numbers, got {len(value)}", key)
        return tuple(_number(v, lambda w, i=i: self.fail(w, f"{key}[{i}]"), low, high)
                     for i, v in enumerate(value))

    def points(self, key: str, minimum: int) -> tuple[tuple[float, float], ...]:
        value = self.raw(key)
        if not isinstance(value, (list, tuple)) or len(value) < minimum:
            self.fail(f"needs a list of at least {minimum} [x, y] points", key)
        out = []
        for i, p in enumerate(value):
            if not isinstance(p, (list, tuple)) or len(p) != 2:
                self.fail(f"must be [x, y], got {p!r}", f"{key}[{i}]")
            out.append(tuple(_number(v, lambda w, i=i: self.fail(w, f"{key}[{i}]")) for v in p))
        return tuple(out)

    def colour(self, key: str, default: tuple[float, float, float]) -> tuple[float, float, float]:
        return self.numbers(key, list(default), length=(3,), low=0.0, high=255.0)

    def file(self, key: str) -> str:
        name = self.text(key)
        path = (FilePath(self.source).parent / name).resolve()
        if not path.is_file():
            self.fail(f"file not found: {path}", key)
        return str(path)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            known = ", ".join(sorted(self.used))
            self.fail(f"unknown key (known here: {known})", str(unknown[0]))


def _number(value: Any, fail: Callable[[str], None], low: float | None = None,
            high: float | None = None, above: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        fail(f"must be finite, got {value}")
    if low is not None and value < low:
        fail(f"must be >= {low:g}, got {value:g}")
    if high is not None and value > high:
        fail(f"must be <= {high:g}, got {value:g}")
    if above is not None and not value > above:
        fail(f"must be > {above:g}, got {value:g}")
    return value


def _floor(node: _Node) -> Floor:
    kind = node.text("type", "uniform", FLOOR_TYPES)
    colour = node.colour("colour", PAPER_FLOOR_RGB)
    if kind == "uniform":
        out = Floor(kind, colour, node.number("contrast", 25.0, 0.0, 255.0),
                    node.number("texture_scale", 0.05, above=0.0),
                    node.number("tile_size", 0.0, 0.0))
    elif kind == "image":
        out = Floor(kind, colour, image=node.file("file"),
                    metres_per_pixel=node.number("metres_per_pixel", above=0.0),
                    origin=node.numbers("origin", [0.0, 0.0], length=(2,)))
    else:
        out = Floor(kind, colour, seed=node.integer("seed", 0))
    node.done()
    return out


def _tape_geometry(node: _Node, kind: str) -> tuple:
    """Build the tape's centre line; ValueErrors of the geometry name the key."""
    line_parameters = (1.0, 0.0, 1)
    if kind == "line":
        a, b = node.number("a", 1.0), node.number("b", 0.0)
        direction = node.integer("direction", 1)
        if direction not in (1, -1):
            node.fail(f"must be +1 or -1, got {direction}", "direction")
        return GroundLine.from_slope_intercept(a, b, direction), None, (a, b, direction)
    if kind == "arc":
        centre = node.numbers("centre", length=(2,))
        radius = node.number("radius", above=0.0)
        start = math.radians(node.number("start", 0.0))
        angle = math.radians(node.number("angle", 360.0, -360.0, 360.0))
        return None, _geometry(node, "angle", lambda: Path.arc(*centre, radius, start, angle)), \
            line_parameters
    if kind in ("waypoints", "csv"):
        closed = node.boolean("closed", False)
        if kind == "waypoints":
            points = node.points("points", 2)
            radius = _scalar_or_list(node, "radius", 0.0)
        else:
            points, per_point = _csv_points(node, node.file("file"))
            radius = _scalar_or_list(node, "radius", 0.0)
            if per_point is not None:  # a radius column: the corners' values
                radius = per_point[0:] if closed else per_point[1:-1]
        transition = _scalar_or_list(node, "transition", 0.0)
        flat = [c for p in points for c in p]
        return None, _geometry(node, "points", lambda: Path.from_waypoints(
            flat, radius, closed, transition)), line_parameters
    if kind == "pieces":
        start = node.numbers("start", length=(3,))
        closed = node.boolean("closed", False)
        raw = node.raw("pieces")
        if not isinstance(raw, list) or not raw:
            node.fail("needs a list of pieces (straight, arc, clothoid)", "pieces")
        pieces = [_piece(_Node(p, node.child(f"pieces[{i}]"), node.source))
                  for i, p in enumerate(raw)]
        return None, _geometry(node, "pieces", lambda: Path.from_pieces(
            start[0], start[1], math.radians(start[2]), pieces, closed)), line_parameters
    data = node.text("d")
    scale = node.number("scale", 1.0, above=0.0)
    return None, _geometry(node, "d", lambda: Path.from_svg(data, scale)), line_parameters


def _geometry(node: _Node, key: str, build: Callable[[], Path]) -> Path:
    try:
        return build()
    except ValueError as exc:
        node.fail(str(exc), key)
        raise  # unreachable


def _scalar_or_list(node: _Node, key: str, default: float):
    value = node.raw(key, default)
    if isinstance(value, (list, tuple)):
        return node.numbers(key, low=0.0)
    return _number(value, lambda w: node.fail(w, key), low=0.0)


def _piece(node: _Node) -> tuple[float, float, float]:
    kinds = [k for k in ("straight", "arc", "clothoid") if node.has(k)]
    if len(kinds) != 1:
        node.fail("needs exactly one of straight, arc, clothoid")
    kind = kinds[0]
    if kind == "straight":
        length = node.number("straight", above=0.0)
        node.done()
        return (length, 0.0, 0.0)
    sub = _Node(node.raw(kind), node.child(kind), node.source)
    node.done()
    if kind == "arc":
        radius = sub.number("radius", above=0.0)
        angle = math.radians(sub.number("angle"))  # > 0: turning left
        sub.done()
        if angle == 0.0:
            sub.fail("must not be 0", "angle")
        k = math.copysign(1.0 / radius, angle)
        return (abs(angle) * radius, k, k)
    length = sub.number("length", above=0.0)
    k0, k1 = sub.numbers("kappa", length=(2,))
    sub.done()
    return (length, k0, k1)


def _csv_points(node: _Node, path: str):
    """Points (x, y) of a CSV file and its optional third column (radius at each point)."""
    rows = []
    with open(path, newline="", encoding="utf-8") as f:
        for n, row in enumerate(csv.reader(f)):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                rows.append([float(v) for v in row])
            except ValueError:
                if rows:
                    node.fail(f"{path} line {n + 1}: not numbers: {row}", "file")
                continue  # a header line
    if len(rows) < 2 or any(len(r) not in (2, 3) for r in rows) \
            or len({len(r) for r in rows}) != 1:
        node.fail(f"{path}: needs at least 2 rows of x, y (or x, y, radius)", "file")
    points = tuple((r[0], r[1]) for r in rows)
    return points, ([r[2] for r in rows] if len(rows[0]) == 3 else None)


def _tape(node: _Node, index: int) -> Tape:
    name = node.text("name", f"tape{index + 1}")
    kind = node.text("type", choices=TAPE_TYPES)
    line, path, line_parameters = _tape_geometry(node, kind)
    width = node.number("width", 0.05, above=0.0, high=10.0)
    colour = node.colour("colour", PAPER_TAPE_RGB)
    wear = node.number("wear", 0.0, 0.0, 1.0)
    gaps = []
    for i, gap in enumerate(node.raw("gaps", [])):
        if not isinstance(gap, (list, tuple)) or len(gap) != 2:
            node.fail(f"must be [s_start, s_end], got {gap!r}", f"gaps[{i}]")
        a, b = (_number(v, lambda w, i=i: node.fail(w, f"gaps[{i}]")) for v in gap)
        if not b > a:
            node.fail(f"must have s_end > s_start, got {gap!r}", f"gaps[{i}]")
        if path is None:
            node.fail("a line tape has no gaps (its arc length has no origin)", "gaps")
        gaps.append((a, b))
    node.done()
    return Tape(name, line, path, width, colour, wear, tuple(gaps), line_parameters)


def _lighting(node: _Node) -> Lighting:
    gradient = node.numbers("gradient", [0.0, 0.0], length=(2,), low=-10.0, high=10.0)
    shadows = []
    for i, raw in enumerate(_list(node, "shadows")):
        sub = _Node(raw, node.child(f"shadows[{i}]"), node.source)
        shadows.append(Shadow(sub.points("polygon", 3), sub.number("darkness", 0.4, 0.0, 1.0),
                              sub.number("softness", 0.03, 0.0, 10.0)))
        sub.done()
    spots = []
    for i, raw in enumerate(_list(node, "spots")):
        sub = _Node(raw, node.child(f"spots[{i}]"), node.source)
        spots.append(Spot(sub.numbers("centre", length=(2,)),
                          sub.number("radius", 0.2, above=0.0),
                          sub.number("intensity", 80.0, 0.0, 255.0)))
        sub.done()
    node.done()
    return Lighting(gradient, tuple(shadows), tuple(spots))


def _list(node: _Node, key: str) -> list:
    value = node.raw(key, [])
    if not isinstance(value, list):
        node.fail(f"must be a list, got {value!r}", key)
    return value


def _effects(node: _Node) -> CameraEffects:
    out = CameraEffects(node.number("noise_sigma", 3.0, 0.0, 255.0),
                        node.number("shot_noise", 0.0, 0.0, 100.0),
                        node.number("blur_sigma", 0.0, 0.0, 50.0),
                        node.number("motion_blur", 0.0, 0.0, 1.0),
                        node.number("vignetting", 0.0, 0.0, 0.95),
                        node.numbers("distortion", [0.0] * 5, length=(0, 4, 5), low=-10.0,
                                     high=10.0))
    node.done()
    return out


def _robots(node: _Node, key: str) -> tuple[RobotStart, ...]:
    raw = node.raw(key, [{"name": "robot1", "x": 0.0, "y": -2.0, "yaw": 0.0}])
    if not isinstance(raw, list) or not raw:
        node.fail("needs a list of at least one robot (name, x, y, yaw)", key)
    robots = []
    for i, item in enumerate(raw):
        sub = _Node(item, node.child(f"{key}[{i}]"), node.source)
        name = sub.text("name", f"robot{i + 1}")
        if not name.isidentifier():
            sub.fail(f"must be a ROS name (letters, digits, _), got {name!r}", "name")
        robots.append(RobotStart(name, sub.number("x"), sub.number("y"),
                                 math.radians(sub.number("yaw", 0.0))))
        sub.done()
    names = [r.name for r in robots]
    duplicate = next((n for n in names if names.count(n) > 1), None)
    if duplicate:
        node.fail(f"robot name {duplicate!r} appears twice", key)
    return tuple(robots)


def parse_world(data: Any, source: str) -> World:
    """Check a world's YAML content (``source``: its file, for messages and relative files)."""
    top = _Node({} if data is None else data, "", source)
    name = top.text("name", FilePath(source).stem)
    floor = _floor(_Node(top.raw("floor", {}), "floor", source))
    raw_tapes = top.raw("tapes")
    if not isinstance(raw_tapes, list) or not raw_tapes:
        top.fail("needs a list of at least one tape", "tapes")
    tapes = tuple(_tape(_Node(t, f"tapes[{i}]", source), i) for i, t in enumerate(raw_tapes))
    names = [t.name for t in tapes]
    duplicate = next((n for n in names if names.count(n) > 1), None)
    if duplicate:
        top.fail(f"tape name {duplicate!r} appears twice", "tapes")
    lighting = _lighting(_Node(top.raw("lighting", {}), "lighting", source))
    effects = _effects(_Node(top.raw("camera_effects", {}), "camera_effects", source))
    robots = _robots(top, "robots")
    params_file = top.file("params_file") if top.has("params_file") else None
    top.done()
    return World(source, name, floor, tapes, lighting, effects, robots, params_file)


_LOADED: dict[tuple[str, str], World] = {}  # (file, its text) -> its world (the last few)
LOADED_WORLDS = 16


def load_world(file: str | FilePath) -> World:
    """
    Read and check a world file; WorldError (one line) if it cannot be used.

    A file read before with the same text gives the same (immutable) World, parsed once.
    """
    source = str(file)
    try:
        text = FilePath(file).read_text(encoding="utf-8")
    except OSError as exc:
        raise WorldError(f"{source}: cannot read the world file ({exc.strerror})") from None
    key = (source, text)
    if key not in _LOADED:
        _LOADED[key] = _parse_world_text(text, source)
        while len(_LOADED) > LOADED_WORLDS:
            del _LOADED[next(iter(_LOADED))]
    return _LOADED[key]


def _parse_world_text(text: str, source: str) -> World:
    try:
        data = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise WorldError(f"{source}:{where}: not valid YAML "
                         f"({getattr(exc, 'problem', None) or exc})") from None
    return parse_world(data, source)


PAPER_WORLD = World("", "paper", Floor(), (Tape("tape", GroundLine.from_slope_intercept(1.0, 0.0),
                                                None),))
