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
Parameter files of the bring-up: read with rclpy, merged, written, and read back by rcl.

rcl (a node's ``--params-file``) is the reference: what the bring-up writes must give a node the
values it was meant to, and this module's reader must agree with rcl on the shipped files.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.system import ALL_NODES, config_file, default_params_file, parse_set
from visionpf_ros.core.parameters import section_applies

REPO = Path(__file__).resolve().parent.parent

EXAMPLE = """
/**:
  ros__parameters:
    use_sim_time: true
    shared: 1
controller:
  ros__parameters:
    mode: dynamic
    mass: 5.0
    shared: 2
    gains:
      k_theta: 1.5
    names: [a, b]
    limits: [1.0, 2.5]
/line_detector:
  ros__parameters:
    use_sim_time: false
"""


def write(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def rcl_values(context, name: str, files: list[Path], names: list[str],
               namespace: str = "/") -> dict[str, Any]:
    """Return what rcl gives node ``name`` from ``files`` (``--params-file``, in order)."""
    from rclpy.node import Node

    node = Node(name, context=context,
                cli_args=paramfile.ros_arguments(files) + ["-r", f"__ns:={namespace}"],
                automatically_declare_parameters_from_overrides=True)
    try:
        return {n: node.get_parameter(n).value for n in names if node.has_parameter(n)}
    finally:
        node.destroy_node()


def test_sections_wildcard_nesting_and_types(tmp_path: Path) -> None:
    tree = paramfile.load_parameter_file(write(tmp_path, EXAMPLE))
    assert set(tree) == {"/**", "controller", "/line_detector"}
    ctrl = paramfile.node_parameters(tree, "controller")
    assert ctrl == {"use_sim_time": True, "shared": 2, "mode": "dynamic", "mass": 5.0,
                    "gains.k_theta": 1.5, "names": ["a", "b"], "limits": [1.0, 2.5]}
    assert type(ctrl["shared"]) is int and type(ctrl["mass"]) is float  # 5 vs 5.0, as in rcl
    assert paramfile.node_parameters(tree, "line_detector") == {"use_sim_time": False, "shared": 1}
    assert paramfile.node_parameters(tree, "nobody") == {"use_sim_time": True, "shared": 1}


def test_merge_write_and_rcl_reads_what_was_meant(tmp_path: Path, ros_context) -> None:
    base = paramfile.load_parameter_file(write(tmp_path, EXAMPLE))
    merged = paramfile.merge_trees(base, {"controller": {"mode": "adaptive"},
                                          "line_detector": {"min_contrast": 9.0},
                                          "recorder": {"bag_dir": "b", "topics": ["/odom"]}})
    assert base["controller"]["mode"] == "dynamic"  # the base is not modified
    assert "line_detector" not in merged and merged["/line_detector"]["min_contrast"] == 9.0
    path = paramfile.write_parameter_file(tmp_path / "merged.yaml", merged)
    document = yaml.safe_load(path.read_text())
    assert document["controller"]["ros__parameters"]["gains"] == {"k_theta": 1.5}
    assert paramfile.load_parameter_file(path) == merged
    got = rcl_values(ros_context, "controller", [path],
                     ["mode", "mass", "shared", "gains.k_theta", "limits", "use_sim_time"])
    assert got == {"mode": "adaptive", "mass": 5.0, "shared": 2, "gains.k_theta": 1.5,
                   "limits": [1.0, 2.5], "use_sim_time": True}
    assert rcl_values(ros_context, "recorder", [path], ["bag_dir", "topics"]) == {
        "bag_dir": "b", "topics": ["/odom"]}


def test_overlay_file_overrides_the_base_in_rcl(tmp_path: Path, ros_context) -> None:
    base = write(tmp_path, EXAMPLE)
    with paramfile.overlay_file({"controller": {"mass": 7.5, "mode": "kinematic"}}) as overlay:
        assert overlay is not None and overlay.is_file()
        got = rcl_values(ros_context, "controller", [base, overlay], ["mass", "mode", "shared"])
    assert got == {"mass": 7.5, "mode": "kinematic", "shared": 2}
    assert not overlay.exists()  # removed afterwards
    with paramfile.overlay_file({"controller": {}}) as nothing:
        assert nothing is None
    with pytest.raises(ValueError, match="controller: parameter limits"):
        with paramfile.overlay_file({"controller": {"limits": [1, 2.5]}}):
            pass  # rcl rejects mixed lists; the overlay says so first


@pytest.mark.parametrize("name", ["paper.yaml", "track.yaml", "tilted.yaml"])
@pytest.mark.parametrize("namespace", ["/", "/robot1", "/fleet/robot2"])
def test_reader_agrees_with_rcl_on_the_shipped_file(name: str, namespace: str,
                                                    ros_context) -> None:
    path = config_file(name)
    tree = paramfile.load_parameter_file(path)
    for node in ALL_NODES:
        ours = paramfile.node_parameters(tree, node, namespace)
        if node != "visualizer":  # not every scenario configures the view
            assert "use_sim_time" in ours, f"config/{name}: no {node} section under {namespace}"
        assert ours == paramfile.node_parameters(tree, node)  # the same under any namespace
        theirs = rcl_values(ros_context, node, [path], list(ours), namespace)
        assert ours == theirs, node
        # the same types too (1 == 1.0 in Python, but not for a parameter)
        assert {n: type(v) for n, v in ours.items()} == {n: type(v) for n, v in theirs.items()}


SECTIONS = ("controller", "/controller", "/**/controller", "/*/controller", "/**", "/**/*",
            "/robot1/controller", "/**/robot1/controller", "/*", "/**/other")


@pytest.mark.parametrize("namespace", ["/", "/robot1", "/fleet/robot1"])
def test_which_section_applies_follows_rcl(namespace: str, tmp_path: Path, ros_context) -> None:
    fqn = f"{namespace.rstrip('/')}/controller"
    for i, section in enumerate(SECTIONS):
        path = write(tmp_path, f"{section}:\n  ros__parameters:\n    x: {i}\n", f"s{i}.yaml")
        got = rcl_values(ros_context, "controller", [path], ["x"], namespace)
        assert ("x" in got) == section_applies(section, fqn), (section, fqn)
        assert paramfile.node_parameters(paramfile.load_parameter_file(path), "controller",
                                         namespace) == got


@pytest.mark.parametrize("name", ["paper.yaml", "tilted.yaml"])
def test_command_line_overrides_win_over_the_shipped_file(name: str, ros_context) -> None:
    # rcl puts -p into its /** section, ordered where /** first appears: the shipped files
    # give every node's values under /**/* so that /** (after the node sections) wins
    from rclpy.node import Node

    args = paramfile.ros_arguments([config_file(name)]) + [
        "-p", "v_d:=0.25", "-p", "camera_d:=0.05", "-r", "__ns:=/robot1"]
    node = Node("controller", context=ros_context, cli_args=args,
                automatically_declare_parameters_from_overrides=True)
    try:
        assert node.get_parameter("v_d").value == 0.25  # in the node's own section
        assert node.get_parameter("camera_d").value == 0.05  # in the mount's section
    finally:
        node.destroy_node()


def test_a_later_section_overrides_the_wildcard_as_in_rcl(tmp_path: Path, ros_context) -> None:
    text = ("/**:\n  ros__parameters:\n    x: 1\n    y: 1\n"
            "/**/controller:\n  ros__parameters:\n    x: 2\n")
    path = write(tmp_path, text)
    tree = paramfile.load_parameter_file(path)
    for namespace in ("/", "/robot1"):
        got = rcl_values(ros_context, "controller", [path], ["x", "y"], namespace)
        assert got == {"x": 2, "y": 1} == paramfile.node_parameters(tree, "controller", namespace)
    # an override goes into the node's own section, which then still applies anywhere
    merged = paramfile.merge_trees(tree, {"controller": {"y": 3}, "recorder": {"z": 4}})
    assert list(merged) == ["/**", "/**/controller", "/**/recorder"]
    assert paramfile.node_parameters(merged, "controller", "/robot1") == {"x": 2, "y": 3}


@pytest.mark.parametrize("text, message", [
    ("controller: 3\n", "section 'controller' is not a ROS parameter section"),
    ("controller:\n  other: {}\n", "section 'controller' is not a ROS parameter section"),
    ("- a\n", "expected a mapping of node names"),
    ("a: [\n", "not valid YAML"),
])
def test_bad_files_are_clear_errors(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        paramfile.load_parameter_file(write(tmp_path, text))


def test_missing_file() -> None:
    with pytest.raises(FileNotFoundError, match="parameter file not found"):
        paramfile.load_parameter_file("/nonexistent/p.yaml")


def test_to_parameters_types_and_rejections() -> None:
    from rclpy.parameter import Parameter

    params = {p.name: p for p in paramfile.to_parameters(
        {"m": 5.0, "n": 3, "b": True, "s": "x", "l": [1.0, 2.5], "sl": ["a"]})}
    assert params["m"].type_ == Parameter.Type.DOUBLE
    assert params["n"].type_ == Parameter.Type.INTEGER
    assert params["b"].type_ == Parameter.Type.BOOL
    assert params["s"].type_ == Parameter.Type.STRING
    assert params["l"].type_ == Parameter.Type.DOUBLE_ARRAY
    assert params["sl"].type_ == Parameter.Type.STRING_ARRAY
    for bad in ({"x": {"nested": 1}}, {"x": None}, {"x": [1, "a"]}):
        with pytest.raises(ValueError, match="parameter x: .* is no parameter value"):
            paramfile.to_parameters(bad)


def test_default_params_file_is_the_shipped_config() -> None:
    # the source tree's, or its installed copy when an ament prefix has the package
    assert default_params_file().read_bytes() == (REPO / "config" / "paper.yaml").read_bytes()


def test_set_option_parser() -> None:
    parsed = parse_set(["controller.mass=5.0", "controller.mode=dynamic", "sim_node.duration=3"])
    assert parsed == {"controller": {"mass": 5.0, "mode": "dynamic"}, "sim_node": {"duration": 3}}
    with pytest.raises(ValueError, match="node.parameter=value"):
        parse_set(["mass=5"])


def test_a_file_read_again_is_the_same_tree_and_an_edit_is_read_anew(tmp_path):
    file = tmp_path / "params.yaml"
    file.write_text("controller:\n  ros__parameters:\n    gamma: 0.5\n", encoding="utf-8")
    first = paramfile.load_parameter_file(file)
    first["controller"]["gamma"] = 9.0  # the caller's copy: the next read is not changed
    assert paramfile.load_parameter_file(file) == {"controller": {"gamma": 0.5}}
    file.write_text("controller:\n  ros__parameters:\n    gamma: 0.75\n", encoding="utf-8")
    assert paramfile.load_parameter_file(file) == {"controller": {"gamma": 0.75}}
    file.write_text("controller: [1, 2\n", encoding="utf-8")
    with pytest.raises(ValueError, match="not valid YAML"):
        paramfile.load_parameter_file(file)
