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
One declarative parameter layer for every node (ROS half).

``NodeParameters(node, parameter_set, on_change)`` declares every spec of a
:class:`visionpf_ros.core.parameters.ParameterSet` with a ``ParameterDescriptor`` (type,
description with unit, range, read-only), reads the start-up values and builds the config
(a bad start-up value raises ValueError naming the field: ``run_node`` reports it without
a traceback), and validates every ``ros2 param set`` through the same set: a rejected
value returns the reason; an accepted one calls ``on_change(config, changed_names)`` after
rclpy stored it.

It also warns, in one log line, when the node was given parameter files (``--params-file``,
from the command line or its own ``cli_args``) of which no section is for its fully
qualified name: under a namespace, a section ``controller:`` is not read by
``/robot1/controller`` and the node would silently run with its defaults (a section
``/**/controller:`` applies under any namespace).
"""
from __future__ import annotations

import ctypes
import functools
from typing import Any, Callable, Generic, Optional, Sequence, TypeVar

import yaml

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from visionpf_ros.core.parameters import (ParameterError, ParameterSet, ParamSpec,
                                          is_wildcard_only, section_applies, section_names)

C = TypeVar("C")

_ROS_TYPES = {
    "bool": ParameterType.PARAMETER_BOOL,
    "int": ParameterType.PARAMETER_INTEGER,
    "double": ParameterType.PARAMETER_DOUBLE,
    "string": ParameterType.PARAMETER_STRING,
    "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
    "int_array": ParameterType.PARAMETER_INTEGER_ARRAY,
    "string_array": ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Build the ParameterDescriptor that ``ros2 param describe`` shows for ``spec``."""
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    if spec.choices is not None:
        text += f" (one of: {', '.join(spec.choices)})"
    if spec.is_array:
        # Dynamically typed: an empty-list override (topics:=[]) arrives as BYTE_ARRAY or
        # unset, and [0, 1] for a double array as integers; spec.coerce normalises both.
        rng = f", each in {spec.range_text()}" if spec.low is not None else ""
        return ParameterDescriptor(description=f"{text} ({spec.type}{rng})",
                                   read_only=spec.read_only, dynamic_typing=True)
    d = ParameterDescriptor(description=text, type=_ROS_TYPES[spec.type], read_only=spec.read_only)
    if spec.low is not None and spec.type == "double":
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.low is not None and spec.type == "int":
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p),
                ("deallocate", ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)),
                ("reallocate", ctypes.c_void_p), ("zero_allocate", ctypes.c_void_p),
                ("state", ctypes.c_void_p)]


class _NodeOptions(ctypes.Structure):
    # the head of rcl_node_options_t; rcl_arguments_t is one pointer (to its impl)
    _fields_ = [("allocator", _Allocator), ("use_global_arguments", ctypes.c_bool),
                ("arguments", ctypes.c_void_p)]


@functools.lru_cache(maxsize=1)
def _rcl() -> tuple[ctypes.CDLL, ctypes.CDLL]:
    rcl, rcutils = ctypes.CDLL("librcl.so"), ctypes.CDLL("librcutils.so")  # loaded by rclpy
    rcutils.rcutils_get_default_allocator.restype = _Allocator
    rcl.rcl_arguments_get_param_files_count.argtypes = [ctypes.c_void_p]
    rcl.rcl_arguments_get_param_files_count.restype = ctypes.c_int
    rcl.rcl_arguments_get_param_files.argtypes = [
        ctypes.c_void_p, _Allocator, ctypes.POINTER(ctypes.POINTER(ctypes.c_void_p))]
    rcl.rcl_arguments_get_param_files.restype = ctypes.c_int
    rcl.rcl_node_get_options.argtypes = [ctypes.c_void_p]
    rcl.rcl_node_get_options.restype = ctypes.POINTER(_NodeOptions)
    return rcl, rcutils


