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
ROS 2 parameter files: read with rclpy, merged, and written for the nodes' ``--params-file``.

Reading types every value as rclpy does (:func:`rclpy.parameter.get_parameter_value`, what
``parameter_dict_from_yaml_file`` does per section, for all sections of one parse), and the
nodes always get their parameters from files through rcl (``--params-file`` in their
``cli_args`` or on their command line), so a file behaves as with ``ros2 run`` and
``ros2 launch``. What is here besides: a tree of plain values per node section, merging
overrides into it, and writing it (or an overlay of overrides) as a parameter file.

rclpy re-reads every value from its ``str()``: a float that prints in exponent form
(``0.00001`` -> ``1e-05``) comes back as a string. Write such values with a decimal point and an
exponent (``1.0e-05``); the test of the shipped files compares this reader with rcl's.
"""
from __future__ import annotations

import copy
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Container, Iterator, Mapping, Sequence

import yaml

from visionpf_ros.core.parameters import (ANY_NODE, ROS_PARAMETERS, is_wildcard_only,
                                          section_applies)

if TYPE_CHECKING:
    from rclpy.parameter import Parameter

WILDCARD = ANY_NODE

# section name as written in the file (e.g. "controller", "/**/controller", "/**")
# -> {parameter name (nested mappings dotted): value}
ParameterTree = dict[str, dict[str, Any]]


# libyaml's parser when PyYAML has it (the same documents, about ten times faster)
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_PARSED: dict[str, ParameterTree] = {}  # file text -> its tree (the last few files)
PARSED_FILES = 8


def read_yaml(path: str | os.PathLike[str], what: str) -> Any:
    """Load a YAML document; a missing file or bad YAML is an error naming ``what`` it is."""
    path = Path(path)
    try:
        return yaml.load(path.read_text(encoding="utf-8"), Loader=SAFE_LOADER)
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} not found: {path}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{what} {path} is not valid YAML: {exc}") from exc


def load_parameter_file(path: str | os.PathLike[str]) -> ParameterTree:
    """
    Read every node section of a parameter file with rclpy, as plain Python values.

    The tree's keys are the sections' names as written (``/**``, ``/**/controller``,
    ``controller``), in the file's order; :func:`node_parameters` applies rcl's rules.
    A file whose text was read before in this process is not parsed again (a copy of its
    tree is returned).
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"parameter file not found: {Path(path)}") from None
    if text not in _PARSED:
        tree = _parse_parameter_file(path)
        _PARSED[text] = tree
        while len(_PARSED) > PARSED_FILES:
            del _PARSED[next(iter(_PARSED))]
    return copy.deepcopy(_PARSED[text])


def _parse_parameter_file(path: str | os.PathLike[str]) -> ParameterTree:
    """
    Parse a parameter file once, each value typed by rclpy as it reads a file.

    What :func:`rclpy.parameter.parameter_dict_from_yaml_file` does for one section (nested
    names joined with dots, every value re-read from its ``str()`` by
    :func:`rclpy.parameter.get_parameter_value`), for all sections of one parse.
    """
    from rclpy.parameter import (PARAMETER_SEPARATOR_STRING, get_parameter_value,
                                 parameter_value_to_python)

    def leaves(prefix: str, values: Mapping[str, Any]) -> Iterator[tuple[str, Any]]:
        for name, value in values.items():
            full = prefix + name  # TypeError for a name that is no string, as in rclpy
            if isinstance(value, dict):
                yield from leaves(full + PARAMETER_SEPARATOR_STRING, value)
            else:
                yield full, value

    document = read_yaml(path, "parameter file")
    if document is None:
        return {}
    if not isinstance(document, Mapping):
        raise ValueError(f"{path}: expected a mapping of node names, "
                         f"got {type(document).__name__}")
    tree: ParameterTree = {}
    for section, content in document.items():
        try:
            if not isinstance(content, dict) or "ros__parameters" not in content:
                raise RuntimeError(f"YAML file is not a valid ROS parameter file for node "
                                   f"{section}")
            if not isinstance(content["ros__parameters"], dict):
                raise TypeError("ros__parameters is no mapping")
            tree[str(section)] = {
                name: parameter_value_to_python(get_parameter_value(str(value)))
                for name, value in leaves("", content["ros__parameters"])}
        except (RuntimeError, TypeError) as exc:
            raise ValueError(f"{path}: section {section!r} is not a ROS parameter section "
                             f"({exc})") from exc
    return tree


