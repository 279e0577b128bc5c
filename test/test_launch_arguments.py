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
launch/paper.launch.py's arguments, lifecycle events and params_file check.

launch_ros is not on PyPI, so generate_launch_description runs against recording stand-ins of
the launch and launch_ros classes (each keeps its constructor arguments), and the launch
file's PythonExpressions are evaluated with given argument values.
"""
from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest
from lifecycle_msgs.msg import Transition

from visionpf_ros import topics
from visionpf_ros.bringup.system_spec import SYSTEM

REPO = Path(__file__).resolve().parent.parent
LAUNCH_FILE = REPO / "launch" / "paper.launch.py"
EXPECTED_ARGUMENTS = {"params_file", "use_sim_time", "namespace", "log_level", "record",
                      "bag_dir", "sim", "visualize", "camera_topic", "camera_info_topic",
                      "odom_topic", "torque_topic", "world_file"}


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _load(monkeypatch, share: Path):
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "OpaqueFunction",
                           "RegisterEventHandler"],
        "launch.conditions": ["IfCondition"],
        "launch.event_handlers": ["OnProcessExit"],
        "launch.events": ["Shutdown"],
        "launch.substitutions": ["LaunchConfiguration", "PythonExpression"],
        "launch_ros": [],
        "launch_ros.actions": ["Node", "LifecycleNode"],
        "launch_ros.event_handlers": ["OnStateTransition"],
        "launch_ros.events": [],
        "launch_ros.events.lifecycle": ["ChangeState"],
    }
    for module_name, classes in names.items():
        module = types.ModuleType(module_name)
        for cls in classes:
            setattr(module, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module_name, module)
    sys.modules["launch.events"].matches_action = lambda action: ("matches", action)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(share))
    spec = importlib.util.spec_from_file_location("paper_launch_args", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def launch(monkeypatch, tmp_path):
    # the stand-ins replace a real launch / launch_ros too, for this test only
    prefix = tmp_path / "prefix"
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True)
    (index / "visionpf_ros").touch()
    (prefix / "share" / "visionpf_ros" / "config").mkdir(parents=True)
    module = _load(monkeypatch, prefix)
    actions = module.generate_launch_description().args[0]
    return module, actions, prefix


def _kind(action) -> str:
    return type(action).__name__


def _evaluate(expression, values: dict[str, str]):
    """Evaluate a PythonExpression stand-in with the given launch arguments."""
    text = "".join(values[p.args[0]] if _kind(p) == "LaunchConfiguration" else p
                   for p in expression.args[0])
    return eval(text)  # noqa: S307 - the launch file's own expression


def _nodes(actions):
    return [a for a in actions if _kind(a) in ("Node", "LifecycleNode")]


def test_every_argument_is_declared_with_a_description(launch):
    """What ``ros2 launch visionpf_ros paper.launch.py --show-args`` prints."""
    module, actions, prefix = launch
    declared = {a.args[0]: a.kwargs for a in actions if _kind(a) == "DeclareLaunchArgument"}
    assert set(declared) == EXPECTED_ARGUMENTS
    for name, kwargs in declared.items():
        assert len(kwargs["description"]) > 15, name
    assert declared["params_file"]["default_value"] == str(
        prefix / "share/visionpf_ros/config/paper.yaml")
    assert {n: declared[n]["default_value"] for n in ("record", "sim", "visualize",
                                                      "log_level", "namespace")} == {
        "record": "true", "sim": "true", "visualize": "true", "log_level": "info",
        "namespace": ""}
    assert SYSTEM.remaps == {"camera_topic": topics.IMAGE,
                             "camera_info_topic": topics.CAMERA_INFO,
                             "odom_topic": topics.ODOM,
                             "torque_topic": topics.WHEEL_TORQUES}
    for argument, topic in SYSTEM.remaps.items():
        assert declared[argument]["default_value"] == topic


def test_a_params_file_that_does_not_exist_is_an_error(launch, tmp_path):
    module, actions, _ = launch
    (check,) = [a for a in actions if _kind(a) == "OpaqueFunction"
                and a.kwargs["function"] is module.check_params_file]
    assert actions.index(check) < min(actions.index(n) for n in _nodes(actions))
    function = check.kwargs["function"]
    missing = types.SimpleNamespace(
        launch_configurations={"params_file": str(tmp_path / "no.yaml")})
    with pytest.raises(FileNotFoundError, match="params_file does not exist: .*no.yaml"):
        function(missing)
    there = tmp_path / "p.yaml"
    there.write_text("{}\n")
    assert function(types.SimpleNamespace(launch_configurations={"params_file": str(there)})) \
        == []


def test_nodes_namespace_log_level_remapping_and_parameters(launch):
    module, actions, _ = launch
    nodes = _nodes(actions)
    assert module.SYSTEM is SYSTEM  # the one system description
    assert sorted({n.kwargs["executable"] for n in nodes}) == sorted(SYSTEM.names)
    for node in nodes:
        kw = node.kwargs
        assert kw["package"] == "visionpf_ros" and kw["name"] == kw["executable"]
        assert kw["namespace"].args == ("namespace",)
        assert kw["ros_arguments"][0] == "--log-level"
        assert kw["ros_arguments"][1].args == ("log_level",)
        assert kw["parameters"][0].args == ("params_file",)
        remapped = {topic: sub.args[0] for topic, sub in kw["remappings"]}
        assert remapped == {v: k for k, v in SYSTEM.remaps.items()}
        overrides = kw["parameters"][1]
        if kw["executable"] == "sim_node":
            assert "use_sim_time" not in overrides  # it owns /clock
        else:
            sim_time = overrides["use_sim_time"]
            for given, sim, expected in (("", "true", True), ("", "false", False),
                                         ("false", "true", False), ("true", "false", True)):
                assert _evaluate(sim_time, {"use_sim_time": given, "sim": sim}) is expected


def test_optional_nodes_follow_their_arguments(launch):
    _, actions, _ = launch
    by_name: dict[str, list] = {}
    for node in _nodes(actions):
        by_name.setdefault(node.kwargs["executable"], []).append(node)
    (sim,) = by_name["sim_node"]
    assert _evaluate(sim.kwargs["condition"].args[0], {"sim": "False"}) is False
    assert _evaluate(sim.kwargs["condition"].args[0], {"sim": "true"}) is True
    (vis,) = by_name["visualizer"]
    assert _evaluate(vis.kwargs["condition"].args[0], {"visualize": "false", "fleet": ""}) \
        is False
    assert _evaluate(vis.kwargs["condition"].args[0], {"visualize": "true", "fleet": ""})
    # a world with several robots: the fleet's nodes replace the single robot's
    (detector,) = by_name["line_detector"]
    assert _evaluate(detector.kwargs["condition"].args[0], {"fleet": ""}) is True
    assert _evaluate(detector.kwargs["condition"].args[0], {"fleet": "robot1 robot2"}) is False
    given, not_given = by_name["recorder"]
    for bag, record, started in (("", "true", (False, True)), ("b", "true", (True, False)),
                                 ("b", "false", (False, False))):
        values = {"bag_dir": bag, "record": record, "fleet": ""}
        assert (_evaluate(given.kwargs["condition"].args[0], values),
                _evaluate(not_given.kwargs["condition"].args[0], values)) == started
    assert given.kwargs["parameters"][1]["bag_dir"].args == ("bag_dir",)
    (on_exit,) = [a.args[0] for a in actions if _kind(a) == "RegisterEventHandler"
                  and _kind(a.args[0]) == "OnProcessExit"]
    assert on_exit.kwargs["target_action"] is sim


def test_the_managed_controller_is_configured_then_activated(launch):
    _, actions, _ = launch
    (controller,) = [n for n in _nodes(actions) if n.kwargs["executable"] == "controller"]
    assert _kind(controller) == "LifecycleNode"
    emitted = [a.kwargs["event"] for a in actions if _kind(a) == "EmitEvent"]
    (configure,) = [e for e in emitted if _kind(e) == "ChangeState"]
    assert configure.kwargs["transition_id"] == Transition.TRANSITION_CONFIGURE
    assert configure.kwargs["lifecycle_node_matcher"] == ("matches", controller)
    (handler,) = [a.args[0] for a in actions if _kind(a) == "RegisterEventHandler"
                  and _kind(a.args[0]) == "OnStateTransition"]
    assert handler.kwargs["target_lifecycle_node"] is controller
    # only after configuring: a later deactivate by hand is not undone
    assert (handler.kwargs["start_state"], handler.kwargs["goal_state"]) == \
        ("configuring", "inactive")
    (activate,) = handler.kwargs["entities"]
    assert activate.kwargs["event"].kwargs["transition_id"] == Transition.TRANSITION_ACTIVATE


class _Context:
    def __init__(self, is_shutdown: bool):
        self.is_shutdown = is_shutdown


def test_the_simulators_exit_shuts_down_once(launch):
    """Its end shuts the launch down, but not a second time during the user's Ctrl-C."""
    _, actions, _ = launch
    (sim,) = [n for n in _nodes(actions) if n.kwargs["executable"] == "sim_node"]
    (handler,) = [a.args[0] for a in actions if _kind(a) == "RegisterEventHandler"
                  and _kind(a.args[0]) == "OnProcessExit"]
    assert handler.kwargs["target_action"] is sim
    on_exit = handler.kwargs["on_exit"]
    (emit,) = on_exit(None, _Context(is_shutdown=False))
    assert _kind(emit.kwargs["event"]) == "Shutdown"
    assert on_exit(None, _Context(is_shutdown=True)) == []


