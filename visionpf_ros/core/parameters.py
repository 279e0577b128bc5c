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
One declarative parameter layer for every node (ROS-free half).

Each parameter is one :class:`ParamSpec`: name, type, default, unit, description, range,
choices and whether it is read-only. A :class:`ParameterSet` is an ordered group of specs
plus the function that builds the component's config dataclass from the values; that
dataclass is the single semantic validator (positivity, cross-field rules). The ROS half,
``visionpf_ros.nodes.parameters``, turns the same specs into ``ParameterDescriptor``s,
declares them, and routes ``ros2 param set`` through :meth:`ParameterSet.build`.
Documentation tables and the YAML files in ``config/`` are generated from or checked
against the same specs (``markdown_table``, ``defaults``).

In the spirit of generate_parameter_library, without code generation.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Generic, Iterator, Mapping, Sequence, TypeVar

C = TypeVar("C")

# type names as in generate_parameter_library
SCALAR_TYPES = ("bool", "int", "double", "string")
ARRAY_TYPES = ("double_array", "int_array", "string_array")
TYPES = SCALAR_TYPES + ARRAY_TYPES


class ParameterError(ValueError):
    """A parameter value that is ill-typed, out of range or inconsistent; names the field."""

    def __init__(self, name: str, reason: str) -> None:
        super().__init__(f"{name}: {reason}")
        self.name = name
        self.reason = reason


