"""recorder: record topics into a rosbag2 MCAP bag (``ros2 run visionpf_ros recorder``).

A thin shell over ``visionpf_ros.recording.BagWriter``: raw subscriptions hand the serialized
CDR bytes, stamped with the node clock (sim time when ``use_sim_time``), to the writer thread.
Topics are subscribed as soon as their type is known (from the package's interface table, or
from the ROS graph, polled every ``discovery_period`` wall seconds) with a QoS adapted to the
publishers, like ``ros2 bag record``. SIGINT / shutdown closes the bag cleanly; see
docs/recording.md for the crash-safety guarantees.
"""
from __future__ import annotations

import datetime
import importlib
import sys
from pathlib import Path
from typing import Any, Callable

import yaml
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.validate_full_topic_name import validate_full_topic_name

from visionpf_ros.recording import BagWriter, COMPRESSIONS, default_run_metadata, qos_dict
from visionpf_ros.recording.msgdefs import full_type_name
from visionpf_ros.nodes.runner import run_node

# Every topic of docs/interfaces.md with its type: these are subscribed before any publisher
# shows up, so the first messages of a run are not missed.
PACKAGE_TOPICS: dict[str, str] = {
    "/camera/image_raw": "sensor_msgs/msg/Image",
    "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "/line_features": "geometry_msgs/msg/PointStamped",
    "/odom": "nav_msgs/msg/Odometry",
    "/wheel_torques": "std_msgs/msg/Float64MultiArray",
    "/cmd_vel": "geometry_msgs/msg/TwistStamped",
    "/controller/state": "sensor_msgs/msg/JointState",
    "/sim/ground_truth/pose": "geometry_msgs/msg/PoseStamped",
    "/sim/ground_truth/line_features": "geometry_msgs/msg/PointStamped",
    "/clock": "rosgraph_msgs/msg/Clock",
}
DEFAULT_EXCLUDE = ["/rosout", "/parameter_events"]
# Changing these after start would need a new bag.
ARRAY_PARAMETERS = {"topics", "exclude_topics"}
START_ONLY = {"bag_dir", "overwrite", "compression", "run_metadata_yaml", "seed", "fsync"}


def default_bag_dir() -> str:
    stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S")
    return str(Path("bags") / f"visionpf_{stamp}")


def message_class(type_name: str) -> type:
    """``pkg/msg/Type`` -> the generated Python class (needed for the type support only)."""
    pkg, _, name = full_type_name(type_name).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _policy_name(policy: Any) -> str:
    return str(getattr(policy, "name", policy)).lower()


