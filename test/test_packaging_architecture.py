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
Architecture rules, checked on the source (ast), so a violation fails before anything runs.

- Algorithms are plain Python: no rclpy under visionpf_ros/core/, visionpf_ros/recording/,
  sim_node/physics.py, sim_node/render.py. The core does not see ROS messages either
  (nodes convert messages to plain values).
- The robot software does not depend on the simulator: nothing in visionpf_ros/ imports
  sim_node or pymunk. The bring-up and the sweep reach the simulator through its plug-ins
  (visionpf_ros/plugins.py), loaded only when a system with sim_node is built or a core run
  made (checked in a fresh interpreter).
- The simulator sits below the tools: sim_node/ imports nothing from visionpf_ros.sweep or
  visionpf_ros.experiment (what both share is visionpf_ros.core.run_metrics).
- No import by name (``importlib.import_module("x")``, ``__import__("x")``) of another
  top-level package: that would hide a dependency from these checks.
- Figures and progress bars are the experiments': matplotlib and tqdm are imported only under
  visionpf_ros/experiment/ and visionpf_ros/sweep/, and only when a figure is drawn or a bar
  shown, so the nodes and the bring-up (and ``plot --help``) never load them.
"""
from __future__ import annotations

import subprocess
import sys

from _packaging_helpers import (REPO_ROOT, ImportSite, imports_in_source, imports_under,
                                python_files)

# sim_node's ROS-free modules: everything but the node and its outgoing messages
SIM_ALGORITHMS = ("sim_node/physics.py", "sim_node/render.py", "sim_node/config.py",
                  "sim_node/lockstep.py", "sim_node/odometry.py", "sim_node/simulation.py",
                  "sim_node/host.py", "sim_node/start_gate.py", "sim_node/floors.py")
RCLPY_FREE = ("visionpf_ros/core", "visionpf_ros/recording", *SIM_ALGORITHMS)
MESSAGE_FREE = ("visionpf_ros/core", *SIM_ALGORITHMS)
ROS_MESSAGE_PACKAGES = frozenset({
    "std_msgs", "sensor_msgs", "geometry_msgs", "nav_msgs", "rosgraph_msgs", "rcl_interfaces",
    "builtin_interfaces", "diagnostic_msgs", "visualization_msgs", "tf2_msgs", "tf2_ros",
})
SIMULATOR_ONLY = frozenset({"sim_node", "pymunk"})
TOOLS = ("visionpf_ros.sweep", "visionpf_ros.experiment")  # what uses the simulator
EXPERIMENT_ONLY = frozenset({"matplotlib", "mpl_toolkits", "tqdm"})
EXPERIMENT_DIR = REPO_ROOT / "visionpf_ros" / "experiment"
EXPERIMENT_DIRS = (EXPERIMENT_DIR, REPO_ROOT / "visionpf_ros" / "sweep")


def violations(sites: list[ImportSite], forbidden: frozenset[str]) -> list[str]:
    return [str(site) for site in sites if site.top in forbidden]


def test_checker_sees_every_import_form() -> None:
    source = (
        "import rclpy.node\nfrom pymunk import Body\n"
        "def lazy():\n    import sim_node.physics as p\n    return __import__('rclpy')\n"
        "from . import sibling\n"
    )
    sites = imports_in_source(source, REPO_ROOT / "visionpf_ros" / "core" / "example.py")
    assert [s.module for s in sites] == ["rclpy.node", "pymunk", "sim_node.physics", "rclpy"]
    assert [s.by_name for s in sites] == [False, False, False, True]
    assert len(violations(sites, frozenset({"rclpy"}))) == 2
    tools = imports_in_source("from visionpf_ros.sweep.worker import Job\n"
                              "import visionpf_ros.experiment.bagdata\n"
                              "import visionpf_ros.core.run_metrics\n",
                              REPO_ROOT / "sim_node" / "example.py")
    assert len(tool_imports(tools)) == 2
    by_name = imports_in_source("import importlib\nimportlib.import_module('sim_node.node')\n"
                                "importlib.import_module('visionpf_ros.nodes.controller')\n",
                                REPO_ROOT / "visionpf_ros" / "example.py")
    assert [s.module for s in imports_of_other_packages_by_name(by_name)] == ["sim_node.node"]


def test_core_exists_so_the_rules_bite() -> None:
    assert list(python_files("visionpf_ros/core")), "visionpf_ros/core/ has no Python files"


def test_algorithms_do_not_import_rclpy() -> None:
    found = violations(imports_under(*RCLPY_FREE), frozenset({"rclpy"}))
    assert not found, "rclpy imported in plain-Python algorithm code:\n" + "\n".join(found)


def test_core_does_not_import_ros_messages() -> None:
    found = violations(imports_under(*MESSAGE_FREE), ROS_MESSAGE_PACKAGES)
    assert not found, "ROS messages belong in the nodes, not the algorithms:\n" + "\n".join(found)


def test_robot_software_does_not_import_the_simulator() -> None:
    found = violations(imports_under("visionpf_ros"), SIMULATOR_ONLY)
    assert not found, "visionpf_ros/ must not depend on the simulator:\n" + "\n".join(found)


def tool_imports(sites: list[ImportSite]) -> list[str]:
    return [str(site) for site in sites
            if any(site.module == tool or site.module.startswith(tool + ".") for tool in TOOLS)]


def imports_of_other_packages_by_name(sites: list[ImportSite]) -> list[ImportSite]:
    """Return the imports by literal name of a top-level package not the importing file's."""
    return [site for site in sites if site.by_name
            and site.top != site.path.relative_to(REPO_ROOT).parts[0]]