def _files_of(rcl: ctypes.CDLL, rcutils: ctypes.CDLL, arguments: int) -> list[str]:
    """Return the --params-file paths of one rcl_arguments_t (rcl's copy, freed here)."""
    count = rcl.rcl_arguments_get_param_files_count(arguments)
    if count <= 0:
        return []
    allocator = rcutils.rcutils_get_default_allocator()
    array = ctypes.POINTER(ctypes.c_void_p)()
    if rcl.rcl_arguments_get_param_files(arguments, allocator, ctypes.byref(array)) != 0:
        return []
    files = [ctypes.string_at(array[i]).decode() for i in range(count)]
    for i in range(count):
        allocator.deallocate(array[i], allocator.state)
    allocator.deallocate(ctypes.cast(array, ctypes.c_void_p), allocator.state)
    return files


def parameter_files(node: Node) -> Optional[list[str]]:
    """
    Return the parameter files rcl gave ``node``: its context's (the command line), then its own.

    Read from rcl itself, so a file given by ``ros2 run``, ``ros2 launch`` or a node's
    ``cli_args`` is seen the same way; None when rcl cannot be asked.
    """
    try:
        rcl, rcutils = _rcl()
        options = rcl.rcl_node_get_options(node.handle.pointer).contents
        own = ctypes.addressof(options) + _NodeOptions.arguments.offset  # an rcl_arguments_t
        files = _files_of(rcl, rcutils, own) if options.arguments else []
        if options.use_global_arguments:
            files = _files_of(rcl, rcutils, node.context.handle.pointer) + files
    except (OSError, AttributeError, ValueError):
        return None
    return files


def missing_section_warning(node_fqn: str, files: Sequence[str]) -> Optional[str]:
    """
    Return the warning when none of ``files`` holds a section for ``node_fqn``, else None.

    A section that names no node (``/**``) does not count: it is read by every node.
    """
    if not files:
        return None
    for path in files:
        try:
            with open(path, encoding="utf-8") as stream:
                names = section_names(yaml.load(  # libyaml's parser when there
                    stream, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)))
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            return None  # rcl read it; whatever this reader cannot, it does not judge
        if any(section_applies(n, node_fqn) and not is_wildcard_only(n) for n in names):
            return None
    name = node_fqn.rsplit("/", 1)[-1]
    return (f"no section for {node_fqn} in the parameter file(s) {', '.join(files)}: its own "
            f"parameters keep their built-in defaults (a section '/**/{name}:' applies under any "
            "namespace)")


def strictly_typed(spec: ParamSpec, parameter: Parameter) -> Any:
    """
    Return ``parameter``'s value; ParameterError for integers given to a double array.

    Arrays are declared dynamically typed (for the empty list), so rclpy does not refuse
    integers there as it does for a double scalar: refused here alike, in one line.
    """
    if spec.type == "double_array" and parameter.type_ == Parameter.Type.INTEGER_ARRAY:
        raise ParameterError(spec.name, f"must be of type double_array, got integers "
                                        f"{list(parameter.value)} (ROS 2 reads 1 as an "
                                        "integer: write 1.0)")
    return parameter.value


class NodeParameters(Generic[C]):
    """Declares, reads, validates and applies one node's parameters."""

    def __init__(self, node: Node, parameters: ParameterSet[C],
                 on_change: Callable[[C, frozenset[str]], None] | None = None) -> None:
        self._node = node
        self._set = parameters
        self._on_change = on_change
        warning = missing_section_warning(node.get_fully_qualified_name(),
                                          parameter_files(node) or [])
        if warning is not None:
            node.get_logger().warning(warning)
        for spec in parameters:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
        self.values, self.config = parameters.validate({s.name: self._read(s) for s in parameters})
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _read(self, spec: ParamSpec) -> Any:
        try:
            return strictly_typed(spec, self._node.get_parameter(spec.name))
        except ParameterUninitializedException:  # an empty-array override
            return []

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def _changes(self, params: Sequence[Parameter]) -> dict[str, Any]:
        return {p.name: strictly_typed(self._set[p.name], p)
                for p in params if p.name in self._set}

    def _validate(self, params: Sequence[Parameter]) -> SetParametersResult:
        try:
            changes = self._changes(params)
            if changes:
                self._set.validate({**self.values, **changes})
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply(self, params: Sequence[Parameter]) -> None:
        changes = self._changes(params)
        if not changes:
            return
        self.values, self.config = self._set.validate({**self.values, **changes})
        if self._on_change is not None:
            self._on_change(self.config, frozenset(changes))