def test_a_world_with_two_robots_starts_each_robots_nodes_in_its_namespace(launch):
    module, actions, _ = launch
    (check,) = [a for a in actions if _kind(a) == "OpaqueFunction"
                and a.kwargs["function"] is module.check_params_file]
    configurations = {"params_file": str(REPO / "config" / "track.yaml"),
                      "world_file": str(REPO / "config" / "worlds" / "two_robots.yaml"),
                      "bag_dir": "out", "record": "true", "visualize": "false"}
    context = types.SimpleNamespace(launch_configurations=configurations)
    assert check.kwargs["function"](context) == []
    assert configurations["fleet"] == "robot1 robot2"
    world_params = Path(configurations["world_params"])
    assert "two_robots.yaml" in world_params.read_text(encoding="utf-8")
    world_params.unlink()
    (fleet,) = [a for a in actions if _kind(a) == "OpaqueFunction"
                and a.kwargs["function"] is not module.check_params_file]
    started = fleet.kwargs["function"](context)
    nodes = _nodes(started)
    assert [(n.kwargs["namespace"], n.kwargs["executable"]) for n in nodes] == [
        ("robot1", "line_detector"), ("robot1", "controller"), ("robot1", "recorder"),
        ("robot2", "line_detector"), ("robot2", "controller"), ("robot2", "recorder")]
    assert [n.kwargs["parameters"][1]["bag_dir"] for n in nodes
            if n.kwargs["executable"] == "recorder"] == ["out/robot1", "out/robot2"]
    # each controller is configured, then activated, by its own events
    configures = [a.kwargs["event"] for a in started if _kind(a) == "EmitEvent"]
    assert [e.kwargs["lifecycle_node_matcher"] for e in configures] == [
        ("matches", n) for n in nodes if n.kwargs["executable"] == "controller"]
    # the one simulator (static, with the world's file), no second one
    (sim,) = [n for n in _nodes(actions) if n.kwargs["executable"] == "sim_node"]
    assert sim.kwargs["parameters"][2].args == ("world_params",)