def offered_qos(profile: QoSProfile) -> dict[str, Any]:
    """A publisher's QoS as rosbag2 writes it in offered_qos_profiles."""
    return qos_dict(
        history=_policy_name(profile.history), depth=profile.depth,
        reliability=_policy_name(profile.reliability), durability=_policy_name(profile.durability),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=_policy_name(profile.liveliness),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


class RecorderNode(Node):
    """Records ``topics`` (or every topic with ``all_topics``) into ``bag_dir``."""

    def __init__(self, node_name: str = "recorder", **node_kwargs: Any):
        super().__init__(node_name, **node_kwargs)
        self._declare_parameters()
        p = {name: self._param_value(name) for name in self._descriptors}
        problems = [reason for name, value in p.items() if (reason := self._check(name, value))]
        if problems:
            raise ValueError("invalid parameters: " + "; ".join(problems))
        self._topics_param: list[str] = list(p["topics"])
        self._all_topics: bool = bool(p["all_topics"])
        self._exclude: set[str] = {self._resolve(t) for t in p["exclude_topics"] if t}
        self._qos_depth: int = int(p["qos_depth"])
        self._subs: dict[str, tuple[Any, str, ReliabilityPolicy]] = {}
        self._waiting_logged: set[str] = set()
        self._closed = False
        self.messages_lost: dict[str, int] = {}  # topic -> samples the middleware reported lost

        bag_dir = p["bag_dir"] or default_bag_dir()
        parameters_yaml, params_file = self._run_parameters_text(p["run_metadata_yaml"])
        extra: dict[str, Any] = {"recorder_parameters": yaml.safe_dump(
            {self.get_name(): {"ros__parameters": self._own_parameters()}}, sort_keys=True)}
        if params_file:
            extra["parameters_file"] = params_file
        run_meta = default_run_metadata(parameters_yaml, None if p["seed"] < 0 else p["seed"], extra)
        self.writer = BagWriter(bag_dir, compression=p["compression"], chunk_size=p["chunk_size"],
                                flush_period=p["flush_period"], overwrite=p["overwrite"],
                                metadata=run_meta, fsync=p["fsync"])
        self.writer.custom_data.update({
            "visionpf_ros.git_revision": run_meta["git_revision"],
            "visionpf_ros.seed": run_meta["seed"],
            "visionpf_ros.package_version": run_meta["package_version"],
        })
        self.bag_dir = self.writer.bag_dir
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        # Discovery runs on the wall clock: under use_sim_time no /clock may exist yet.
        self._wall_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(p["discovery_period"], self._sync_subscriptions,
                                                  clock=self._wall_clock)
        self._context_down = False
        self.context.on_shutdown(self._on_context_shutdown)
        self._sync_subscriptions()
        self.get_logger().info(f"recording into {self.writer.mcap_path.resolve()} "
                               f"({p['compression']}, chunks of {p['chunk_size']} B)")

    # ---- parameters ----------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        def desc(text: str, ptype: int, fr: tuple[float, float] | None = None,
                 ir: tuple[int, int] | None = None, read_only: bool = False) -> ParameterDescriptor:
            if ptype == ParameterType.PARAMETER_STRING_ARRAY:
                # Dynamically typed: an empty list override arrives as BYTE_ARRAY or unset and
                # must not crash the node; _check enforces a list of strings instead.
                return ParameterDescriptor(description=text + " (string array)", dynamic_typing=True)
            d = ParameterDescriptor(description=text, type=ptype, read_only=read_only)
            if fr is not None:
                d.floating_point_range = [FloatingPointRange(from_value=fr[0], to_value=fr[1], step=0.0)]
            if ir is not None:
                d.integer_range = [IntegerRange(from_value=ir[0], to_value=ir[1], step=1)]
            return d

        S, B, I, F, SA = (ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_BOOL,
                          ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE,
                          ParameterType.PARAMETER_STRING_ARRAY)
        self._descriptors: dict[str, tuple[Any, ParameterDescriptor]] = {
            "bag_dir": ("", desc("output bag directory (<bag_dir>/<name>_0.mcap + metadata.yaml); "
                                 "'' = bags/visionpf_<date>_<time> under the working directory [start only]", S)),
            "overwrite": (False, desc("replace a bag already in bag_dir instead of refusing [start only]", B)),
            "topics": (list(PACKAGE_TOPICS), desc("topics to record; types of unknown topics come from the graph", SA)),
            "all_topics": (False, desc("also record every topic seen in the graph (polled), except exclude_topics", B)),
            "exclude_topics": (list(DEFAULT_EXCLUDE), desc("topics never recorded with all_topics", SA)),
            "discovery_period": (1.0, desc("wall time between graph polls [s]", F, fr=(0.05, 60.0))),
            "compression": ("zstd", desc("MCAP chunk compression: zstd | lz4 | none [start only]", S)),
            "chunk_size": (1 << 20, desc("uncompressed bytes per MCAP chunk; a SIGKILL loses at most one chunk [B]",
                                         I, ir=(1024, 1 << 30))),
            "flush_period": (1.0, desc("longest wall time a message waits in an open chunk before it is "
                                       "written out (bounds the loss on SIGKILL) [s]", F, fr=(0.01, 600.0))),
            "qos_depth": (1000, desc("subscription history depth (KEEP_LAST): messages DDS buffers while "
                                     "the executor is busy [messages]", I, ir=(1, 1_000_000))),
            "run_metadata_yaml": ("", desc("parameter YAML of the run stored in the bag's visionpf_ros.run "
                                           "metadata: the text, or a path to the file [start only]", S)),
            "seed": (-1, desc("random seed of the run for the metadata; -1 = unknown [start only]", I,
                              ir=(-1, 2**62))),
            "fsync": (False, desc("fsync after every chunk (survives power loss, slower) [start only]", B)),
        }
        for name, (default, descriptor) in self._descriptors.items():
            self.declare_parameter(name, default, descriptor)

    def _param_value(self, name: str) -> Any:
        """The value; an empty array override (``topics:=[]``) leaves it unset and means []."""
        try:
            value = self.get_parameter(name).value
        except ParameterUninitializedException:
            return []
        return self._as_topic_list(value) if name in ARRAY_PARAMETERS else value

    @staticmethod
    def _as_topic_list(value: Any) -> Any:
        """[] for an empty/unset array of whatever type, else the value unchanged."""
        if value is None or (isinstance(value, (bytes, list, tuple)) and len(value) == 0):
            return []
        return list(value) if isinstance(value, (list, tuple)) else value

    def _check(self, name: str, value: Any) -> str:
        """'' if the value is acceptable, else the reason."""
        if name == "compression" and value not in COMPRESSIONS:
            return f"compression must be one of {sorted(COMPRESSIONS)}, got {value!r}"
        if name in ARRAY_PARAMETERS:
            value = self._as_topic_list(value)
            if not isinstance(value, list) or not all(isinstance(t, str) for t in value):
                return f"{name} must be a list of topic names, got {value!r}"
            for topic in value:
                if not topic:
                    continue
                try:
                    validate_full_topic_name(self._resolve(topic))
                except Exception as exc:  # noqa: BLE001 - rclpy raises several types
                    return f"{name}: invalid topic name {topic!r}: {exc}"
        if name == "bag_dir" and value:
            path = Path(value)
            if path.exists() and not path.is_dir():
                return f"bag_dir {value!r} exists and is not a directory"
        if name == "run_metadata_yaml" and value and "\n" not in value and value.endswith((".yaml", ".yml")):
            if not Path(value).is_file():
                return f"run_metadata_yaml names a file that does not exist: {value!r}"
        return ""

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name in START_ONLY:
                return SetParametersResult(successful=False,
                                           reason=f"{param.name} applies at start only (restart the recorder)")
            if param.name in self._descriptors:
                reason = self._check(param.name, param.value)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params: list[Parameter]) -> None:
        resync = False
        for param in params:
            if param.name == "topics":
                self._topics_param = self._as_topic_list(param.value)
                resync = True
            elif param.name == "all_topics":
                self._all_topics = bool(param.value)
                resync = True
            elif param.name == "exclude_topics":
                self._exclude = {self._resolve(t) for t in self._as_topic_list(param.value) if t}
                resync = True
            elif param.name == "qos_depth":
                self._qos_depth = int(param.value)  # for subscriptions created from now on
            elif param.name == "flush_period":
                self.writer.flush_period = float(param.value)
            elif param.name == "chunk_size":
                self.writer.chunk_size = int(param.value)
            elif param.name == "discovery_period":
                self._discovery_timer.cancel()
                self.destroy_timer(self._discovery_timer)
                self._discovery_timer = self.create_timer(float(param.value), self._sync_subscriptions,
                                                          clock=self._wall_clock)
        if resync:
            self._sync_subscriptions()

    def _own_parameters(self) -> dict[str, Any]:
        return {name: self._param_value(name) for name in self._descriptors}

    @staticmethod
    def _run_parameters_text(value: str) -> tuple[str, str]:
        """(YAML text, file path or '') from run_metadata_yaml."""
        if value and "\n" not in value and Path(value).is_file():
            return Path(value).read_text(encoding="utf-8"), str(Path(value).resolve())
        return value, ""

    def _resolve(self, topic: str) -> str:
        return self.resolve_topic_name(topic)

    # ---- subscriptions -------------------------------------------------------------------
    def _wanted_topics(self, graph: dict[str, list[str]]) -> dict[str, str | None]:
        """topic -> type name (None while unknown)."""
        wanted: dict[str, str | None] = {}
        for topic in self._topics_param:
            if not topic:
                continue
            name = self._resolve(topic)
            types = graph.get(name)
            wanted[name] = types[0] if types else PACKAGE_TOPICS.get(name)
        if self._all_topics:
            for name, types in graph.items():
                hidden = any(part.startswith("_") for part in name.split("/") if part)
                if name not in self._exclude and not hidden and types and name not in wanted:
                    wanted[name] = types[0]
        return wanted

    def _sync_subscriptions(self) -> None:
        if self._closed:
            return
        try:
            graph = {name: types for name, types in self.get_topic_names_and_types()}
        except Exception as exc:  # noqa: BLE001 - e.g. during shutdown
            self.get_logger().warning(f"graph query failed: {exc}", throttle_duration_sec=2.0)
            return
        wanted = self._wanted_topics(graph)
        for topic in list(self._subs):
            if topic not in wanted:
                self.destroy_subscription(self._subs.pop(topic)[0])
                self.get_logger().info(f"stopped recording {topic}")
        for topic, type_name in wanted.items():
            if type_name is None:
                if topic not in self._waiting_logged:
                    self._waiting_logged.add(topic)
                    self.get_logger().info(f"waiting for {topic} to appear (type unknown)")
                continue
            type_name = full_type_name(type_name)
            current = self._subs.get(topic)
            graph_types = [full_type_name(t) for t in graph.get(topic, [])]
            if len(set(graph_types)) > 1 or (current and graph_types and current[1] not in graph_types):
                self.get_logger().warning(
                    f"{topic} has types {graph_types}; recording {current[1] if current else type_name} only",
                    throttle_duration_sec=10.0)
            if current is None:
                self._subscribe(topic, type_name)
            elif current[2] == ReliabilityPolicy.RELIABLE and self._publishers_all_best_effort(topic):
                # A reliable subscription never matches best-effort publishers: re-subscribe.
                self.destroy_subscription(self._subs.pop(topic)[0])
                self._subscribe(topic, current[1])

    def _publishers_all_best_effort(self, topic: str) -> bool:
        infos = self.get_publishers_info_by_topic(topic)
        return bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)

    def _subscription_qos(self, topic: str) -> QoSProfile:
        """Like ros2 bag record: best effort if any publisher is, transient local if all are."""
        infos = self.get_publishers_info_by_topic(topic)
        reliability, durability = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
        if infos:
            if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
                reliability = ReliabilityPolicy.BEST_EFFORT
            if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
                durability = DurabilityPolicy.TRANSIENT_LOCAL
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self._qos_depth,
                          reliability=reliability, durability=durability)

    def _subscribe(self, topic: str, type_name: str) -> None:
        try:
            msg_type = message_class(type_name)
            qos = self._subscription_qos(topic)
            events = SubscriptionEventCallbacks(message_lost=self._make_lost_callback(topic))
            sub = self.create_subscription(msg_type, topic, self._make_callback(topic, type_name), qos,
                                           raw=True, event_callbacks=events)
        except Exception as exc:  # noqa: BLE001 - a missing message package must not stop the others
            self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}", throttle_duration_sec=10.0)
            return
        self._subs[topic] = (sub, type_name, qos.reliability)
        self.get_logger().info(f"recording {topic} [{type_name}] "
                               f"({_policy_name(qos.reliability)}, {_policy_name(qos.durability)}, depth {qos.depth})")

    def _make_callback(self, topic: str, type_name: str) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            self._on_message(topic, type_name, data)
        return on_message

    def _make_lost_callback(self, topic: str) -> Callable[[Any], None]:
        def on_lost(info: Any) -> None:
            # The middleware dropped samples before they reached us (not the writer: it never drops).
            self.messages_lost[topic] = int(info.total_count)
            self.get_logger().warning(f"{topic}: {info.total_count} messages lost before reaching the "
                                      f"recorder (raise qos_depth or reduce load)", throttle_duration_sec=2.0)
        return on_lost

    def _on_message(self, topic: str, type_name: str, data: bytes) -> None:
        if self._closed:
            return
        stamp_ns = self.get_clock().now().nanoseconds
        try:
            if not self.writer.has_topic(topic):
                profiles = [offered_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
                self.writer.add_topic(topic, type_name, profiles)
            self.writer.write(topic, data, stamp_ns)
        except Exception as exc:  # noqa: BLE001 - keep the node alive, say why loudly
            self.get_logger().error(f"cannot write {topic}: {exc}", throttle_duration_sec=2.0)

    # ---- shutdown ------------------------------------------------------------------------
    def close(self) -> None:
        """Stop recording and finish the bag (MCAP summary + final metadata.yaml). Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self.writer.close()
        except Exception as exc:  # noqa: BLE001
            self._log("error", f"closing the bag failed: {exc}")
            return
        counts = self.writer.topic_counts()
        silent = sorted(t for t in self._subs if not counts.get(t))
        summary = ", ".join(f"{t}: {n}" for t, n in sorted(counts.items())) or "no messages"
        self._log("info", f"closed {self.writer.mcap_path}: {summary}")
        if silent:
            self._log("warning", f"no messages on {silent}")
        if self.messages_lost:
            self._log("warning", f"middleware reported lost messages: {self.messages_lost}")

    def _on_context_shutdown(self) -> None:
        # Runs inside Context.shutdown() with the context's lock held: no context.ok() here.
        self._context_down = True
        self.close()

    def _log(self, level: str, text: str) -> None:
        try:
            if self._context_down or not self.context.ok():  # rosout is gone: stderr instead
                raise RuntimeError("context shut down")
            getattr(self.get_logger(), level)(text)
        except Exception:  # noqa: BLE001 - logging may be gone after shutdown
            print(f"[recorder] {text}", file=sys.stderr)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    # destroy_node() closes the bag: Ctrl-C and SIGTERM leave a complete file
    return run_node(RecorderNode, "recorder", args, configuration_errors=(FileExistsError,))


if __name__ == "__main__":
    sys.exit(main())
