"""Controller node: wheel torques at 100 Hz from the camera's line features fused with
odometry (the paper's closed loop).

A thin shell over the ROS-free core: ``FeaturePredictor`` propagates the last frame's
features with odometry (and replays odometry since a late frame's stamp),
``PathFollowingController`` runs the law of the chosen mode, ``SpeedProfile`` gives v_d.
This module converts messages, holds parameters, enforces the data-age safety rules and
publishes exactly one ``/wheel_torques`` per timer tick (the lockstep simulator waits for it).

    ros2 run visionpf_ros controller --ros-args --params-file config/paper.yaml

Topics and parameters: docs/controller.md.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from typing import Any, Sequence

import rclpy
import rclpy.exceptions
import rclpy.executors
import rclpy.logging
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from visionpf_ros.core.approach import ApproachAngle
from visionpf_ros.core.camera import CameraMount
from visionpf_ros.core.controller import (STATE_FIELDS, ControllerConfig, Mode,
                                          PathFollowingController, zero_output_state)
from visionpf_ros.core.laws import Gains
from visionpf_ros.core.predictor import FeaturePredictor
from visionpf_ros.core.reference import ProfileKind, SpeedProfile
from visionpf_ros.core.robot import RobotParams
from visionpf_ros.core.validation import require_positive
from visionpf_ros.nodes.runner import run_node

NODE_NAME = "controller"
# appended to STATE_FIELDS in /controller/state (flags are 0/1)
FLAG_FIELDS = ("active", "line_lost", "stale_odometry", "stale_features", "bad_value")
EXTRA_FIELDS = ("frame_stamp", "frame_age", "odometry_age", "v_d_dot")
STATE_NAMES = (*STATE_FIELDS, *FLAG_FIELDS, *EXTRA_FIELDS)
WARN_PERIOD = 2.0  # [s] throttle of repeated warnings


@dataclass(frozen=True)
class _Spec:
    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None


# The paper's scenario (section 4); config/paper.yaml holds the 50 %-off nominal model.
PARAMETERS: tuple[_Spec, ...] = (
    _Spec("mode", "adaptive", "control law: kinematic (Thm 1), kinematic_adaptive (eq. 11), "
          "dynamic (Thm 2), adaptive (eq. 14)"),
    _Spec("k_theta", 1.0, "K_theta [1/s]: heading-error gain", 1e-3, 100.0),
    _Spec("k_w", 1.0, "K_w [1/s]: turn-rate backstepping gain (the paper's K_c)", 1e-3, 100.0),
    _Spec("k_v", 1.0, "K_v [1/s]: speed-tracking gain", 1e-3, 100.0),
    _Spec("lambda_gamma", 10.0, "adaptation gain of gamma", 1e-6, 1e4),
    _Spec("lambda_q1", 10.0, "adaptation gain of q1 = p1", 1e-6, 1e4),
    _Spec("lambda_q2", 10.0, "adaptation gain of q2 = p1 gamma", 1e-6, 1e4),
    _Spec("lambda_q3", 10.0, "adaptation gain of q3 = p1 / p2", 1e-6, 1e4),
    _Spec("lambda_q4", 10.0, "adaptation gain of q4 = p2", 1e-6, 1e4),
    _Spec("theta_a", math.pi / 4, "approach angle theta_a [rad] of delta(rho), eq. 7", 1e-3,
          math.pi / 2),
    _Spec("k_delta", 1.0, "k_delta of delta(rho) = -theta_a tanh(k_delta rho)", 1e-3, 100.0),
    _Spec("v_d", 0.5, "desired forward speed [m/s] (negative: backwards)", -5.0, 5.0),
    _Spec("profile", "constant", "v_d profile: constant, or ramp (from the current speed at "
          "accel_limit)"),
    _Spec("accel_limit", 0.5, "ramp slope |v_d_dot| [m/s^2] of the ramp profile", 1e-3, 20.0),
    _Spec("mass", 10.0, "nominal (initial estimate) mass m [kg]", 1e-3, 1e4),
    _Spec("inertia", 1.0, "nominal (initial estimate) yaw inertia I [kg m^2]", 1e-4, 1e4),
    _Spec("gamma", 1.0, "nominal (initial estimate) gamma = f / h [1/m]", 1e-3, 1e3),
    _Spec("half_track", 0.5, "half the wheel track l [m] (known geometry)", 1e-3, 10.0),
    _Spec("wheel_radius", 0.25, "wheel radius r [m] (known geometry)", 1e-3, 10.0),
    _Spec("camera_d", 0.0, "distance d [m] of the optical centre from the robot's centre", 0.0,
          10.0),
    _Spec("camera_phi", 0.0, "bearing phi [rad] of the optical centre in the body frame",
          -math.pi, math.pi),
    _Spec("camera_beta", 0.0, "yaw beta [rad] of the camera frame from the body frame",
          -math.pi, math.pi),
    _Spec("torque_limit", 20.0, "per-wheel torque limit [N m]", 1e-3, 1e4),
    _Spec("estimate_min_ratio", 0.05, "projection: lower bound of each estimate, relative to "
          "its nominal value", 1e-6, 1.0),
    _Spec("estimate_max_ratio", 20.0, "projection: upper bound of each estimate, relative to "
          "its nominal value", 1.0, 1e6),
    _Spec("feature_timeout", 0.5, "zero torque when the newest valid frame is older than this "
          "[s]", 1e-3, 60.0),
    _Spec("odometry_timeout", 0.1, "zero torque when the newest odometry is older than this "
          "[s]", 1e-3, 60.0),
    _Spec("control_period", 0.01, "T_control [s] of the torque timer (the paper: 0.01)", 1e-4,
          1.0),
    _Spec("confidence_threshold", 0.5, "frames with confidence below this count as no line",
          0.0, 1.0),
    _Spec("future_stamp_tolerance", 0.05, "reject messages stamped more than this [s] after "
          "now", 0.0, 10.0),
    _Spec("odometry_history", 2.0, "odometry kept for replaying late frames [s]", 0.05, 60.0),
)
_SPECS = {s.name: s for s in PARAMETERS}


@dataclass(frozen=True)
class NodeSettings:
    """Data-age and input rules of the node (not part of the control law)."""

    feature_timeout: float = 0.5         # [s]
    odometry_timeout: float = 0.1        # [s]
    control_period: float = 0.01         # [s]
    confidence_threshold: float = 0.5
    future_stamp_tolerance: float = 0.05  # [s]
    odometry_history: float = 2.0        # [s]

    def __post_init__(self) -> None:
        require_positive(feature_timeout=self.feature_timeout,
                         odometry_timeout=self.odometry_timeout,
                         control_period=self.control_period,
                         odometry_history=self.odometry_history)
        if not 0.0 <= self.confidence_threshold <= 1.0:
            raise ValueError(f"confidence_threshold must be in [0, 1], got {self.confidence_threshold}")
        if not (math.isfinite(self.future_stamp_tolerance) and self.future_stamp_tolerance >= 0.0):
            raise ValueError(f"future_stamp_tolerance must be >= 0, got {self.future_stamp_tolerance}")


def build_config(values: dict[str, Any]) -> tuple[ControllerConfig, SpeedProfile, NodeSettings]:
    """Core configuration from parameter values; the core's dataclasses raise ValueError
    with a reason for anything invalid."""
    f = {k: v for k, v in values.items()}
    gains = Gains(k_theta=f["k_theta"], k_w=f["k_w"], k_v=f["k_v"],
                  lambda_gamma=f["lambda_gamma"],
                  lambda_q=(f["lambda_q1"], f["lambda_q2"], f["lambda_q3"], f["lambda_q4"]),
                  approach=ApproachAngle(theta_a=f["theta_a"], k_delta=f["k_delta"]))
    robot = RobotParams(mass=f["mass"], inertia=f["inertia"], half_track=f["half_track"],
                        wheel_radius=f["wheel_radius"])
    require_positive(gamma=f["gamma"])
    mount = CameraMount(height=1.0 / f["gamma"], d=f["camera_d"], phi=f["camera_phi"],
                        beta=f["camera_beta"])
    config = ControllerConfig(mode=Mode.parse(f["mode"]), gains=gains, robot=robot,
                              gamma=f["gamma"], mount=mount, torque_limit=f["torque_limit"],
                              estimate_min_ratio=f["estimate_min_ratio"],
                              estimate_max_ratio=f["estimate_max_ratio"])
    profile = SpeedProfile(v_d=f["v_d"], kind=ProfileKind.parse(f["profile"]),
                           accel_limit=f["accel_limit"])
    settings = NodeSettings(**{k: f[k] for k in NodeSettings.__dataclass_fields__})
    return config, profile, settings


def _stamp_seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _descriptor(spec: _Spec) -> ParameterDescriptor:
    if isinstance(spec.default, str):
        return ParameterDescriptor(description=spec.description,
                                   type=ParameterType.PARAMETER_STRING)
    return ParameterDescriptor(
        description=spec.description, type=ParameterType.PARAMETER_DOUBLE,
        floating_point_range=[FloatingPointRange(from_value=float(spec.low),
                                                 to_value=float(spec.high), step=0.0)])


class ControllerNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("node_name", NODE_NAME)
        super().__init__(**node_kwargs)
        for spec in PARAMETERS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        self._values = {s.name: self.get_parameter(s.name).value for s in PARAMETERS}
        # invalid start-up values are a configuration error: fail loudly with the reason
        config, self._profile, self._settings = build_config(self._values)
        self._controller = PathFollowingController(config)
        self._predictor = FeaturePredictor(self._controller.estimates.gamma,
                                           history=self._settings.odometry_history)

        # latest data [s of the node's clock]
        self._odom_stamp: float | None = None
        self._twist = (0.0, 0.0)
        self._frame_stamp: float | None = None   # newest frame (valid or no-line)
        self._line_lost = False
        self._last_tick: float | None = None
        self._profile_start: tuple[float, float] | None = None  # (time, speed) of (re)start
        self._unsafe_reason: str | None = None
        self.tick_count = 0

        self._torque_pub = self.create_publisher(Float64MultiArray, "/wheel_torques", 10)
        self._cmd_vel_pub = self.create_publisher(TwistStamped, "/cmd_vel", 10)
        self._state_pub = self.create_publisher(JointState, "/controller/state", 10)
        self.create_subscription(PointStamped, "/line_features", self._on_features, 10)
        self.create_subscription(Odometry, "/odom", self._on_odometry, 10)
        self._timer = self.create_timer(self._settings.control_period, self._on_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f"controller: mode {config.mode.value}, v_d {self._profile.v_d} m/s "
            f"({self._profile.kind.value}), T_control {self._settings.control_period} s, "
            f"nominal m {config.robot.mass} kg, I {config.robot.inertia} kg m^2, "
            f"gamma {config.gamma} 1/m")

    # --- read-only views (tests, benchmarks) ---------------------------------------------
    @property
    def controller(self) -> PathFollowingController:
        return self._controller

    @property
    def predictor(self) -> FeaturePredictor:
        return self._predictor

    @property
    def settings(self) -> NodeSettings:
        return self._settings

    @property
    def profile(self) -> SpeedProfile:
        return self._profile

    # --- parameters ----------------------------------------------------------------------
    def _on_set_parameters(self, params: Sequence[Parameter]) -> SetParametersResult:
        values = dict(self._values)
        for p in params:
            if p.name not in _SPECS:
                continue
            value = p.value
            if isinstance(_SPECS[p.name].default, float) and isinstance(value, int) \
                    and not isinstance(value, bool):
                value = float(value)
            values[p.name] = value
        try:
            config, profile, settings = build_config(values)
        except (ValueError, TypeError, KeyError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self._values = values
        self._apply(config, profile, settings)
        return SetParametersResult(successful=True)

    def _apply(self, config: ControllerConfig, profile: SpeedProfile,
               settings: NodeSettings) -> None:
        old = self._controller.config
        self._controller.reconfigure(config)
        if profile != self._profile:
            self._profile = profile
            self._profile_start = None  # restart the profile from the current speed
        if settings.odometry_history != self._settings.odometry_history:
            self._predictor.history = settings.odometry_history
        if settings.control_period != self._settings.control_period:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(settings.control_period, self._on_timer)
        self._settings = settings
        if config != old:
            self.get_logger().info(f"controller reconfigured: mode {config.mode.value}")

    # --- inputs --------------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _warn(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=WARN_PERIOD)

    def _from_future(self, stamp: float, what: str) -> bool:
        now = self._now()
        if stamp > now + self._settings.future_stamp_tolerance:
            self._warn(f"{what} stamped {stamp - now:.3f} s in the future: ignored "
                       "(clock mismatch? check use_sim_time)")
            return True
        return False

    def _on_odometry(self, msg: Odometry) -> None:
        stamp = _stamp_seconds(msg.header.stamp)
        v, w = msg.twist.twist.linear.x, msg.twist.twist.angular.z
        if not _finite(v, w):
            self._warn(f"odometry with non-finite twist (v={v}, w={w}): ignored")
            return
        if self._from_future(stamp, "odometry"):
            return
        if self._odom_stamp is not None and stamp < self._odom_stamp:
            self._warn(f"odometry stamp went backwards by {self._odom_stamp - stamp:.3f} s: ignored")
            return
        self._predictor.add_odometry(stamp, v, w)
        self._odom_stamp = stamp
        self._twist = (v, w)

    def _on_features(self, msg: PointStamped) -> None:
        stamp = _stamp_seconds(msg.header.stamp)
        rho_c, theta_c, confidence = msg.point.x, msg.point.y, msg.point.z
        if self._from_future(stamp, "line features"):
            return
        if self._frame_stamp is not None and stamp < self._frame_stamp:
            self._warn(f"line features older than the last frame by {self._frame_stamp - stamp:.3f} s: "
                       "ignored")
            return
        no_line = not math.isfinite(confidence) or confidence < self._settings.confidence_threshold \
            or confidence <= 0.0
        if not no_line and not _finite(rho_c, theta_c):
            self._warn(f"line features with confidence {confidence} but non-finite "
                       f"(rho={rho_c}, theta={theta_c}): ignored")
            return
        self._frame_stamp = stamp
        if no_line:
            # not a valid feature: the law goes on with the prediction from the last valid
            # frame (adaptation frozen) until that is feature_timeout old, then zero torque
            self._line_lost = True
            return
        try:
            rho0, theta0 = self._controller.centred_features(rho_c, theta_c)
            self._predictor.gamma = self._controller.estimates.gamma
            self._predictor.add_frame(stamp, rho0, theta0)
        except (ValueError, ArithmeticError) as err:
            self._warn(f"line features rejected: {err}")
            return
        self._line_lost = False

    # --- the control period --------------------------------------------------------------
    def _on_timer(self) -> None:
        """Exactly one /wheel_torques per tick, whatever happens."""
        clock_now = self.get_clock().now()
        now = clock_now.nanoseconds * 1e-9
        self.tick_count += 1
        try:
            torques, cmd, state = self.compute(now)
        except (ValueError, ArithmeticError) as err:  # bad numbers: e.g. overflow in a law
            self._warn(f"control step failed, holding zero torque: {err}")
            torques, cmd, state = self._zero(now, bad_value=True)
        self._publish(clock_now.to_msg(), torques, cmd, state)

    def compute(self, now: float) -> tuple[tuple[float, float], tuple[float, float] | None,
                                           dict[str, float]]:
        """Torques, (v, w) command for kinematic modes, labelled state at time ``now`` [s].
        The timer body without DDS (the benchmark times this)."""
        if self._last_tick is not None and now < self._last_tick:
            self.get_logger().warning(f"time jumped backwards ({self._last_tick:.3f} -> {now:.3f} s): "
                                      "dropping buffered odometry and frames")
            self._reset_data()
        self._last_tick = now
        reason = self._unsafe(now)
        self._log_transition(reason)
        if reason is not None:
            self._profile_start = None
            return self._zero(now)
        predicted = self._predictor.predict(now)
        assert predicted is not None  # _unsafe() checked the anchor
        rho, theta = predicted
        v, w = self._twist
        if self._profile_start is None:
            self._profile_start = (now, v)
        t0, v0 = self._profile_start
        ref = self._profile.reference(max(now - t0, 0.0), v0)
        out = self._controller.step(rho, theta, v, w, ref, dt=self._settings.control_period,
                                    adapt=not self._line_lost)
        # keep the predictor's gamma on the estimate the law just used
        self._predictor.gamma = self._controller.estimates.gamma
        state = dict(out.state)
        state.update(self._flags(now, active=True), v_d_dot=ref.v_d_dot)
        cmd = (ref.v_d, out.w_cmd) if self._is_kinematic() else None
        return (out.tau_left, out.tau_right), cmd, state

    def _is_kinematic(self) -> bool:
        return self._controller.config.mode in (Mode.KINEMATIC, Mode.KINEMATIC_ADAPTIVE)

    def _unsafe(self, now: float) -> str | None:
        reasons = []
        if self._odom_stamp is None:
            reasons.append("no odometry yet")
        elif now - self._odom_stamp > self._settings.odometry_timeout:
            reasons.append(f"odometry older than {self._settings.odometry_timeout} s")
        anchor = self._predictor.anchor
        if anchor is None:
            reasons.append("no line in view" if self._line_lost else "no line features yet")
        elif now - anchor.stamp > self._settings.feature_timeout:
            reasons.append(f"no line in view for {self._settings.feature_timeout} s"
                           if self._line_lost else
                           f"line features older than {self._settings.feature_timeout} s")
        return ", ".join(reasons) if reasons else None

    def _log_transition(self, reason: str | None) -> None:
        if reason is not None and self._unsafe_reason is None:
            self.get_logger().warning(f"holding zero torque, adaptation frozen: {reason}")
        elif reason is None and (self._unsafe_reason is not None or self.tick_count == 1):
            self.get_logger().info("valid features and odometry: controlling")
        self._unsafe_reason = reason

    def _flags(self, now: float, active: bool, bad_value: bool = False) -> dict[str, float]:
        anchor = self._predictor.anchor
        odom_age = math.inf if self._odom_stamp is None else now - self._odom_stamp
        frame_stamp = math.nan if anchor is None else anchor.stamp
        frame_age = math.inf if anchor is None else now - anchor.stamp
        return {
            "active": float(active), "line_lost": float(self._line_lost),
            "stale_odometry": float(odom_age > self._settings.odometry_timeout),
            "stale_features": float(not self._line_lost
                                    and frame_age > self._settings.feature_timeout),
            "bad_value": float(bad_value),
            "frame_stamp": frame_stamp, "frame_age": frame_age, "odometry_age": odom_age,
        }

    def _zero(self, now: float, bad_value: bool = False):
        v, w = self._twist if self._odom_stamp is not None else (math.nan, math.nan)
        state = zero_output_state(self._controller.estimates, v, w, self._profile.v_d)
        state.update(self._flags(now, active=False, bad_value=bad_value), v_d_dot=0.0)
        cmd = (0.0, 0.0) if self._is_kinematic() else None
        return (0.0, 0.0), cmd, state

    def _reset_data(self) -> None:
        self._predictor.reset()
        self._odom_stamp = None
        self._twist = (0.0, 0.0)
        self._frame_stamp = None
        self._line_lost = False
        self._profile_start = None

    def _publish(self, stamp: Time, torques: tuple[float, float],
                 cmd: tuple[float, float] | None, state: dict[str, float]) -> None:
        tau_left, tau_right = torques
        if not _finite(tau_left, tau_right):  # never reached with the core's checks
            tau_left = tau_right = 0.0
        self._torque_pub.publish(Float64MultiArray(data=[float(tau_left), float(tau_right)]))
        if cmd is not None:
            twist = TwistStamped()
            twist.header.stamp = stamp
            twist.header.frame_id = "base_link"
            twist.twist.linear.x, twist.twist.angular.z = float(cmd[0]), float(cmd[1])
            self._cmd_vel_pub.publish(twist)
        js = JointState()
        js.header.stamp = stamp
        js.name = list(STATE_NAMES)
        js.position = [float(state.get(k, math.nan)) for k in STATE_NAMES]
        self._state_pub.publish(js)


def main(args: list[str] | None = None) -> int:
    """``controller [--executor single|events] --ros-args ...``: events selects
    rclpy.experimental.EventsExecutor (lower timer jitter and CPU, bench/bench_controller.py)."""
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog="controller", description=__doc__.splitlines()[0])
    parser.add_argument("--executor", choices=("single", "events"), default="single",
                        help="executor to spin the node in (default: SingleThreadedExecutor)")
    options = parser.parse_args(remove_ros_args(argv)[1:])

    def spin(node: ControllerNode) -> int:
        if options.executor == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor()
        else:
            executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        # EventsExecutor.spin() busy-waits on a core and never sees SIGINT (rclpy 7.1.6);
        # bounded spin_once calls do neither, for both executors
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0

    return run_node(ControllerNode, NODE_NAME, argv, spin)


if __name__ == "__main__":
    raise SystemExit(main())