def _section_key(tree: Mapping[str, Any], node: str) -> str:
    """
    Return the key of ``node``'s own section in ``tree``.

    The last section that names it in any namespace (``/**/node``) or in the root one
    (``/node``); a new section is ``/**/node``.
    """
    bare = node.strip("/")
    for key in reversed(list(tree)):
        if key in (f"/**/{bare}", f"/{bare}", bare):
            return key
    return f"{WILDCARD}/{bare}"


def node_parameters(tree: ParameterTree, node_name: str, namespace: str = "/",
                    declared: Container[str] | None = None) -> dict[str, Any]:
    """
    Return the values a node named ``node_name`` gets from ``tree``, as rcl gives them.

    Every section that applies to the node's fully qualified name (``/**``, then
    ``/**/node_name``, ``/node_name``, ...), in the file's order: a later one overrides.
    With ``declared`` (the node's parameter names), a value of a section for every node
    (``/**``) that the node does not declare is left out, as the node ignores it.
    """
    fqn = f"{namespace.rstrip('/')}/{node_name.strip('/')}"
    merged: dict[str, Any] = {}
    for key, values in tree.items():
        if section_applies(key, fqn):
            if declared is not None and is_wildcard_only(key):
                values = {k: v for k, v in values.items() if k in declared}
            merged.update(values)
    return merged


def merge_trees(base: ParameterTree, overrides: Mapping[str, Mapping[str, Any]]) -> ParameterTree:
    """Return a copy of ``base`` with per-node ``overrides`` applied (new nodes/keys are added)."""
    merged = copy.deepcopy(base)
    for node, values in overrides.items():
        key = WILDCARD if node in (WILDCARD, "**") else _section_key(merged, node)
        merged.setdefault(key, {}).update(copy.deepcopy(dict(values)))
    return merged


def to_parameters(values: Mapping[str, Any]) -> list["Parameter"]:
    """
    Convert ``{name: value}`` to rclpy Parameters; ValueError for what is no parameter.

    rclpy infers the type and rejects what a parameter cannot hold, e.g. a mapping or a list
    of mixed types; None, which rcl would read back from a file as the string "null", is
    rejected here.
    """
    from rclpy.parameter import Parameter

    params = []
    for name, value in values.items():
        try:
            if value is None:
                raise TypeError("unset")
            params.append(Parameter(name, value=value))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"parameter {name}: {value!r} is no parameter value ({exc})") from exc
    return params


def dump_parameter_file(tree: ParameterTree) -> str:
    """Dump a ``--params-file`` YAML for ``tree``; dotted names become nested mappings again."""
    document: dict[str, Any] = {}
    for node, values in tree.items():
        nested: dict[str, Any] = {}
        for name, value in values.items():
            *parents, leaf = name.split(".")
            level = nested
            for part in parents:
                level = level.setdefault(part, {})
            level[leaf] = value
        document[node] = {ROS_PARAMETERS: nested}
    return yaml.safe_dump(document, default_flow_style=False, sort_keys=False)


def write_parameter_file(path: str | os.PathLike[str], tree: ParameterTree) -> Path:
    """Write ``tree`` as a parameter file at ``path``; returns the path."""
    path = Path(path)
    path.write_text(dump_parameter_file(tree), encoding="utf-8")
    return path


@contextmanager
def overlay_file(overrides: Mapping[str, Mapping[str, Any]]) -> Iterator[Path | None]:
    """
    Yield a temporary parameter file holding ``overrides`` (None when there are none).

    It is meant as a second ``--params-file`` after the base file: rcl applies the later
    file's values.
    """
    if not any(overrides.values()):
        yield None
        return
    for node, values in overrides.items():
        try:  # a clear error here rather than rcl's parse error in a node
            to_parameters(values)
        except ValueError as exc:
            raise ValueError(f"{node}: {exc}") from None
    handle = tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="visionpf_params_",
                                         delete=False, encoding="utf-8")
    try:
        with handle:
            handle.write(dump_parameter_file(merge_trees({}, overrides)))
        yield Path(handle.name)
    finally:
        os.unlink(handle.name)


def ros_arguments(params_files: Sequence[str | os.PathLike[str]]) -> list[str]:
    """``--ros-args --params-file F ...``: later files override earlier ones (rcl)."""
    if isinstance(params_files, (str, os.PathLike)):
        params_files = [params_files]
    arguments = ["--ros-args"]
    for path in params_files:
        arguments += ["--params-file", str(path)]
    return arguments
