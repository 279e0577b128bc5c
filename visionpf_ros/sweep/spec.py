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
The sweep file: factors, laws, runs and seed, checked before any run starts.

A sweep file (``config/sweep.yaml`` is the documented example) is a YAML mapping::

    runs: 500              # seeds seed, seed + 1, ..., seed + runs - 1
    seed: 0
    duration: 30.0         # sim seconds per run
    fidelity: core         # core (no DDS) | ros (the nodes in lockstep)
    laws: [nonadaptive, adaptive]
    paired: true           # every seed with every law
    factors:
      mass_ratio: {loguniform: [0.3, 3.0]}
      start_heading: {uniform: [-3.141592653589793, 3.141592653589793]}

Each run is reproducible from its seed alone: factor ``name`` of seed ``s`` is drawn from
``numpy.random.default_rng([s, crc32(name)])`` (independent of the other factors and of
their order), and the simulator's noise and floor use ``seed = s``. Every problem is a
:class:`SpecError` that names the field (``factors.mass_ratio.loguniform``, ``laws[1]``).
"""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.scenario import World, world_of

NODES = SYSTEM.closed_loop  # the nodes whose parameters a factor may set
FIDELITIES = ("core", "ros")
MAX_SEED = 2 ** 31 - 1  # sim_node.seed's range
MAX_RUNS = 1_000_000
LOCKSTEP_TIMEOUT = 30.0  # [s] wall, sim_node.lockstep_timeout of every run


class SpecError(ValueError):
    """An invalid sweep file; ``field`` is the dotted path of the offending entry."""

    def __init__(self, field_name: str, reason: str) -> None:
        super().__init__(f"{field_name}: {reason}")
        self.field = field_name
        self.reason = reason


def node_values(tree: Mapping[str, Mapping[str, Any]], node: str) -> dict[str, Any]:
    """
    Return what ``node`` (one of NODES) reads from a parameter tree, as the node would.

    The values of the sections that apply to it (the mount's, for every node, and its own),
    without the values of a section for every node that it does not declare.
    """
    from visionpf_ros.bringup.params import node_parameters

    declared = None  # the simulator declares every /** value (the camera mount)
    if node == "controller":
        from visionpf_ros.core.control.supervisor import PARAMETERS as declared
    elif node == "line_detector":
        from visionpf_ros.core.vision.settings import NODE_PARAMETERS as declared
    return node_parameters(tree, node, declared=declared)


# ---- distributions ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Distribution:
    """How a factor is drawn: uniform, loguniform (both [low, high]), choice or a fixed value."""

    kind: str                       # uniform | loguniform | choice | value
    args: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "value":
            return self.args[0]
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        low, high = self.args
        if self.kind == "uniform":
            return float(rng.uniform(low, high))
        return float(math.exp(rng.uniform(math.log(low), math.log(high))))

    def describe(self) -> str:
        if self.kind == "value":
            return f"{self.args[0]}"
        if self.kind == "choice":
            return "one of " + ", ".join(str(a) for a in self.args)
        return f"{self.kind} [{self.args[0]:g}, {self.args[1]:g}]"

    def as_yaml(self) -> Any:
        if self.kind == "value":
            return {"value": self.args[0]}
        return {self.kind: list(self.args)}


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(where, f"must be a finite number, got {value!r}")
    return float(value)


def parse_distribution(entry: Any, where: str) -> Distribution:
    """
    Parse a distribution from its YAML form.

    ``{uniform: [lo, hi]}``, ``{loguniform: [lo, hi]}``, ``{choice: [a, b]}``,
    ``{value: x}`` or a bare scalar (a fixed value).
    """
    if not isinstance(entry, dict):
        if isinstance(entry, (bool, int, float, str)):
            return Distribution("value", (entry,))
        raise SpecError(where, f"expected a mapping like {{uniform: [low, high]}}, got {entry!r}")
    if len(entry) != 1:
        raise SpecError(where, "give exactly one of uniform, loguniform, choice, value; got "
                               f"{sorted(entry) or 'nothing'}")
    kind, args = next(iter(entry.items()))
    where = f"{where}.{kind}"
    if kind == "value":
        if not isinstance(args, (bool, int, float, str)):
            raise SpecError(where, f"must be a scalar, got {args!r}")
        return Distribution("value", (args,))
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise SpecError(where, "empty choice: give a non-empty list")
        return Distribution("choice", tuple(args))
    if kind in ("uniform", "loguniform"):
        if not isinstance(args, list) or len(args) != 2:
            raise SpecError(where, f"expected [low, high], got {args!r}")
        low, high = (_number(a, where) for a in args)
        if not low < high:
            raise SpecError(where, f"empty range [{low:g}, {high:g}]: need low < high "
                                   "(a fixed value is {value: x})")
        if kind == "loguniform" and low <= 0.0:
            raise SpecError(where, f"loguniform needs low > 0, got {low:g}")
        return Distribution(kind, (low, high))
    raise SpecError(where, "unknown distribution (known: uniform, loguniform, choice, value)")


# ---- factors ---------------------------------------------------------------------------------
Overrides = dict[str, dict[str, Any]]  # node -> {parameter: value}


@dataclass(frozen=True)
class Factor:
    """A named factor and how its value changes the parameters of one run."""

    name: str
    unit: str
    description: str
    apply: Callable[[Any, World, Overrides], None]  # (value, the file's truth, out)
    numeric: bool = True


def _line_heading(world: World) -> float:
    heading = math.atan2(world.scenario.line_a, 1.0)
    return heading if world.scenario.line_direction > 0 else heading + math.pi


def _set(out: Overrides, node: str, **values: Any) -> None:
    out.setdefault(node, {}).update(values)


def _ratio(parameter: str, truth: Callable[[World], float]):
    def apply(value: Any, world: World, out: Overrides) -> None:
        _set(out, "controller", **{parameter: float(value) * truth(world)})
    return apply


def _start_frame(world: World) -> tuple[float, float, float, float, float, float]:
    """
    Return (foot x, foot y, heading of travel, signed distance, normal x, normal y).

    The foot point is the file's start's nearest point on the tape (the line y = a x + b, or
    the curved path); the signed distance is > 0 when the start is left of the direction of
    travel, along the unit left normal.
    """
    scenario = world.scenario
    x, y = scenario.start_x, scenario.start_y
    if scenario.path is not None:
        near = scenario.path.nearest(x, y)
        # near.distance > 0 when the path is to the left, i.e. the start is on its right
        return (near.x, near.y, near.heading, -near.distance, -math.sin(near.heading),
                math.cos(near.heading))
    a, b = scenario.line_a, scenario.line_b
    direction = 1.0 if scenario.line_direction > 0 else -1.0
    norm = math.hypot(1.0, a)
    ux, uy = direction / norm, direction * a / norm       # direction of travel
    nx, ny = -uy, ux                                       # its left normal
    signed = (y - (a * x + b)) / norm * direction          # left of the line > 0
    return x - signed * nx, y - signed * ny, _line_heading(world), signed, nx, ny


def _start_distance(value: Any, world: World, out: Overrides) -> None:
    # From the foot point of the file's start on the tape, along the tape's normal there;
    # the side is start_side's (the file's side by default).
    foot_x, foot_y, _, signed, nx, ny = _start_frame(world)
    side = out.get("_side", 1.0 if signed >= 0.0 else -1.0)
    _set(out, "sim_node", start_x=foot_x + side * float(value) * nx,
         start_y=foot_y + side * float(value) * ny)


def _start_heading(value: Any, world: World, out: Overrides) -> None:
    _set(out, "sim_node", start_yaw=_start_frame(world)[2] + float(value))


def _start_side(value: Any, world: World, out: Overrides) -> None:
    if value not in ("left", "right"):
        raise ValueError(f"must be left or right, got {value!r}")
    out["_side"] = 1.0 if value == "left" else -1.0  # read by start_distance (applied after)


def true_gamma(world: World) -> float:
    """
    Return the true gamma of the file's camera [1/m].

    1 / camera_height for the paper's downward camera; for a tilted mount the laws see the
    virtual downward camera of the ground projection (docs/camera_mount.md): 1 / h_v.
    """
    return world.camera.features_mount.gamma


def _camera_pitch(value: Any, world: World, out: Overrides) -> None:
    # the mount the detector is told is the true one (camera_pitch_error, applied after,
    # moves the simulator's camera only)
    _set(out, "sim_node", camera_pitch=float(value))
    _set(out, "line_detector", camera_pitch=float(value))


def _camera_pitch_error(value: Any, world: World, out: Overrides) -> None:
    believed = out.get("line_detector", {}).get("camera_pitch", world.camera.extrinsics.pitch)
    _set(out, "sim_node", camera_pitch=float(believed) + float(value))


# the floors the floor factor takes (sim_node's floor_type parameter, docs/worlds.md)
FLOOR_TYPES = ("uniform", "wood", "tiles", "carpet", "concrete", "terrazzo", "vinyl")
START_FACTORS = ("start_side", "start_distance", "start_heading")
FACTORS: dict[str, Factor] = {f.name: f for f in (
    Factor("mass_ratio", "", "believed m / true m (initial estimate of the adaptive law)",
           _ratio("mass", lambda w: w.scenario.robot.mass)),
    Factor("inertia_ratio", "", "believed I / true I",
           _ratio("inertia", lambda w: w.scenario.robot.inertia)),
    Factor("gamma_ratio", "", "believed gamma / true gamma (1 / camera_height; tilted mounts: "
           "1 / virtual_camera_height)", _ratio("gamma", true_gamma)),
    Factor("start_side", "", "left or right of the line (direction of travel); default: the "
           "parameter file's side", _start_side, numeric=False),
    Factor("start_distance", "m", "distance of the start from the tape (from the foot point "
           "of the file's start: on the line, or the nearest point of a curved path)",
           _start_distance),
    Factor("start_heading", "rad", "start yaw relative to the tape's direction of travel at the "
           "foot point", _start_heading),
    Factor("v_d", "m/s", "desired speed", lambda v, s, o: _set(o, "controller", v_d=float(v))),
    Factor("k", "1/s", "K: k_theta = k_w = k_v",
           lambda v, s, o: _set(o, "controller", k_theta=float(v), k_w=float(v),
                                k_v=float(v))),
    Factor("lambda", "", "adaptation gains lambda_gamma = lambda_q1..q4",
           lambda v, s, o: _set(o, "controller", **{n: float(v) for n in (
               "lambda_gamma", "lambda_q1", "lambda_q2", "lambda_q3", "lambda_q4")})),
    Factor("image_noise", "grey levels", "image noise sigma of the simulated camera",
           lambda v, s, o: _set(o, "sim_node", noise_sigma=float(v))),
    Factor("odom_noise", "rad/s", "std of the noise on each wheel speed in /odom",
           lambda v, s, o: _set(o, "sim_node", odom_wheel_speed_noise=float(v))),
    Factor("camera_yaw_error", "rad", "camera misalignment: true camera_beta (the controller "
           "believes its own camera_beta, 0 in the paper)",
           lambda v, s, o: _set(o, "sim_node", camera_beta=float(v))),
    Factor("camera_pitch", "rad", "tilted mount: the camera's pitch (pi/2 = downward), true and "
           "told to the detector; needs a params_file whose line_detector has "
           "ground_projection: true (config/tilted.yaml)", _camera_pitch),
    Factor("world", "", "world file (docs/worlds.md; beside the sweep file or in the working "
           "folder): its tapes, floor, light, camera effects and start replace the parameter "
           "file's", lambda v, s, o: _set(o, "sim_node", world_file=str(v)), numeric=False),
    Factor("floor", "", f"the floor, one of {', '.join(FLOOR_TYPES)} (a procedural floor "
           "drawn from the run's seed; over a world's floor)",
           lambda v, s, o: _set(o, "sim_node", floor_type=str(v)), numeric=False),
    Factor("camera_pitch_error", "rad", "true pitch - the pitch the detector is told (a mount "
           "never perfectly aligned)", _camera_pitch_error),
)}
# the factors that need the detector's ground projection (a tilted mount)
TILTED_ONLY = frozenset({"camera_pitch", "camera_pitch_error"})
# start_side must be applied before start_distance
APPLY_ORDER = tuple(FACTORS)
POSITIVE = frozenset({"mass_ratio", "inertia_ratio", "gamma_ratio", "k", "lambda"})


def parameter_factor(name: str) -> Factor | None:
    """``<node>.<parameter>`` (e.g. ``sim_node.lateral_force_limit``): set that parameter."""
    node, _, parameter = name.partition(".")
    if node not in NODES or not parameter:
        return None
    return Factor(name, "", f"parameter {parameter} of {node}",
                  lambda v, s, o: _set(o, node, **{parameter: v}), numeric=True)


# ---- laws ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Law:
    name: str
    label: str
    mode: str           # controller mode
    exact: bool         # nominal model = the truth (ignores the ratio factors)


LAWS: dict[str, Law] = {law.name: law for law in (
    Law("nonadaptive", "non-adaptive (Theorem 2) with the believed parameters", "dynamic", False),
    Law("adaptive", "adaptive (eq. 14) from the believed parameters", "adaptive", False),
    Law("exact", "non-adaptive with the exact parameters", "dynamic", True),
)}


# ---- the sweep -------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunTask:
    """One seed: its factor values and, per law, the overrides of the parameter tree."""

    seed: int
    factors: dict[str, Any]
    overrides: dict[str, Overrides]  # law -> node -> parameters (includes lockstep, seed)

    def run_id(self, law: str) -> str:
        return run_id(self.seed, law)


def run_id(seed: int, law: str) -> str:
    return f"s{seed:07d}_{law}"


KEYS = ("name", "runs", "seed", "duration", "fidelity", "laws", "paired", "params_file",
        "run_timeout", "factors")


@dataclass(frozen=True)
class SweepSpec:
    name: str
    runs: int
    seed: int
    duration: float
    fidelity: str
    laws: tuple[str, ...]
    paired: bool
    params_file: str                 # "" = config/paper.yaml
    run_timeout: float               # wall s per run; past it the run is recorded as failed
    factors: dict[str, Distribution] = field(default_factory=dict)
    source: str = ""                 # the file it came from

    @property
    def seeds(self) -> range:
        return range(self.seed, self.seed + self.runs)

    def laws_of(self, seed: int) -> tuple[str, ...]:
        """Paired: every law; unpaired: one law per seed, in turn."""
        if self.paired:
            return self.laws
        return (self.laws[(seed - self.seed) % len(self.laws)],)

    @property
    def total_runs(self) -> int:
        return sum(len(self.laws_of(s)) for s in self.seeds)

    def identity(self) -> dict[str, Any]:
        """Everything that defines the runs' results except how many there are."""
        return {"duration": self.duration, "fidelity": self.fidelity, "params_file":
                self.params_file, "factors": {k: d.as_yaml() for k, d in self.factors.items()},
                "seed": self.seed, "paired": self.paired, "laws": list(self.laws)}

    def as_yaml(self) -> dict[str, Any]:
        return {"name": self.name, "runs": self.runs, "seed": self.seed,
                "duration": self.duration, "fidelity": self.fidelity, "laws": list(self.laws),
                "paired": self.paired, "params_file": self.params_file,
                "run_timeout": self.run_timeout,
                "factors": {k: d.as_yaml() for k, d in self.factors.items()}}

    def factor(self, name: str) -> Factor:
        return FACTORS.get(name) or parameter_factor(name)  # type: ignore[return-value]

    def draw(self, seed: int) -> dict[str, Any]:
        """Draw the factor values of ``seed`` (one generator per factor name)."""
        return {name: dist.draw(np.random.default_rng([seed, zlib.crc32(name.encode())]))
                for name, dist in self.factors.items()}

    def task(self, seed: int, sim: Mapping[str, Any],
             detector: Mapping[str, Any] | None = None) -> RunTask:
        """
        Build the runs of ``seed`` given the base file's ``sim_node`` (the truth) values.

        The truth is built through the simulator's own specs (core.scenario.WORLD_PARAMETERS:
        what the section leaves out takes their defaults). ``detector``: the file's
        ``line_detector`` values (checked against the tilted-mount factors when given).
        """
        tilted = sorted(TILTED_ONLY & set(self.factors))
        if tilted and detector is not None:
            from visionpf_ros.core.vision.settings import MOUNT_PARAMETERS

            if not detector.get("ground_projection",
                                MOUNT_PARAMETERS["ground_projection"].default):
                raise SpecError(f"factors.{tilted[0]}", "a tilted mount needs a params_file "
                                "whose line_detector has ground_projection: true (e.g. "
                                "config/tilted.yaml)")
        try:
            world = world_of(sim)[1]
        except ValueError as exc:
            raise SpecError("params_file", f"sim_node.{exc}") from None
        values = self.draw(seed)
        common: Overrides = {}
        order = [n for n in APPLY_ORDER if n in values] + [n for n in values if n not in FACTORS]
        for name in order:
            try:
                self.factor(name).apply(values[name], world, common)
            except ValueError as exc:
                raise SpecError(f"factors.{name}", str(exc)) from None
        common.pop("_side", None)
        # A starved worker must not let the ros fidelity's simulator go on without the
        # detector's features (its result would then depend on the machine's load).
        fixed = {"timing_mode": "lockstep", "duration": float(self.duration), "seed": int(seed),
                 "lockstep_timeout": LOCKSTEP_TIMEOUT}
        overrides = {}
        for law_name in self.laws_of(seed):
            law = LAWS[law_name]
            tree: Overrides = {node: dict(values) for node, values in common.items()}
            _set(tree, "sim_node", **fixed)
            _set(tree, "controller", mode=law.mode)
            if law.exact:
                robot = world.scenario.robot
                _set(tree, "controller", mass=robot.mass, inertia=robot.inertia,
                     gamma=true_gamma(world))
            overrides[law_name] = tree
        return RunTask(seed, values, overrides)


def _integer(value: Any, where: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(where, f"must be an integer, got {value!r}")
    if not low <= value <= high:
        raise SpecError(where, f"must be in [{low}, {high}], got {value}")
    return value


def parse_spec(document: Any, source: str = "<sweep>") -> SweepSpec:
    """Build a checked :class:`SweepSpec` from a parsed YAML document."""
    if not isinstance(document, dict):
        raise SpecError("<file>", f"expected a mapping of {', '.join(KEYS)}, got {document!r}")
    unknown = sorted(set(document) - set(KEYS))
    if unknown:
        raise SpecError(unknown[0], f"unknown field (known: {', '.join(KEYS)})")
    for required in ("runs", "laws"):
        if required not in document:
            raise SpecError(required, "missing")
    runs = document["runs"]
    if isinstance(runs, int) and not isinstance(runs, bool) and runs <= 0:
        raise SpecError("runs", f"must be a positive number of seeds, got {runs}")
    runs = _integer(runs, "runs", 1, MAX_RUNS)
    seed = _integer(document.get("seed", 0), "seed", 0, MAX_SEED)
    if seed + runs - 1 > MAX_SEED:
        raise SpecError("runs", f"seed + runs - 1 must stay <= {MAX_SEED}")
    duration = _number(document.get("duration", 30.0), "duration")
    if not duration > 0.0:
        raise SpecError("duration", f"must be > 0 sim seconds, got {duration:g}")
    fidelity = document.get("fidelity", "core")
    if fidelity not in FIDELITIES:
        raise SpecError("fidelity", f"must be one of {', '.join(FIDELITIES)}, got {fidelity!r}")
    laws = document["laws"]
    if isinstance(laws, str):
        laws = [laws]
    if not isinstance(laws, list) or not laws:
        raise SpecError("laws", f"give a non-empty list of {', '.join(LAWS)}")
    for i, law in enumerate(laws):
        if law not in LAWS:
            raise SpecError(f"laws[{i}]", f"unknown law {law!r} (known: {', '.join(LAWS)})")
    if len(set(laws)) != len(laws):
        raise SpecError("laws", f"a law is listed twice: {laws}")
    paired = document.get("paired", True)
    if not isinstance(paired, bool):
        raise SpecError("paired", f"must be true or false, got {paired!r}")
    params_file = document.get("params_file", "") or ""
    if not isinstance(params_file, str):
        raise SpecError("params_file", f"must be a path, got {params_file!r}")
    run_timeout = _number(document.get("run_timeout", 30.0 + 5.0 * duration), "run_timeout")
    if not run_timeout > 0.0:
        raise SpecError("run_timeout", f"must be > 0 wall seconds, got {run_timeout:g}")
    factors_doc = document.get("factors", {}) or {}
    if not isinstance(factors_doc, dict):
        raise SpecError("factors", "expected a mapping of factor name -> distribution")
    factors = {}
    for name, entry in factors_doc.items():
        name = str(name)
        if name not in FACTORS and parameter_factor(name) is None:
            raise SpecError(f"factors.{name}", "unknown factor (known: "
                            f"{', '.join(FACTORS)}, or <node>.<parameter> with node one of "
                            f"{', '.join(NODES)})")
        dist = parse_distribution(entry, f"factors.{name}")
        fixed = dist.args if dist.kind in ("value", "choice") else ()
        where = f"factors.{name}.{dist.kind}"
        if name == "world":
            dist = _world_files(dist, where, source)
        elif name == "floor":
            if dist.kind not in ("value", "choice") or any(v not in FLOOR_TYPES for v in fixed):
                raise SpecError(where, f"floor takes {', '.join(FLOOR_TYPES)} (a choice of "
                                       "them for several)")
        elif name == "start_side":
            if dist.kind not in ("value", "choice") or any(v not in ("left", "right")
                                                           for v in fixed):
                raise SpecError(where, "start_side takes left or right ({choice: [left, "
                                       "right]} for both)")
        elif name in FACTORS:
            if any(isinstance(v, (bool, str)) or not math.isfinite(v) for v in fixed):
                raise SpecError(where, f"must be finite numbers, got {list(fixed)}")
            if name in POSITIVE and any(v <= 0 for v in fixed):
                raise SpecError(where, f"must be > 0, got {list(fixed)}")
            if name in POSITIVE and dist.kind == "uniform" and dist.args[0] <= 0:
                raise SpecError(where, f"must be > 0, got low = {dist.args[0]:g}")
        factors[name] = dist
    if "world" in factors and set(START_FACTORS) & set(factors):
        first = next(n for n in START_FACTORS if n in factors)
        raise SpecError(f"factors.{first}", "the start factors move the parameter file's start "
                        "along its tape; a world factor replaces both: use the world's robots "
                        "(or drop the world factor)")
    name = document.get("name") or Path(source).stem
    if not isinstance(name, str):
        raise SpecError("name", f"must be a string, got {name!r}")
    return SweepSpec(name, runs, seed, duration, fidelity, tuple(laws), paired, params_file,
                     run_timeout, factors, source)


def _world_files(dist: Distribution, where: str, source: str) -> Distribution:
    """Resolve the world factor's files: beside the sweep file, else in the working folder."""
    if dist.kind not in ("value", "choice"):
        raise SpecError(where, "world takes world files ({choice: [a.yaml, b.yaml]} for several)")
    found = []
    for value in dist.args:
        if not isinstance(value, str) or not value:
            raise SpecError(where, f"must be world file names, got {value!r}")
        path = Path(value)
        beside = Path(source).parent / path if source and not path.is_absolute() else None
        if beside is not None and beside.is_file():
            path = beside
        if not path.is_file():
            raise SpecError(where, f"world file not found: {value}")
        found.append(str(path.resolve()))
    return Distribution(dist.kind, tuple(found))


def load_spec(path: str | Path) -> SweepSpec:
    """Load the sweep file at ``path``; SpecError for its content, OSError if unreadable."""
    import yaml

    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise SpecError("<file>", f"{path}: not valid YAML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise SpecError("<file>", f"{path}: not UTF-8 text (byte {exc.start})") from None
    return parse_spec(document, str(path))


def factors_markdown() -> str:
    """Return the table of named factors in docs/sweep.md."""
    rows = ["| factor | unit | meaning |", "|---|---|---|"]
    rows += [f"| `{f.name}` | {f.unit} | {f.description} |" for f in FACTORS.values()]
    rows.append("| `<node>.<parameter>` | the parameter's | any parameter of sim_node, "
                "line_detector or controller (e.g. `sim_node.lateral_force_limit`) |")
    return "\n".join(rows)


def laws_markdown() -> str:
    """Return the table of laws in docs/sweep.md."""
    rows = ["| law | controller `mode` | nominal m, I, gamma |", "|---|---|---|"]
    exact = "the truth (the ratio factors do not apply)"
    believed = "believed: ratio x truth (the file's value without a ratio factor)"
    rows += [f"| `{law.name}` | `{law.mode}` | {exact if law.exact else believed} |"
             for law in LAWS.values()]
    return "\n".join(rows)