def _infer_type(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "double"
    if isinstance(default, str):
        return "string"
    if isinstance(default, (list, tuple)) and default:
        inner = _infer_type(default[0])
        if inner in ("int", "double", "string") and all(_infer_type(v) == inner for v in default):
            return f"{inner}_array"
    raise TypeError(f"cannot infer a parameter type from {default!r}: give type=")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: everything needed to declare, document and validate it."""

    name: str
    default: Any
    description: str
    unit: str = ""                      # e.g. "m", "rad", "1/s"; "" = dimensionless or none
    low: float | None = None            # inclusive range of numbers (each element for arrays)
    high: float | None = None
    choices: tuple[str, ...] | None = None  # allowed strings
    read_only: bool = False             # fixed for a run: rclpy refuses ros2 param set
    type: str = ""                      # one of TYPES; inferred from default when ""
    length: tuple[int, ...] | None = None  # allowed array lengths

    def __post_init__(self) -> None:
        if not self.type:
            object.__setattr__(self, "type", _infer_type(self.default))
        if self.type not in TYPES:
            raise TypeError(f"{self.name}: unknown parameter type {self.type!r}")
        if (self.low is None) != (self.high is None):
            raise TypeError(f"{self.name}: give both low and high, or neither")
        if isinstance(self.default, tuple):
            object.__setattr__(self, "default", list(self.default))
        self.check(self.default)  # a spec whose default is invalid is a programming error

    @property
    def is_array(self) -> bool:
        return self.type in ARRAY_TYPES

    @property
    def element_type(self) -> str:
        return self.type.removesuffix("_array")

    def _coerce_scalar(self, kind: str, value: Any) -> Any:
        if kind == "bool":
            if isinstance(value, bool):
                return value
        elif kind == "int":
            if isinstance(value, int) and not isinstance(value, bool):
                return value
        elif kind == "double":
            if _is_number(value):
                return float(value)
        elif kind == "string":
            if isinstance(value, str):
                return value
        raise ParameterError(self.name, f"must be of type {self.type}, got {value!r}")

    def coerce(self, value: Any) -> Any:
        """
        Return the value in this spec's Python type; ParameterError if it cannot be.

        int -> float for doubles; an empty or unset array of any type -> [].
        """
        if self.is_array:
            if value is None or (isinstance(value,
                                            (bytes, bytearray, list, tuple)) and len(value) == 0):
                return []
            if not isinstance(value, (list, tuple)) and not hasattr(value, "tolist"):
                raise ParameterError(self.name, f"must be of type {self.type}, got {value!r}")
            items = value.tolist() if hasattr(value, "tolist") else value
            return [self._coerce_scalar(self.element_type, v) for v in items]
        return self._coerce_scalar(self.type, value)

    def check(self, value: Any) -> Any:
        """Coerced value after type, finiteness, range, choices and length checks."""
        value = self.coerce(value)
        items = value if self.is_array else [value]
        if self.length is not None and self.is_array and len(value) not in self.length:
            raise ParameterError(self.name, f"must have {' or '.join(map(str, self.length))} "
                                            f"elements, got {len(value)}")
        for item in items:
            if isinstance(item, float) and not math.isfinite(item):
                raise ParameterError(self.name, f"must be finite, got {item}")
            if self.low is not None and _is_number(item) and not self.low <= item <= self.high:
                raise ParameterError(self.name,
                                     f"must be in [{self.low}, {self.high}], got {item}")
            if self.choices is not None and item not in self.choices:
                raise ParameterError(self.name,
                                     f"must be one of {list(self.choices)}, got {item!r}")
        return value

    def range_text(self) -> str:
        if self.choices is not None:
            return " \\| ".join(self.choices)
        if self.low is not None:
            return f"[{_fmt(self.low)}, {_fmt(self.high)}]"
        return ""


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        if value == math.pi:
            return "pi"
        if value == -math.pi:
            return "-pi"
        return f"{value:g}"
    return str(value)


@dataclass(frozen=True)
class ParameterSet(Generic[C]):
    """
    An ordered group of specs and the builder of the config they describe.

    ``build(values)`` returns the config (the dataclass raises ValueError with a reason);
    :meth:`validate` runs every spec's checks first, so a bad value names its field.
    """

    specs: tuple[ParamSpec, ...]
    builder: Callable[[Mapping[str, Any]], C]
    by_name: dict[str, ParamSpec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_name = {s.name: s for s in self.specs}
        if len(by_name) != len(self.specs):
            raise TypeError("duplicate parameter names")
        object.__setattr__(self, "by_name", by_name)

    def __iter__(self) -> Iterator[ParamSpec]:
        return iter(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self.by_name

    def __getitem__(self, name: str) -> ParamSpec:
        return self.by_name[name]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.specs)

    def defaults(self) -> dict[str, Any]:
        return {s.name: (list(s.default) if s.is_array else s.default) for s in self.specs}

    def validate(self, values: Mapping[str, Any]) -> tuple[dict[str, Any], C]:
        """
        Return (checked values, config) of a complete or partial mapping (defaults fill in).

        ParameterError / ValueError naming the field for anything invalid.
        """
        unknown = sorted(set(values) - set(self.by_name))
        if unknown:
            raise ParameterError(unknown[0], f"unknown parameter (known: {', '.join(self.names)})")
        merged = self.defaults()
        merged.update(values)
        checked = {name: self.by_name[name].check(value) for name, value in merged.items()}
        try:
            config = self.builder(checked)
        except ParameterError:
            raise
        except (TypeError, KeyError, ArithmeticError) as err:
            raise ValueError(str(err)) from err
        return checked, config

    def build(self, values: Mapping[str, Any] | None = None) -> C:
        return self.validate(values or {})[1]

    def select(self, *names: str, read_only: bool | None = None) -> tuple[ParamSpec, ...]:
        """Return the specs named ``names`` (for another set); ``read_only`` given: set to it."""
        if read_only is None:
            return tuple(self.by_name[n] for n in names)
        return tuple(replace(self.by_name[n], read_only=read_only) for n in names)

    def check_fields(self, config: Any) -> None:
        """
        Check each of ``config``'s fields against the spec of its name (ParameterError).

        A config dataclass whose defaults come from this set calls it in ``__post_init__``,
        so that one built without the set obeys the same types and ranges.
        """
        for spec in self.specs:
            spec.check(getattr(config, spec.name))

    def markdown_table(self) -> str:
        """Return the docs' parameter table: name, type, default, unit, range, description."""
        rows = ["| parameter | type | default | unit | range | description |",
                "|---|---|---|---|---|---|"]
        for s in self.specs:
            default = s.default if not isinstance(s.default, str) else f"'{s.default}'"
            ro = " (read-only)" if s.read_only else ""
            rows.append(f"| `{s.name}` | {s.type} | `{_fmt(default)}` | {s.unit} | "
                        f"{s.range_text()} | {s.description}{ro} |")
        return "\n".join(rows)


def merge_sets(*sets: ParameterSet[Any],
               builder: Callable[[Mapping[str, Any]], C]) -> ParameterSet[C]:
    """One node's parameters from several components' sets (e.g. law + supervisor)."""
    specs: list[ParamSpec] = []
    for s in sets:
        specs.extend(s.specs)
    return ParameterSet(tuple(specs), builder)


def pick(values: Mapping[str, Any], names: Sequence[str]) -> dict[str, Any]:
    """Return the entries of ``values`` named in ``names`` (builders use it for sub-configs)."""
    return {n: values[n] for n in names}


# ---- parameter files: which section applies to which node (rcl's rules) ----------------------
ROS_PARAMETERS = "ros__parameters"
ANY_NODE = "/**"  # the section every node reads


def section_names(document: Any) -> list[str]:
    """
    Return the node-name patterns of a parameter file's sections, in the file's order.

    Nested mappings are namespaces (``robot1: {controller: {ros__parameters: ...}}`` is
    ``/robot1/controller``); every name starts with ``/`` as rcl stores it.
    """
    names: list[str] = []

    def walk(prefix: str, mapping: Mapping[Any, Any]) -> None:
        for key, value in mapping.items():
            name = f"{prefix}/{str(key).strip('/')}"
            if isinstance(value, Mapping) and ROS_PARAMETERS in value:
                names.append(name)
            elif isinstance(value, Mapping):
                walk(name, value)

    if isinstance(document, Mapping):
        walk("", document)
    return names


def section_applies(pattern: str, node_fqn: str) -> bool:
    """
    Tell whether a node named ``node_fqn`` reads the section ``pattern`` of a parameter file.

    rcl's rules: ``/*`` stands for one namespace level or name, ``/**`` for any number of
    them (also none); ``controller`` is ``/controller``, the node in the root namespace only.
    """
    pattern = "/" + pattern.lstrip("/")
    regex, i = "", 0
    while i < len(pattern):
        if pattern.startswith("/*", i):
            regex += r"(/\w+)"
            i += 2
            if pattern.startswith("*", i):  # /** : the level repeated
                regex += "*"
                i += 1
        else:
            regex += re.escape(pattern[i])
            i += 1
    return re.fullmatch(regex, node_fqn) is not None


def is_wildcard_only(pattern: str) -> bool:
    """Tell whether a section names no node (``/**``, ``/*``): it applies to every node."""
    return all(part in ("*", "**") for part in pattern.strip("/").split("/"))


def spec_defaults(*parameters: Any) -> Callable[[type], type]:
    """
    Give a config dataclass its specs' defaults (a class decorator, below ``@dataclass``).

    Each annotated field without a default of its own takes the default of the spec of its
    name in ``parameters`` (ParameterSets), so the class writes each field's name and type and
    the spec alone its default (arrays become tuples: a dataclass takes no mutable default).
    """
    def apply(cls: type) -> type:
        defaults: dict[str, Any] = {}
        for parameter_set in parameters:
            defaults.update(parameter_set.defaults())
        for name in cls.__dict__.get("__annotations__", {}):
            if name in defaults and name not in cls.__dict__:
                value = defaults[name]
                setattr(cls, name, tuple(value) if isinstance(value, list) else value)
        return cls
    return apply
