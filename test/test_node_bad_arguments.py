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
A parameter file rclpy cannot read stops every node's main() with one line and status 2.

Each executable runs in its own process, as ``./run.sh controller --ros-args --params-file
bad.yaml`` does: one line on stderr naming the file and what is wrong, no traceback.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from visionpf_ros.nodes import ros_arguments

REPO = Path(__file__).resolve().parent.parent
MAINS = {
    "controller": "visionpf_ros.nodes.controller",
    "line_detector": "visionpf_ros.nodes.line_detector",
    "visualizer": "visionpf_ros.nodes.visualizer",
    "recorder": "visionpf_ros.nodes.recorder",
    "sim_node": "sim_node.node",
}
NOT_YAML = "controller:\n  ros__parameters: [mass, 5.0\n    gamma: : 0.5\n"


def test_every_node_names_a_parameter_file_that_is_not_yaml(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(NOT_YAML)
    procs = {name: subprocess.Popen(
        [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())",
         "--ros-args", "--params-file", str(bad)], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
        for name, module in MAINS.items()}
    for name, proc in procs.items():
        try:
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        lines = (out + err).strip().splitlines()
        assert proc.returncode == 2, (name, lines)
        assert lines == [f"{name}: parameter file {bad} is not YAML: expected ',' or ']', "
                         "but got ':' (line 3, column 10)"], name


@pytest.mark.parametrize("content, expected", [
    (None, "cannot be read: No such file or directory"),
    (b"\xff\xfe\x00", "is not UTF-8 text (byte 0)"),
    ("\tcontroller: 1\n", "is not YAML: found character '\\t' that cannot start any token "
                          "(line 1, column 1)"),
    ("just a word\n", "is no parameter file: its top level is a str, not '<node name>: "
                      "ros__parameters: ...'"),
    ("controller: 3\n", "is invalid: Cannot have a value before ros__parameters at line 1"),
])
def test_each_unreadable_parameter_file_is_one_line_naming_it(tmp_path: Path, content,
                                                              expected: str) -> None:
    path = tmp_path / "params.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    found = ros_arguments.problem(["node", "--ros-args", "--params-file", str(path)])
    assert found == f"parameter file {path} {expected}"


def test_the_shipped_parameter_files_and_plain_arguments_pass() -> None:
    shipped = [p for p in sorted((REPO / "config").glob("*.yaml"))
               if "ros__parameters" in p.read_text()]
    assert len(shipped) >= 3
    for path in shipped:
        assert ros_arguments.problem(["node", "--ros-args", "--params-file", str(path)]) is None
    assert ros_arguments.problem(["node", "--executor", "single", "--ros-args", "-p",
                                  "use_sim_time:=true"]) is None
    assert ros_arguments.problem(["node", "--ros-args", "-p", "a"]).startswith(
        "invalid ROS arguments: Couldn't parse parameter override rule: '-p a'")
