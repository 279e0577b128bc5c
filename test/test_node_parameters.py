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

"""The declarative parameter layer, ROS half: descriptors, start-up values, ros2 param set."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

from visionpf_ros.core.parameters import ParameterSet, ParamSpec
from visionpf_ros.nodes.parameters import (NodeParameters, descriptor, missing_section_warning,
                                           parameter_files)

SPECS = ParameterSet(
    (ParamSpec("gain", 2.0, "a gain", unit="1/s", low=0.1, high=10.0),
     ParamSpec("mode", "slow", "how fast", choices=("slow", "fast")),
     ParamSpec("topics", ["/a"], "topics to use"),
     ParamSpec("period", 5, "a period", low=1, high=100, read_only=True)),
    builder=lambda v: _build(v))


def _build(values: dict[str, Any]) -> dict[str, Any]:
    if values["mode"] == "fast" and values["gain"] < 1.0:
        raise ValueError("gain must be >= 1 when fast")
    return dict(values)


def _node(context: Any, overrides: list[Parameter] | None = None) -> tuple[Node, NodeParameters,
                                                                           list]:
    node = Node("params_test", context=context, parameter_overrides=overrides or [])
    changes: list = []
    return node, NodeParameters(node, SPECS, lambda c, names: changes.append((c, names))), changes


def test_descriptors_carry_type_unit_range_and_read_only() -> None:
    d = descriptor(SPECS["gain"])
    assert d.type == ParameterType.PARAMETER_DOUBLE and "[1/s]" in d.description
    assert (d.floating_point_range[0].from_value,
            d.floating_point_range[0].to_value) == (0.1, 10.0)
    d = descriptor(SPECS["period"])
    assert d.read_only and d.integer_range[0].step == 1
    assert descriptor(SPECS["topics"]).dynamic_typing


def test_start_up_overrides_are_validated(ros_context: Any) -> None:
    node, params, _ = _node(ros_context, [Parameter("gain", value=4.5),
                                          Parameter("topics", value=[])])
    try:
        assert params.config["gain"] == 4.5 and params["topics"] == []
    finally:
        node.destroy_node()
    node = Node("params_bad", context=ros_context,
                parameter_overrides=[Parameter("mode", value="medium")])
    try:
        with pytest.raises(ValueError, match=r"mode: must be one of \['slow', 'fast'\]"):
            NodeParameters(node, SPECS)
    finally:
        node.destroy_node()


def test_integers_for_doubles_are_refused_alike_in_a_scalar_and_an_array(
        ros_context: Any) -> None:
    specs = ParameterSet((ParamSpec("gain", 2.0, "a gain"),
                          ParamSpec("points", [0.0, 1.0], "x, y pairs")), builder=dict)
    for override, match in ((Parameter("gain", value=3), "gain"),
                            (Parameter("points", value=[0, 2]),
                             r"points: must be of type double_array, got integers \[0, 2\]")):
        node = Node("params_ints", context=ros_context, parameter_overrides=[override])
        try:
            # rclpy refuses the scalar itself (strict typing); the runner says either in a line
            with pytest.raises((ValueError, InvalidParameterTypeException), match=match):
                NodeParameters(node, specs)
        finally:
            node.destroy_node()
    node = Node("params_ints", context=ros_context)
    try:
        params = NodeParameters(node, specs)
        result = node.set_parameters([Parameter("points", value=[1, 2])])[0]
        assert not result.successful and "got integers [1, 2]" in result.reason
        assert node.set_parameters([Parameter("points", value=[1.0, 2.0])])[0].successful
        assert params["points"] == [1.0, 2.0]
    finally:
        node.destroy_node()


def test_param_set_is_rejected_with_the_reason_or_applied(ros_context: Any) -> None:
    node, params, changes = _node(ros_context)
    try:
        result = node.set_parameters([Parameter("mode", value="medium")])[0]
        assert not result.successful and "must be one of" in result.reason
        result = node.set_parameters_atomically([Parameter("mode", value="fast"),
                                                 Parameter("gain", value=0.5)])
        assert not result.successful and "gain must be >= 1 when fast" in result.reason
        assert node.get_parameter("mode").value == "slow" and changes == []
        result = node.set_parameters([Parameter("gain", value=0.5)])[0]
        assert result.successful
        assert params["gain"] == 0.5 and changes == [(params.config, frozenset({"gain"}))]
        result = node.set_parameters([Parameter("mode", value="fast")])[0]
        assert not result.successful and "gain must be >= 1 when fast" in result.reason
        result = node.set_parameters([Parameter("period", value=7)])[0]
        assert not result.successful and "read-only" in result.reason
    finally:
        node.destroy_node()


def _section_file(tmp_path: Path, section: str, name: str) -> Path:
    path = tmp_path / name
    path.write_text(f"/**:\n  ros__parameters:\n    gain: 3.0\n"
                    f"{section}:\n  ros__parameters:\n    mode: fast\n")
    return path


@pytest.mark.parametrize("section, namespace, warned", [
    ("params_test", "/", False),
    ("params_test", "/robot1", True),        # issue 31: silently the defaults before
    ("/**/params_test", "/robot1", False),
    ("/*/params_test", "/robot1", False),
    ("/**/other", "/", True),                 # /** alone is no section for this node
])
def test_a_node_warns_once_when_no_section_of_its_files_is_for_it(
        section: str, namespace: str, warned: bool, tmp_path: Path, capfd: Any) -> None:
    own = _section_file(tmp_path, section, "own.yaml")
    context = rclpy.Context()
    # the file on the command line (the context's arguments), as ros2 run gives it
    rclpy.init(args=["test", "--ros-args", "--params-file", str(own)], context=context)
    try:
        node = Node("params_test", context=context, namespace=namespace)
        assert parameter_files(node) == [str(own)]
        capfd.readouterr()
        try:
            params = NodeParameters(node, SPECS)
            assert params["gain"] == 3.0  # the /** section applies anyhow
            assert (params["mode"] == "fast") != warned
        finally:
            node.destroy_node()
        lines = [line for line in capfd.readouterr().err.splitlines() if "no section" in line]
        assert len(lines) == (1 if warned else 0), lines
        if warned:
            assert f"{namespace.rstrip('/')}/params_test" in lines[0] and str(own) in lines[0]
            assert "/**/params_test:" in lines[0]
    finally:
        rclpy.shutdown(context=context)


def test_parameter_files_are_the_command_lines_then_the_nodes_own(tmp_path: Path) -> None:
    first = _section_file(tmp_path, "/**/a", "first.yaml")
    second = _section_file(tmp_path, "/**/b", "second.yaml")
    context = rclpy.Context()
    rclpy.init(args=["test", "--ros-args", "--params-file", str(first)], context=context)
    try:
        node = Node("b", context=context, cli_args=["--ros-args", "--params-file", str(second)])
        try:
            assert parameter_files(node) == [str(first), str(second)]
            assert missing_section_warning(node.get_fully_qualified_name(),
                                           parameter_files(node)) is None
        finally:
            node.destroy_node()
        node = Node("c", context=context, use_global_arguments=False)
        try:
            assert parameter_files(node) == []
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    assert missing_section_warning("/c", []) is None  # no file given: defaults on purpose
