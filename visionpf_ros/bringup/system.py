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
Bring-up of the whole system: sim_node, line_detector, controller, visualizer and recorder.

Two ways without launch_ros (which is not on PyPI):

- ``bringup --in-process``: the node classes in one process, one executor (rclpy's
  EventsExecutor by default, ``--executor single`` for the SingleThreadedExecutor),
  each reading its parameters from one YAML file (the same file
  ``ros2 launch visionpf_ros paper.launch.py`` uses) through rcl's ``--params-file``.
- ``bringup --processes``: one process per node (``python -c 'from <module> import main' --ros-args
  --params-file <file>``); SIGINT/SIGTERM are forwarded, stragglers are terminated.

The controller is a managed (lifecycle) node: in-process it is configured and activated before
the executor spins, as a process it gets ``--autostart`` (the launch file uses lifecycle events).

Overrides (``--set``, ``--bag-dir``) go into a second, temporary parameter file after the first.
Which nodes, their classes and their start order are ``visionpf_ros.bringup.system_spec.SYSTEM``
(what the launch file reads too). The simulator is no robot software: its node comes from the
``sim_node`` plug-in (``visionpf_ros.plugins``), loaded when a system with it is built.

Both stop when interrupted, when ``--duration`` wall seconds have passed, or when a node
ends (in-process: the simulator's ``finished`` flag; processes: any child exiting).
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from visionpf_ros import plugins
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.robots import (RobotsError, files_tree, node_key, robot_bag_dir,
                                         tree_robots)
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.nodes.runner import (CONFIGURATION_ERRORS, DEFAULT_EXECUTOR, EXECUTORS,
                                       SignalStop, make_executor, spin_until)

PACKAGE = "visionpf_ros"
# The folder this process imports visionpf_ros from (a source checkout or site-packages).
IMPORT_ROOT = Path(__file__).resolve().parents[2]
ALL_NODES: tuple[str, ...] = SYSTEM.names


def share_dirs() -> list[Path]:
    """
    Candidate ``share/visionpf_ros`` folders, best first.

    The ament index (ROS install, colcon, or run.sh's dev prefix), then the Python prefix
    (pip installs data_files there).
    """
    found: list[Path] = []
    try:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
        try:
            found.append(Path(get_package_share_directory(PACKAGE)))
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        found.append(Path(prefix) / "share" / PACKAGE)
    return found


def config_file(name: str) -> Path:
    """config/<name> from the first share folder that has it, else from the source tree."""
    for share in share_dirs():
        candidate = share / "config" / name
        if candidate.is_file():
            return candidate
    return IMPORT_ROOT / "config" / name


def default_params_file() -> Path:
    """config/paper.yaml (installed share folder first, else the source tree)."""
    return config_file("paper.yaml")


def node_module(name: str) -> Any:
    """Return the module of node ``name``'s class and main(): its own, or its plug-in's."""
    spec = SYSTEM.node(name)
    return plugins.load(spec.plugin) if spec.plugin else importlib.import_module(spec.module)


def node_class(name: str) -> type:
    return getattr(node_module(name), SYSTEM.node(name).class_name)


def node_main(name: str) -> int:
    """Run node ``name``'s ``main()`` (its ``ros2 run`` executable) on this process's argv."""
    return node_module(name).main()


class NodeConfigurationError(ValueError):
    """A node refused its parameters: the message names the node and the parameter."""


def node_plan(names: Iterable[str], robots: Sequence[str] = (),
              bag_dir: str = "") -> list[tuple[str, str, list[str]]]:
    """
    Return (key, node name, extra ROS arguments) of every node to start, in start order.

    No ``robots``: each node once, in the root namespace. A fleet (``bringup.robots``): the
    simulator once, then each robot's other nodes in its namespace (``-r __ns:=/robot1``),
    its recorder writing ``<bag_dir>/<robot>``; their keys are ``robot1/controller``...
    """
    names = list(names)
    if not robots:
        return [(name, name, []) for name in names]
    plan = [(name, name, []) for name in names if SYSTEM.node(name).clock_source]
    for robot in robots:
        for name in names:
            if SYSTEM.node(name).clock_source:
                continue
            extra = ["-r", f"__ns:=/{robot}"]
            if name == "recorder":
                extra += ["-p", f"bag_dir:={robot_bag_dir(bag_dir, robot)}"]
            plan.append((node_key(robot, name), name, extra))
    return plan


def create_nodes(context: Any, params_files: Sequence[str | os.PathLike[str]],
                 names: Iterable[str] = ALL_NODES, robots: Sequence[str] = (),
                 bag_dir: str = "") -> dict[str, Any]:
    """
    Construct the node classes on ``context``, each reading ``params_files``.

    Later files win; rcl reads them, as ``--ros-args --params-file`` on each node's own
    command line would. On a failure the nodes made so far are destroyed before the error
    propagates; a node that refuses its parameters raises :class:`NodeConfigurationError`.
    ``robots``: a fleet's robot names (:func:`node_plan`).
    """
    nodes: dict[str, Any] = {}
    cli_args = paramfile.ros_arguments(params_files)
    name = ""
    try:
        for key, name, extra in node_plan(names, robots, bag_dir):
            spec = SYSTEM.node(name)
            nodes[key] = node_class(name)(context=context, cli_args=cli_args + extra)
            if spec.managed:
                activate(nodes[key])
    except BaseException as exc:
        for node in nodes.values():
            node.destroy_node()
        if isinstance(exc, CONFIGURATION_ERRORS) and not isinstance(exc, NodeConfigurationError):
            raise NodeConfigurationError(f"{name}: {exc}") from exc
        raise
    return nodes


def activate(node: Any) -> None:
    """
    Configure and activate a managed (lifecycle) node, as the launch file's events do.

    Before the executor spins: the controller's torque publisher and its 100 Hz timer then
    exist before the lockstep simulator starts, exactly as for a plain node.
    """
    from rclpy.lifecycle import TransitionCallbackReturn

    for step in (node.trigger_configure, node.trigger_activate):
        result = step()
        if result != TransitionCallbackReturn.SUCCESS:
            raise RuntimeError(f"{node.get_name()}: {step.__name__} returned {result}")


LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")


def set_log_level(names: Iterable[str], level: str) -> dict[str, Any]:
    """
    Set the rcutils log level of the named nodes' loggers (before they are created).

    Levels are process-global: returns the previous ones for :func:`restore_log_levels`.
    """
    from rclpy.logging import LoggingSeverity, get_logger_level, set_logger_level

    severity = {"debug": LoggingSeverity.DEBUG, "info": LoggingSeverity.INFO,
                "warn": LoggingSeverity.WARN, "error": LoggingSeverity.ERROR,
                "fatal": LoggingSeverity.FATAL}[level]
    previous = {}
    for name in names:
        previous[name] = get_logger_level(name)
        set_logger_level(name, severity)
    return previous


def restore_log_levels(previous: Mapping[str, Any]) -> None:
    from rclpy.logging import set_logger_level

    for name, severity in previous.items():
        set_logger_level(name, severity)


def share_sim_clock(nodes: Iterable[Any]) -> int:
    """
    Set the sim-time clocks of nodes in one process from one ``/clock`` subscription.

    Each rclpy node with ``use_sim_time`` subscribes ``/clock`` itself: in one process that is,
    per clock message (~100 per sim s), one take, deserialisation and callback per node, all
    for the same value. The first such node's TimeSource now sets every clock; the others
    drop their subscriptions (a node turning ``use_sim_time`` off still gets its system
    clock back). Returns the number of subscriptions saved.
    """
    host = None
    saved = 0
    for node in nodes:
        source = getattr(node, "_time_source", None)  # rclpy's, one per node
        if source is None or not source.ros_time_is_active:
            continue
        if host is None:
            host = source
            continue
        source.detach_node()
        host.attach_clock(node.get_clock())
        saved += 1
    return saved


class InProcessSystem:
    """
    The nodes in one process on their own rclpy Context and one executor.

    Each node reads ``params_files`` (later files win). ``domain_id`` sets the ROS domain of
    the context made here (default: ROS_DOMAIN_ID). Use as a context manager; ``spin_until``
    drives the executor. A world file with several robots (sim_node's ``world_file``) starts
    one simulator and each robot's nodes in its namespace (``robots``, keys
    ``robot1/controller``...; :func:`node_plan`).
    """

    def __init__(self, params_files: Sequence[str | os.PathLike[str]],
                 names: Iterable[str] = ALL_NODES,
                 context: Any = None, install_signal_handlers: bool = False,
                 log_level: str | None = None, executor: str = DEFAULT_EXECUTOR,
                 domain_id: int | None = None) -> None:
        tree = files_tree(params_files)  # raises before any context exists
        try:
            self.robots = tree_robots(tree)
        except RobotsError as exc:
            raise NodeConfigurationError(f"sim_node: {exc}") from None
        bag_dir = str(paramfile.node_parameters(tree, "recorder").get("bag_dir", ""))
        import rclpy
        from rclpy.context import Context

        self._owns_context = context is None
        self.context = Context() if context is None else context
        if self._owns_context:
            rclpy.init(context=self.context, domain_id=domain_id,
                       signal_handler_options=(None if install_signal_handlers
                                               else rclpy.signals.SignalHandlerOptions.NO))
        names = list(names)
        self._previous_log_levels = {} if log_level is None else set_log_level(names, log_level)
        try:
            self.nodes = create_nodes(self.context, params_files, names, self.robots, bag_dir)
            self._apply_start_gates()
            self.shared_clocks = share_sim_clock(self.nodes.values())
            self.executor = make_executor(executor, self.context)
            for node in self.nodes.values():
                self.executor.add_node(node)
        except BaseException:
            if self._owns_context:
                rclpy.try_shutdown(context=self.context)
            restore_log_levels(self._previous_log_levels)
            raise

    def _apply_start_gates(self) -> None:
        """Hold a lockstep start until the nodes it waits for are ready (``SYSTEM``'s gates)."""
        for gate in SYSTEM.start_gates:
            held = self.nodes.get(gate.held)
            until = [node for key, node in self.nodes.items()
                     if key == gate.until or key.endswith("/" + gate.until)]  # every robot's
            if held is not None and until:
                held.hold_start_until(lambda ready=gate.ready, nodes=until:
                                      all(ready(node) for node in nodes), what=gate.what)

    def add_node(self, node: Any) -> None:
        self.executor.add_node(node)

    def spin_until(self, done: Callable[[], bool], timeout: float | None = None,
                   on_spin: Callable[[], None] | None = None, wake: Any = None) -> bool:
        """
        Spin until ``done()`` (True), the context shuts down or ``timeout`` wall s (False).

        ``wake``: a Future completed when ``done()`` may turn True (``runner.spin_until``).
        """
        return spin_until(self.executor, done, timeout, self.context, on_spin, wake=wake)

    def close(self) -> None:
        import rclpy

        nodes = list(self.executor.get_nodes())
        for node in nodes:
            self.executor.remove_node(node)
        self.executor.shutdown(timeout_sec=2.0)
        # Destroy in reverse start order: the recorder first closes its bag cleanly.
        for node in reversed(nodes):
            node.destroy_node()
        if self._owns_context:
            rclpy.try_shutdown(context=self.context)
        restore_log_levels(self._previous_log_levels)

    def __enter__(self) -> "InProcessSystem":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_in_process(params_file: Path, overrides: Mapping[str, Mapping[str, Any]],
                   names: Sequence[str], duration: float | None,
                   log_level: str | None = None, executor: str = DEFAULT_EXECUTOR,
                   live: Any = None) -> int:
    """
    Run the nodes in this process until Ctrl-C/SIGTERM, ``duration`` wall s or the sim's end.

    ``live``: a ``visionpf_ros.live.LiveBridge`` that a live-view node feeds (``--live``).
    """
    with paramfile.overlay_file(overrides) as overlay, SignalStop() as stop:
        files = [params_file] + ([overlay] if overlay else [])
        with InProcessSystem(files, names, log_level=log_level, executor=executor) as system:
            if live is not None:
                from visionpf_ros.nodes.live_view import LiveViewNode
                system.add_node(LiveViewNode(live, context=system.context))
            sim = system.nodes.get("sim_node")
            print(f"bringup: {', '.join(system.nodes)} running in one process "
                  f"(parameters {params_file}); Ctrl-C stops", file=sys.stderr, flush=True)
            system.spin_until(lambda: stop.requested or bool(getattr(sim, "finished", False)),
                              timeout=duration, wake=getattr(sim, "finished_future", None))
        print("bringup: stopped", file=sys.stderr, flush=True)
    return 0


# ---- one process per node ------------------------------------------------------------------
@dataclass
class ManagedProcess:
    name: str
    popen: subprocess.Popen
    log: Any = None
    returncode: int | None = field(default=None)


def node_command(name: str, params_files: Sequence[str | os.PathLike[str]],
                 python: str = sys.executable, log_level: str | None = None) -> list[str]:
    """
    ``python -c '<node_main(name)>' --ros-args --params-file <file> ...``.

    ``-c`` keeps the ROS arguments in sys.argv for rclpy; :func:`node_main` runs the node's
    ``main()``, as the installed ``ros2 run visionpf_ros <name>`` does.
    """
    code = ("import sys; from visionpf_ros.bringup.system import node_main; "
            f"sys.exit(node_main({name!r}))")
    autostart = ["--autostart"] if SYSTEM.node(name).managed else []  # configure + activate
    command = [python, "-c", code, *autostart, *paramfile.ros_arguments(params_files),
               "-r", f"__node:={name}"]
    if log_level is not None:
        command += ["--log-level", log_level]
    return command


def fastdds_profile() -> Path | None:
    """config/fastdds_shm.xml (8 MB shared-memory segments for camera frames), if shipped."""
    candidate = config_file("fastdds_shm.xml")
    return candidate if candidate.is_file() else None


def child_environment() -> dict[str, str]:
    env = dict(os.environ)
    # Colour frames exceed Fast DDS's default 512 kB shared-memory segment (docs/line_detector.md);
    # the user's own profile, if any, wins.
    profile = fastdds_profile()
    if profile is not None and not env.get("FASTRTPS_DEFAULT_PROFILES_FILE") \
            and not env.get("FASTDDS_DEFAULT_PROFILES_FILE"):
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
    # The children import the same visionpf_ros as this process.
    roots = [str(IMPORT_ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(roots))
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


class ProcessSystem:
    """
    The nodes as child processes, each in its own session.

    Only this process decides when they get SIGINT (a terminal's Ctrl-C reaches this
    process only). A world's fleet: each robot's nodes in its namespace (:func:`node_plan`;
    names and logs ``robot1/controller``, ``robot1_controller.log``).
    """

    def __init__(self, params_files: Sequence[str | os.PathLike[str]],
                 names: Sequence[str] = ALL_NODES, log_dir: Path | None = None,
                 log_level: str | None = None) -> None:
        self.params_files = list(params_files)
        self.processes: list[ManagedProcess] = []
        tree = files_tree(self.params_files)
        try:
            robots = tree_robots(tree)  # a world's fleet: each robot's nodes in its namespace
        except RobotsError as exc:
            raise NodeConfigurationError(f"sim_node: {exc}") from None
        bag_dir = str(paramfile.node_parameters(tree, "recorder").get("bag_dir", ""))
        env = child_environment()
        try:
            for key, name, extra in node_plan(names, robots, bag_dir):
                log = None
                if log_dir is not None:
                    log_dir.mkdir(parents=True, exist_ok=True)
                    log = open(log_dir / f"{key.replace('/', '_')}.log", "wb")
                command = node_command(name, self.params_files, log_level=log_level) + extra
                popen = subprocess.Popen(command, env=env,
                                         stdout=log, stderr=subprocess.STDOUT if log else None,
                                         start_new_session=True)
                self.processes.append(ManagedProcess(key, popen, log))
        except BaseException:
            self.stop()
            raise

    def poll(self) -> list[ManagedProcess]:
        """Children that have exited."""
        ended = []
        for proc in self.processes:
            if proc.returncode is None:
                proc.returncode = proc.popen.poll()
            if proc.returncode is not None:
                ended.append(proc)
        return ended

    def send(self, signum: int) -> None:
        for proc in self.processes:
            if proc.popen.poll() is None:
                try:
                    proc.popen.send_signal(signum)
                except ProcessLookupError:
                    pass

    def stop(self, grace: float = 10.0) -> dict[str, int]:
        """SIGINT, then SIGTERM after ``grace`` s, then SIGKILL; returns exit codes by name."""
        for signum, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [p for p in self.processes if p.popen.poll() is None]
            if not alive:
                break
            if signum != signal.SIGINT:
                print(f"bringup: {', '.join(p.name for p in alive)} still running: "
                      f"{signal.Signals(signum).name}", file=sys.stderr, flush=True)
            self.send(signum)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(p.popen.poll() is None
                                                      for p in self.processes):
                time.sleep(0.05)
        codes = {}
        for proc in self.processes:
            proc.returncode = proc.popen.poll()
            codes[proc.name] = proc.returncode
            if proc.log is not None:
                proc.log.close()
        return codes


def run_processes(params_file: Path, overrides: Mapping[str, Mapping[str, Any]],
                  names: Sequence[str], duration: float | None,
                  log_dir: Path | None = None, log_level: str | None = None) -> int:
    """One process per node until Ctrl-C/SIGTERM, ``duration`` wall s or a child's exit."""
    with paramfile.overlay_file(overrides) as overlay, SignalStop() as stop:
        files = [params_file] + ([overlay] if overlay else [])
        system = ProcessSystem(files, names, log_dir, log_level)
        try:
            pids = ", ".join(f"{p.name} (pid {p.popen.pid})" for p in system.processes)
            print(f"bringup: started {pids}; Ctrl-C stops", file=sys.stderr, flush=True)
            deadline = None if duration is None else time.monotonic() + duration
            ended: list[ManagedProcess] = []
            while not stop.requested and not ended:
                if deadline is not None and time.monotonic() >= deadline:
                    break
                time.sleep(0.1)
                ended = system.poll()
            for proc in ended:
                print(f"bringup: {proc.name} exited with {proc.returncode}; stopping the rest",
                      file=sys.stderr, flush=True)
        finally:
            codes = system.stop()
        print("bringup: stopped " + ", ".join(f"{n} ({c})" for n, c in codes.items()),
              file=sys.stderr, flush=True)
    # A child ended by our SIGINT exits 0 (or -SIGINT / 130): a clean stop.
    clean = {0, -signal.SIGINT, 128 + signal.SIGINT}
    return 0 if all(c in clean for c in codes.values()) else 1


def parse_set(values: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``node.param=value`` (value parsed as YAML) -> ``{node: {param: value}}``."""
    import yaml

    overrides: dict[str, dict[str, Any]] = {}
    for item in values:
        key, sep, raw = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot or not node or not name:
            raise ValueError(f"--set expects node.parameter=value, got {item!r}")
        overrides.setdefault(node, {})[name] = yaml.safe_load(raw)
    return overrides


def build_arg_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bringup", description="Start sim_node, line_detector, controller, visualizer and "
        "recorder with one parameter file (what launch/paper.launch.py does on a ROS install).")
    how = parser.add_mutually_exclusive_group()
    how.add_argument("--in-process", dest="mode", action="store_const", const="in-process",
                     help="all nodes in this process, one executor (default)")
    how.add_argument("--processes", dest="mode", action="store_const", const="processes",
                     help="one process per node; SIGINT is forwarded to each")
    parser.set_defaults(mode="in-process")
    parser.add_argument("--params-file", type=Path, default=None,
                        help="ROS 2 parameter YAML (default: config/paper.yaml)")
    parser.add_argument("--bag-dir", type=Path, default=None,
                        help="where the recorder writes its bag (recorder.bag_dir)")
    parser.add_argument("--nodes", nargs="+", choices=ALL_NODES, default=list(ALL_NODES),
                        help="start only these nodes")
    parser.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="override one parameter (YAML value), repeatable")
    parser.add_argument("--duration", type=float, default=None,
                        help="stop after this many wall seconds")
    parser.add_argument("--log-level", choices=LOG_LEVELS, default=None,
                        help="log level of the nodes (default: info)")
    parser.add_argument("--executor", choices=EXECUTORS, default=DEFAULT_EXECUTOR,
                        help="--in-process: rclpy executor (default events: EventsExecutor)")
    parser.add_argument("--log-dir", type=Path, default=None,
                        help="--processes: write each node's output to <dir>/<node>.log")
    from visionpf_ros.live import LIVE_DEFAULT

    parser.add_argument("--live", nargs="?", const=LIVE_DEFAULT, default=None,
                        metavar="[HOST:]PORT", help="--in-process: serve the topics to "
                        f"Foxglove (Foxglove WebSocket) while it runs; default {LIVE_DEFAULT}")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    parser = build_arg_parser()
    opts = parser.parse_args(args)
    params_file = (opts.params_file or default_params_file()).resolve()
    try:
        overrides = parse_set(opts.set)
    except ValueError as exc:
        parser.error(str(exc))
    if not params_file.is_file():
        parser.error(f"parameter file not found: {params_file}")
    if opts.bag_dir is not None:
        overrides.setdefault("recorder", {})["bag_dir"] = str(opts.bag_dir.resolve())
    live = None
    if opts.live is not None:
        if opts.mode == "processes":
            parser.error("--live serves the in-process system: leave out --processes")
        try:
            from visionpf_ros.live import LiveBridge, parse_address  # foxglove: optional
            live = LiveBridge(*parse_address(opts.live))
        except (ImportError, ValueError, OSError) as exc:
            parser.error(f"--live: {exc}")
        print(f"bringup: live view on {live.address} (Foxglove: Open connection > Foxglove "
              "WebSocket)", file=sys.stderr, flush=True)
    try:
        if opts.mode == "processes":
            return run_processes(params_file, overrides, opts.nodes, opts.duration,
                                 opts.log_dir, opts.log_level)
        return run_in_process(params_file, overrides, opts.nodes, opts.duration, opts.log_level,
                              opts.executor, live)
    except (plugins.PluginError, NodeConfigurationError) as exc:  # one line, no traceback
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    finally:
        if live is not None:
            live.close()


if __name__ == "__main__":
    sys.exit(main())
