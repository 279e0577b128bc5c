"""Architecture rules, checked on the source (ast), so a violation fails before anything runs.

- Algorithms are plain Python: no rclpy under visionpf_ros/core/, visionpf_ros/recording/,
  sim_node/physics.py, sim_node/render.py. The core does not see ROS messages either
  (nodes convert messages to plain values).
- The robot software does not depend on the simulator: nothing in visionpf_ros/ imports
  sim_node or pymunk.
"""
from __future__ import annotations

from _packaging_helpers import REPO_ROOT, ImportSite, imports_in_source, imports_under, python_files

RCLPY_FREE = ("visionpf_ros/core", "visionpf_ros/recording", "sim_node/physics.py", "sim_node/render.py")
MESSAGE_FREE = ("visionpf_ros/core", "sim_node/physics.py", "sim_node/render.py")
ROS_MESSAGE_PACKAGES = frozenset({
    "std_msgs", "sensor_msgs", "geometry_msgs", "nav_msgs", "rosgraph_msgs", "rcl_interfaces",
    "builtin_interfaces", "diagnostic_msgs", "visualization_msgs", "tf2_msgs", "tf2_ros",
})
SIMULATOR_ONLY = frozenset({"sim_node", "pymunk"})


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
    assert len(violations(sites, frozenset({"rclpy"}))) == 2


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