def test_the_simulator_does_not_import_the_tools() -> None:
    sites = imports_under("sim_node")
    assert any(site.module.startswith("visionpf_ros.") for site in sites), "scanner broken?"
    found = tool_imports(sites)
    assert not found, "sim_node/ must not depend on the sweep or the experiment:\n" + \
        "\n".join(found)


def test_no_import_by_name_of_another_package() -> None:
    found = imports_of_other_packages_by_name(imports_under("visionpf_ros", "sim_node",
                                                            "launch"))
    assert not found, ("import by name hides a dependency (use a plug-in, "
                       "visionpf_ros/plugins.py):\n" + "\n".join(map(str, found)))


def test_plotting_and_progress_libraries_only_in_the_experiment() -> None:
    sites = imports_under("visionpf_ros", "sim_node", "launch")
    assert any(site.path.is_relative_to(EXPERIMENT_DIR) and site.top in EXPERIMENT_ONLY
               for site in sites), "no matplotlib import found at all: scanner broken?"
    found = [str(site) for site in sites if site.top in EXPERIMENT_ONLY
             and not any(site.path.is_relative_to(d) for d in EXPERIMENT_DIRS)]
    assert not found, ("matplotlib/tqdm outside visionpf_ros/experiment/ and sweep/:\n"
                       + "\n".join(found))


def test_importing_nodes_bringup_and_experiment_loads_neither_plots_nor_simulator() -> None:
    """Lazy imports, checked where they happen: in a fresh interpreter."""
    modules = ("visionpf_ros.nodes.controller", "visionpf_ros.nodes.line_detector",
               "visionpf_ros.nodes.recorder", "visionpf_ros.bringup.system",
               "visionpf_ros.experiment.run", "visionpf_ros.experiment.plots",
               "visionpf_ros.sweep.cli")
    probe = (f"import sys\nfor m in {modules!r}:\n    __import__(m)\n"
             f"print(sorted(m for m in {sorted(EXPERIMENT_ONLY | SIMULATOR_ONLY)!r}"
             " if m in sys.modules))\n")
    result = subprocess.run([sys.executable, "-c", probe], cwd=REPO_ROOT, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip() == "[]", f"loaded at import time: {result.stdout.strip()}"


# The files of the five nodes: thin ROS shells of the algorithms.
NODE_FILES = ("visionpf_ros/nodes/controller.py", "visionpf_ros/nodes/line_detector.py",
              "visionpf_ros/nodes/recorder.py", "visionpf_ros/nodes/visualizer.py",
              "sim_node/node.py")
MAX_NODE_LINES = 200


def test_node_files_are_thin_shells() -> None:
    sizes = {name: len((REPO_ROOT / name).read_text().splitlines()) for name in NODE_FILES}
    too_long = {name: n for name, n in sizes.items() if n > MAX_NODE_LINES}
    assert not too_long, (f"node files over {MAX_NODE_LINES} lines (move logic to core or a "
                          f"shared module): {too_long}")
