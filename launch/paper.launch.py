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
The paper's system on a ROS 2 install: simulator, detector, controller, visualizer, recorder.

    ros2 launch visionpf_ros paper.launch.py [params_file:=<yaml>] [bag_dir:=<folder>]
        [record:=true|false] [sim:=true|false] [visualize:=true|false]
        [use_sim_time:=true|false] [namespace:=<ns>] [log_level:=info] [world_file:=<yaml>]
        [camera_topic:=...] [camera_info_topic:=...] [odom_topic:=...] [torque_topic:=...]
    ros2 launch visionpf_ros paper.launch.py --show-args      # each argument, documented

Every node reads one parameter file (default: config/paper.yaml from the package's share
directory); a ``params_file`` that does not exist stops the launch with an error (launch_ros
alone would only warn and start every node with its built-in defaults). The controller is a
managed node: it is configured, then activated, by lifecycle events. With ``sim:=false`` the
simulator is not started (a real robot provides the camera, odometry and the motors; remap
their topics). Without launch_ros (pip/venv installs) use ``bringup --in-process`` or
``bringup --processes`` instead, which start the same nodes (docs/experiment.md).

A world file (``world_file:=``, or the parameter file's ``sim_node.world_file``) that lists
several robots starts one simulator for all of them and each robot's detector, controller,
visualizer and recorder in its namespace (``/robot1``, its bag in ``<bag_dir>/robot1``;
``visionpf_ros.bringup.robots``); the one simulator publishes the one ``/clock``.

The nodes, their switches and the remapped topics are ``visionpf_ros.bringup.system_spec.SYSTEM``,
the one description the bring-up, the experiment and the sweep use too.
"""
import os

from visionpf_ros.bringup.system_spec import SYSTEM

PACKAGE = "visionpf_ros"
ARGUMENTS = {  # name -> (default, description); params_file's default is the installed one
    "params_file": (None, "ROS 2 parameter YAML for every node (must exist)"),
    "use_sim_time": ("", "use /clock for every node but the simulator: true | false "
                         "('' = the value of sim)"),
    "namespace": ("", "namespace of every node and topic (e.g. robot1); '' = the root"),
    "log_level": ("info", "log level of every node: debug | info | warn | error | fatal"),
    "record": ("true", "start the recorder"),
    "bag_dir": ("", "recorder output folder ('' = the params_file's value, by default "
                    "bags/visionpf_<date>_<time>)"),
    "sim": ("true", "start the simulator (false: a real robot publishes the camera and "
                    "odometry and takes the torques)"),
    "visualize": ("true", "start the visualizer (3D markers in odom and world)"),
    "world_file": ("", "world file for the simulator (docs/worlds.md); one with several robots "
                       "starts each robot's nodes in its namespace ('' = the params_file's)"),
    **{arg: (topic, f"topic remapped onto {topic} in every node")
       for arg, topic in SYSTEM.remaps.items()},
}


def default_params_file() -> str:
    from ament_index_python.packages import get_package_share_directory

    return os.path.join(get_package_share_directory(PACKAGE), "config", "paper.yaml")


def check_params_file(context, *args, **kwargs):
    """
    OpaqueFunction: fail the launch when params_file does not exist; read the world's robots.

    Sets the launch configurations ``fleet`` (the robots' names when the world lists several,
    else '') and ``world_params`` (a parameter file giving sim_node the world_file argument,
    else params_file again).
    """
    path = context.launch_configurations["params_file"]
    if not os.path.isfile(path):
        raise FileNotFoundError(f"params_file does not exist: {path!r} (launch_ros would only "
                                "warn and start every node with its built-in defaults)")
    world = context.launch_configurations.get("world_file", "")
    context.launch_configurations["world_params"] = world_parameter_file(world) if world else path
    from visionpf_ros.bringup.robots import files_tree, tree_robots, world_robots

    robots = world_robots(world) if world else tree_robots(files_tree([path]))
    context.launch_configurations["fleet"] = " ".join(robots)
    return []


def world_parameter_file(world_file: str) -> str:
    """Write a parameter file that gives sim_node ``world_file`` (absolute); return its path."""
    import tempfile

    import yaml

    world = os.path.abspath(world_file)
    if not os.path.isfile(world):
        raise FileNotFoundError(f"world_file does not exist: {world_file!r}")
    handle, path = tempfile.mkstemp(prefix="visionpf_world_", suffix=".yaml")
    with os.fdopen(handle, "w", encoding="utf-8") as out:
        yaml.safe_dump({"/**/sim_node": {"ros__parameters": {"world_file": world}}}, out)
    return path


def generate_launch_description():
    # Imported here so that this file can be imported (and checked) without launch installed.
    from launch import LaunchDescription
    from launch.actions import (DeclareLaunchArgument, EmitEvent, OpaqueFunction,
                                RegisterEventHandler)
    from launch.conditions import IfCondition
    from launch.event_handlers import OnProcessExit
    from launch.events import Shutdown, matches_action
    from launch.substitutions import LaunchConfiguration, PythonExpression
    from launch_ros.actions import LifecycleNode, Node
    from launch_ros.event_handlers import OnStateTransition
    from launch_ros.events.lifecycle import ChangeState
    from lifecycle_msgs.msg import Transition

    arg = LaunchConfiguration
    actions = [DeclareLaunchArgument(name, default_value=default_params_file()
                                     if default is None else default, description=text)
               for name, (default, text) in ARGUMENTS.items()]
    actions.append(OpaqueFunction(function=check_params_file))

    def true(name):
        return PythonExpression(["'", arg(name), "'.lower() == 'true'"])

    # use_sim_time:='' follows sim; the simulator itself owns /clock (always false)
    sim_time = PythonExpression(["('", arg("use_sim_time"), "' or '", arg("sim"),
                                 "').lower() == 'true'"])
    remappings = [(topic, arg(name)) for name, topic in SYSTEM.remaps.items()]

    def node(spec, extra=None, condition=None, namespace=None):
        # the node that publishes /clock never uses it
        overrides = {} if spec.clock_source else {"use_sim_time": sim_time}
        overrides.update(extra or {})
        cls = LifecycleNode if spec.managed else Node
        return cls(package=PACKAGE, executable=spec.name, name=spec.name,
                   namespace=arg("namespace") if namespace is None else namespace,
                   output="screen",
                   parameters=[arg("params_file"), overrides, arg("world_params")],
                   remappings=remappings, ros_arguments=["--log-level", arg("log_level")],
                   **({} if condition is None else {"condition": condition}))

    def lifecycle(controller):
        """Configure the managed controller at start, activate it once configured."""
        def transition(transition_id):
            return EmitEvent(event=ChangeState(
                lifecycle_node_matcher=matches_action(controller), transition_id=transition_id))

        # only after configuring, so that a later `ros2 lifecycle set ... deactivate` stays
        return [RegisterEventHandler(OnStateTransition(
            target_lifecycle_node=controller, start_state="configuring", goal_state="inactive",
            entities=[transition(Transition.TRANSITION_ACTIVATE)])),
            transition(Transition.TRANSITION_CONFIGURE)]

    def fleet_nodes(context, *args, **kwargs):
        """OpaqueFunction: a fleet's robots' nodes, each robot in its namespace."""
        out = []
        for robot in context.launch_configurations.get("fleet", "").split():
            for spec in SYSTEM.nodes:
                switch = context.launch_configurations.get(spec.switch, "true") \
                    if spec.switch else "true"
                if spec.clock_source or switch.lower() != "true":
                    continue
                extra = {}
                if spec.name == "recorder":
                    from visionpf_ros.bringup.robots import robot_bag_dir

                    extra["bag_dir"] = robot_bag_dir(
                        context.launch_configurations.get("bag_dir", "") or "bags", robot)
                out.append(node(spec, extra=extra, namespace=robot))
                if spec.managed:
                    out += lifecycle(out[-1])
        return out

    single = ["'", arg("fleet"), "' == ''"]  # one robot: its nodes as written below
    started = {}
    for spec in SYSTEM.nodes:
        switch = [] if not spec.switch else [" and '", arg(spec.switch), "'.lower() == 'true'"]
        if not spec.clock_source:
            switch = [" and ", *single, *switch]
        if spec.name == "recorder":
            # The recorder takes bag_dir from the command line only when one is given, so
            # that otherwise the parameter file's value applies.
            given = PythonExpression(["'", arg("bag_dir"), "' != ''", *switch])
            not_given = PythonExpression(["'", arg("bag_dir"), "' == ''", *switch])
            actions.append(node(spec, extra={"bag_dir": arg("bag_dir")},
                                condition=IfCondition(given)))
            actions.append(node(spec, condition=IfCondition(not_given)))
            continue
        condition = (IfCondition(true(spec.switch)) if spec.clock_source and spec.switch else
                     None if spec.clock_source else
                     IfCondition(PythonExpression(["True", *switch])))
        started[spec.name] = node(spec, condition=condition)
        actions.append(started[spec.name])
    sim, controller = started["sim_node"], started["controller"]
    actions += lifecycle(controller)
    actions.append(OpaqueFunction(function=fleet_nodes))

    # The simulator ends the run (its duration parameter): shut the rest down with it, unless
    # the launch is shutting down already (Ctrl-C): a second Shutdown event would make
    # launch_ros stop its ROS adapter twice, and the launch exit 1.
    def shutdown_after_sim(event, context):
        return [] if context.is_shutdown else [EmitEvent(event=Shutdown(reason="sim_node exited"))]

    actions.append(RegisterEventHandler(OnProcessExit(target_action=sim,
                                                      on_exit=shutdown_after_sim)))
    return LaunchDescription(actions)
