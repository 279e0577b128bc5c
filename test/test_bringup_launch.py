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
launch/paper.launch.py.

Compiles, imports without launch_ros, and names real things (its structure:
test_launch_arguments.py). Where the real launch and launch_ros are importable (a ROS install,
``colcon test``), the launch file runs as ``ros2 launch`` runs it, and a Ctrl-C ends it with
exit code 0 and complete bags.
"""
from __future__ import annotations

import ast
import importlib.util
import os
import py_compile
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from _packaging_helpers import setup_executables
from _polling import wait_until
from visionpf_ros.bringup.system import ALL_NODES

REPO = Path(__file__).resolve().parent.parent
LAUNCH_FILE = REPO / "launch" / "paper.launch.py"


def load_module():
    spec = importlib.util.spec_from_file_location("paper_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_compiles(tmp_path: Path) -> None:
    py_compile.compile(str(LAUNCH_FILE), cfile=str(tmp_path / "paper.launch.pyc"), doraise=True)


def test_importable_without_launch_ros_and_names_real_executables() -> None:
    module = load_module()  # launch/launch_ros are imported in generate_launch_description only
    assert callable(module.generate_launch_description)
    assert module.SYSTEM.names == ALL_NODES  # the bring-up's and the launch file's: one SYSTEM
    assert module.PACKAGE == "visionpf_ros"
    executables = setup_executables()
    for name in module.SYSTEM.names:
        assert name in executables, f"setup.py's EXECUTABLES has no executable {name}"


def test_default_params_file_is_the_shipped_config() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text())
    strings = {n.value for n in ast.walk(tree)
               if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    assert {"config", "paper.yaml", "params_file", "bag_dir"} <= strings
    assert (REPO / "config" / "paper.yaml").is_file()


def test_generate_launch_description_when_launch_ros_is_installed() -> None:
    pytest.importorskip("launch_ros")
    description = load_module().generate_launch_description()
    assert description.entities


# The launch description's structure (arguments, nodes, lifecycle events, the params_file
# check) is tested against recording stand-ins in test_launch_arguments.py.

# What `ros2 launch visionpf_ros paper.launch.py ARGS` runs (ros2launch's own entry point).
LAUNCH_CHILD = """
import sys
from ros2launch.api import launch_a_launch_file
sys.exit(launch_a_launch_file(launch_file_path=sys.argv[1], noninteractive=True,
                              launch_file_arguments=sys.argv[2:]))
"""


@pytest.mark.slow
def test_ctrl_c_of_the_real_launch_exits_0_with_complete_bags(tmp_path: Path) -> None:
    pytest.importorskip("launch_ros")
    pytest.importorskip("ros2launch")
    bag = tmp_path / "bag"
    log = tmp_path / "launch.log"
    with open(log, "wb") as out:
        # a session of its own: the SIGINT goes to the whole group, as a terminal sends it
        child = subprocess.Popen(
            [sys.executable, "-c", LAUNCH_CHILD, str(LAUNCH_FILE), f"bag_dir:={bag}",
             "visualize:=false"], stdin=subprocess.DEVNULL, stdout=out,
            stderr=subprocess.STDOUT, start_new_session=True)
    try:
        needles = ("recording /wheel_torques", ": controlling")
        wait_until(lambda: all(n in log.read_text(errors="replace") for n in needles), 120.0,
                   what=f"the launch to print {needles}", period=0.2,
                   abort=lambda: child.poll() is not None and f"launch exited {child.poll()}",
                   detail=lambda: log.read_text(errors="replace")[-3000:])
        os.killpg(child.pid, signal.SIGINT)
        rc = child.wait(timeout=60)
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait()
    text = log.read_text(errors="replace")
    assert rc == 0, text[-3000:]
    assert "Caught exception" not in text and "Traceback" not in text, text[-3000:]
    assert "process has died" not in text, text[-3000:]
    assert (bag / "metadata.yaml").is_file(), sorted(p.name for p in tmp_path.rglob("*"))
