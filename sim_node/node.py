"""ROS 2 shell of the simulator: parameters, topics, the realtime and lockstep clocks.

Physics live in ``sim_node.physics`` and rendering in ``sim_node.render``; the true
features come from ``visionpf_ros.core.camera.line_features``. Topics and the lockstep
protocol are those of docs/interfaces.md; docs/simulator.md describes the parameters.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
import rclpy
import rclpy.exceptions
import rclpy.executors
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray

from visionpf_ros.core.camera import CameraIntrinsics, CameraMount, GroundLine, line_features
from visionpf_ros.nodes.runner import run_node

from .physics import DiffDrivePhysics, PhysicsParams
from .render import ENCODINGS, FloorAppearance, FloorRenderer

NS_PER_S = 1_000_000_000
TIMING_MODES = ("realtime", "lockstep")
FINAL_DRAIN_S = 0.5  # [s] wall time main() keeps spinning after the run finished


@dataclass(frozen=True)
class _Spec:
    default: Any
    description: str
    low: Optional[float] = None  # range bounds (inclusive); None = unbounded
    high: Optional[float] = None
    read_only: bool = True  # fixed for a run (restart to change)


# name -> spec. Defaults are the paper's scenario (config/paper.yaml repeats them).
PARAMETERS: dict[str, _Spec] = {
    # timing
    "timing_mode": _Spec("realtime", "realtime (wall clock x rate_factor) or lockstep (docs/interfaces.md)"),
    "rate_factor": _Spec(1.0, "realtime mode: sim seconds per wall second", 0.01, 1000.0, False),
    "lockstep_wait_for_features": _Spec(True, "lockstep: wait for /line_features stamped like each image", read_only=False),
    "lockstep_timeout": _Spec(1.0, "lockstep: wall seconds to wait for features or torques before going on", 0.001, 60.0, False),
    "duration": _Spec(0.0, "sim seconds after which the sim stops advancing; 0 = forever", 0.0, 1.0e6, False),
    "control_period": _Spec(0.01, "T_control [s]: lockstep period, /clock step", 0.0005, 1.0),
    "odom_period": _Spec(0.02, "T_s [s]: /odom and ground-truth pose period (multiple of control_period)", 0.0005, 10.0),
    "image_period": _Spec(0.1, "T_im [s]: camera period (multiple of control_period)", 0.0005, 10.0),
    "physics_dt": _Spec(0.001, "pymunk step [s] (divides control_period)", 1.0e-5, 0.1),
    # robot
    "mass": _Spec(10.0, "m [kg]", 0.01, 1.0e4),
    "inertia": _Spec(1.0, "I [kg m^2] about the vertical axis", 1.0e-4, 1.0e4),
    "half_track": _Spec(0.5, "l [m]: half the distance between the wheels", 0.01, 10.0),
    "wheel_radius": _Spec(0.25, "r [m]", 0.005, 5.0),
    "torque_limit": _Spec(20.0, "[N m] per wheel: applied torques saturate here", 1.0e-3, 1.0e4, False),
    "torque_timeout": _Spec(0.2, "sim seconds without a valid /wheel_torques before the motors go to zero", 0.0, 1.0e3, False),
    "lateral_force_limit": _Spec(0.0, "[N] side friction of the wheels (slip above it); 0 = ideal no-slip", 0.0, 1.0e6, False),
    "odom_wheel_speed_noise": _Spec(0.0, "std of the Gaussian noise on each wheel speed [rad/s] in /odom", 0.0, 100.0, False),
    "seed": _Spec(0, "seed of every random draw (odometry noise, floor texture, image noise)", 0, 2 ** 31 - 1),
    # scenario
    "line_a": _Spec(1.0, "the line y = a x + b: slope a", -1.0e3, 1.0e3),
    "line_b": _Spec(0.0, "the line y = a x + b: intercept b [m]", -1.0e3, 1.0e3),
    "line_direction": _Spec(1, "+1: travel towards increasing x, -1: decreasing x", -1, 1),
    "start_x": _Spec(0.0, "start position x [m] (world)", -1.0e4, 1.0e4),
    "start_y": _Spec(-2.0, "start position y [m] (world)", -1.0e4, 1.0e4),
    "start_yaw": _Spec(0.0, "start yaw [rad]", -10.0, 10.0),
    "start_speed": _Spec(0.0, "start forward speed [m/s]", -10.0, 10.0),
    # camera
    "image_width": _Spec(640, "[px]", 8, 8192),
    "image_height": _Spec(480, "[px]", 8, 8192),
    "fx": _Spec(160.0, "focal length [px]", 1.0, 1.0e5),
    "fy": _Spec(160.0, "focal length [px]", 1.0, 1.0e5),
    "cx": _Spec(319.5, "principal point [px]", -1.0e5, 1.0e5),
    "cy": _Spec(239.5, "principal point [px]", -1.0e5, 1.0e5),
    "distortion": _Spec([0.0, 0.0, 0.0, 0.0, 0.0], "plumb_bob k1 k2 p1 p2 k3"),
    "encoding": _Spec("mono8", "image encoding: mono8, bgr8 or rgb8"),
    "camera_height": _Spec(1.0, "h [m] of the optical centre above the floor (gamma = 1/h)", 0.01, 100.0),
    "camera_d": _Spec(0.0, "d [m]: distance of the optical centre from the robot's centre", 0.0, 100.0),
    "camera_phi": _Spec(0.0, "phi [rad]: bearing of the optical centre in the body frame", -10.0, 10.0),
    "camera_beta": _Spec(0.0, "beta [rad]: yaw of the camera frame from the body frame", -10.0, 10.0),
    # floor and image quality
    "tape_width": _Spec(0.05, "[m]", 0.001, 10.0),
    "tape_color_rgb": _Spec([40.0, 40.0, 40.0], "tape colour (R, G, B) 0-255; mono8 uses its luma"),
    "floor_color_rgb": _Spec([170.0, 170.0, 170.0], "mean floor colour (R, G, B) 0-255; mono8 uses its luma"),
    "floor_contrast": _Spec(25.0, "std of the floor texture [grey levels]", 0.0, 255.0),
    "texture_scale": _Spec(0.05, "[m] size of the floor texture's blotches", 0.001, 10.0),
    "tile_size": _Spec(0.0, "[m] floor tiles with dark joints; 0 = none", 0.0, 100.0),
    "noise_sigma": _Spec(3.0, "image noise std [grey levels on 8 bits]", 0.0, 255.0),
    "blur_sigma": _Spec(0.0, "Gaussian blur [px]; 0 = none", 0.0, 50.0),
    "brightness_gradient": _Spec(0.0, "relative gain change from the image's left to right edge", -1.9, 1.9),
}


def _luma(rgb: tuple[float, float, float]) -> float:
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


def _period_ns(seconds: float) -> int:
    return int(round(seconds * NS_PER_S))


@dataclass(frozen=True)
class SimConfig:
    """Everything the parameters describe, checked together (ValueError with a reason)."""

    values: dict

    def __post_init__(self) -> None:
        v = self.values
        if v["timing_mode"] not in TIMING_MODES:
            raise ValueError(f"timing_mode must be one of {TIMING_MODES}, got {v['timing_mode']!r}")
        if v["encoding"] not in ENCODINGS:
            raise ValueError(f"encoding must be one of {ENCODINGS}, got {v['encoding']!r}")
        if v["line_direction"] not in (1, -1):
            raise ValueError(f"line_direction must be +1 or -1, got {v['line_direction']}")
        for name, spec in PARAMETERS.items():
            value = v[name]
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            if spec.low is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
                if not spec.low <= value <= spec.high:
                    raise ValueError(f"{name} must be in [{spec.low}, {spec.high}], got {value}")
        ctrl = _period_ns(v["control_period"])
        step = _period_ns(v["physics_dt"])
        if abs(v["physics_dt"] * NS_PER_S - step) > 1e-3 or ctrl % step:
            raise ValueError(f"physics_dt ({v['physics_dt']} s) must divide control_period "
                             f"({v['control_period']} s) in whole nanoseconds")
        for name in ("odom_period", "image_period"):
            if _period_ns(v[name]) % ctrl:
                raise ValueError(f"{name} ({v[name]} s) must be a whole multiple of control_period "
                                 f"({v['control_period']} s)")
        if len(v["distortion"]) not in (0, 4, 5):
            raise ValueError(f"distortion must be plumb_bob: 0, 4 or 5 coefficients (k1 k2 p1 p2 [k3]), "
                             f"got {len(v['distortion'])}")
        for name in ("tape_color_rgb", "floor_color_rgb"):
            if len(v[name]) != 3 or not all(0.0 <= c <= 255.0 for c in v[name]):
                raise ValueError(f"{name} must be 3 values in [0, 255], got {list(v[name])}")
        # The core constructors check the rest (positivity, finiteness).
        self.physics_params()
        self.intrinsics()
        self.mount()
        self.line()
        self.appearance()

    def physics_params(self) -> PhysicsParams:
        v = self.values
        return PhysicsParams(mass=v["mass"], inertia=v["inertia"], half_track=v["half_track"],
                             wheel_radius=v["wheel_radius"], torque_limit=v["torque_limit"],
                             lateral_force_limit=v["lateral_force_limit"], physics_dt=v["physics_dt"])

    def intrinsics(self) -> CameraIntrinsics:
        v = self.values
        return CameraIntrinsics(v["image_width"], v["image_height"], v["fx"], v["fy"], v["cx"], v["cy"],
                                tuple(float(c) for c in v["distortion"]))

    def mount(self) -> CameraMount:
        v = self.values
        return CameraMount(v["camera_height"], v["camera_d"], v["camera_phi"], v["camera_beta"])

    def line(self) -> GroundLine:
        v = self.values
        return GroundLine.from_slope_intercept(v["line_a"], v["line_b"], int(v["line_direction"]))

    def appearance(self) -> FloorAppearance:
        v = self.values
        tape = tuple(float(c) for c in v["tape_color_rgb"])
        floor = tuple(float(c) for c in v["floor_color_rgb"])
        return FloorAppearance(tape_width=v["tape_width"], tape_intensity=_luma(tape), tape_color_rgb=tape,
                               floor_intensity=_luma(floor), floor_color_rgb=floor,
                               floor_contrast=v["floor_contrast"], texture_scale=v["texture_scale"],
                               tile_size=v["tile_size"], noise_sigma=v["noise_sigma"],
                               blur_sigma=v["blur_sigma"], brightness_gradient=v["brightness_gradient"],
                               seed=int(v["seed"]))


def _descriptor(name: str, spec: _Spec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, description=spec.description, read_only=spec.read_only)
    if spec.low is not None and not isinstance(spec.default, bool):
        if isinstance(spec.default, int):
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return d


def _stamp(t_ns: int) -> TimeMsg:
    return TimeMsg(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def _stamp_ns(stamp: TimeMsg) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


class SimNode(Node):
    """The simulator node (see module docstring). ``finished`` turns True once
    ``duration`` sim seconds have elapsed."""

    def __init__(self, node_name: str = "sim_node", **node_kwargs: Any) -> None:
        super().__init__(node_name, **node_kwargs)
        for name, spec in PARAMETERS.items():
            self.declare_parameter(name, spec.default, _descriptor(name, spec))
        if self.get_parameter("use_sim_time").value:
            raise ValueError("sim_node owns /clock: use_sim_time must be false for it")
        self._cfg = SimConfig({name: self.get_parameter(name).value for name in PARAMETERS})
        v = self._cfg.values
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._line = self._cfg.line()
        self._mount = self._cfg.mount()
        self._intrinsics = self._cfg.intrinsics()
        self.physics = DiffDrivePhysics(self._cfg.physics_params(), v["start_x"], v["start_y"],
                                        v["start_yaw"], v["start_speed"], 0.0)
        self.renderer = FloorRenderer(self._intrinsics, self._mount, self._line, self._cfg.appearance(),
                                      v["encoding"])
        self._rng = np.random.default_rng(int(v["seed"]))

        self._ctrl_ns = _period_ns(v["control_period"])
        self._odom_ns = _period_ns(v["odom_period"])
        self._image_ns = _period_ns(v["image_period"])
        self._steps_per_period = self._ctrl_ns // _period_ns(v["physics_dt"])
        self._t_ns = 0  # sim time of the start of the current period
        self._finished = False
        # torque command (zero-order hold) and its age
        self._cmd = (0.0, 0.0)
        self._cmd_time_ns: Optional[int] = None  # sim time of the last valid command
        self._timed_out = True
        self.torque_messages = 0
        self.rejected_torque_messages = 0
        # odometry dead reckoning (frame odom = the start pose)
        self._odom_pose = [0.0, 0.0, 0.0]
        self._odom_last_ns: Optional[int] = None

        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # A reliable, volatile publisher matches every subscriber but a transient-local one,
        # so the publishers go without QoS-event handlers: each is one more entity in every
        # executor wait, which lockstep pays several times per control period.
        pub_args = {"event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}
        self._pub_odom = self.create_publisher(Odometry, "/odom", reliable, **pub_args)
        self._pub_pose = self.create_publisher(PoseStamped, "/sim/ground_truth/pose", reliable, **pub_args)
        self._pub_true = self.create_publisher(PointStamped, "/sim/ground_truth/line_features", reliable, **pub_args)
        self._pub_image = self.create_publisher(Image, "/camera/image_raw", reliable, **pub_args)
        self._pub_info = self.create_publisher(CameraInfo, "/camera/camera_info", reliable, **pub_args)
        self._pub_clock = self.create_publisher(ClockMsg, "/clock", reliable, **pub_args)
        self._sub_torque = self.create_subscription(Float64MultiArray, "/wheel_torques", self._on_torque, reliable)
        self._sub_features = self.create_subscription(PointStamped, "/line_features", self._on_features, reliable)
        self._camera_info = self._make_camera_info()
        self._make_messages()
        self._image_msg = Image(height=self._intrinsics.height, width=self._intrinsics.width,
                                encoding=v["encoding"], is_bigendian=0,
                                step=self._intrinsics.width * (1 if v["encoding"] == "mono8" else 3))
        self._image_msg.header.frame_id = "camera_optical_frame"

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._phase = "startup"  # lockstep: startup | features | torque | idle
        self._deadline = 0.0
        self._wait_timer = None
        self._realtime_timer = None
        self._startup_timer = None
        self._ready_since: Optional[float] = None
        if v["timing_mode"] == "lockstep":
            self._make_wait_timer()
            self._startup_timer = self.create_timer(0.05, self._on_startup_tick, clock=self._steady)
        else:
            self._make_realtime_timer()
        self.get_logger().info(
            f"sim_node: {v['timing_mode']} mode, start ({v['start_x']}, {v['start_y']}) yaw {v['start_yaw']}, "
            f"line y = {v['line_a']} x + {v['line_b']} (direction {v['line_direction']}), "
            f"camera {self._intrinsics.width}x{self._intrinsics.height} {v['encoding']} at h = {v['camera_height']} m")

    # ---- public state ---------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """True once ``duration`` sim seconds have been simulated."""
        return self._finished

    @property
    def sim_time_ns(self) -> int:
        return self._t_ns

    @property
    def applied_torques(self) -> tuple[float, float]:
        return self.physics.applied_torques

    # ---- parameters -------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        proposed = dict(self._cfg.values)
        for p in params:
            if p.name == "use_sim_time" and p.value:
                return SetParametersResult(successful=False, reason="sim_node owns /clock: use_sim_time must stay false")
            if p.name not in PARAMETERS:
                continue
            if PARAMETERS[p.name].read_only:
                return SetParametersResult(successful=False, reason=f"{p.name} is fixed for a run (restart to change)")
            value = p.value
            if isinstance(PARAMETERS[p.name].default, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if type(value) is not type(PARAMETERS[p.name].default):
                return SetParametersResult(successful=False, reason=f"{p.name} has the wrong type: {value!r}")
            proposed[p.name] = value
        try:
            cfg = SimConfig(proposed)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        old = self._cfg.values
        self._cfg = cfg
        self.physics.set_params(cfg.physics_params())
        self._set_odometry_covariance()
        if cfg.values["timing_mode"] == "realtime" and cfg.values["rate_factor"] != old["rate_factor"]:
            self._make_realtime_timer()
        if cfg.values["lockstep_timeout"] != old["lockstep_timeout"] and self._wait_timer is not None:
            self._make_wait_timer()
        return SetParametersResult(successful=True)

    # ---- inputs -------------------------------------------------------------------------
    def _on_torque(self, msg: Float64MultiArray) -> None:
        self.torque_messages += 1
        data = list(msg.data)
        if len(data) != 2 or not all(math.isfinite(x) for x in data):
            self.rejected_torque_messages += 1
            self.get_logger().warning(
                f"/wheel_torques rejected (need 2 finite values [tau_left, tau_right], got {data}); "
                "holding the last valid torque", throttle_duration_sec=2.0)
        else:
            self._cmd = (float(data[0]), float(data[1]))
            self._cmd_time_ns = self._t_ns
        if self._phase == "torque":
            self._phase = "idle"
            self._complete_period()

    def _on_features(self, msg: PointStamped) -> None:
        if self._phase == "features" and _stamp_ns(msg.header.stamp) == self._t_ns:
            self._phase = "idle"
            self._release_clock()

    # ---- lockstep -------------------------------------------------------------------
    def _make_wait_timer(self) -> None:
        if self._wait_timer is not None:
            self.destroy_timer(self._wait_timer)
        self._wait_timer = self.create_timer(self._cfg.values["lockstep_timeout"], self._on_wait_timer,
                                             clock=self._steady, autostart=False)

    def _arm_timeout(self) -> None:
        self._deadline = time.monotonic() + self._cfg.values["lockstep_timeout"]
        self._wait_timer.reset()

    def _on_wait_timer(self) -> None:
        if self._phase not in ("features", "torque"):
            self._wait_timer.cancel()
            return
        if time.monotonic() < self._deadline:
            return
        self._wait_timer.cancel()
        t = self._t_ns / NS_PER_S
        if self._phase == "features":
            self.get_logger().warning(f"lockstep: no /line_features stamped {t:.3f} s within "
                                      f"{self._cfg.values['lockstep_timeout']} s; going on",
                                      throttle_duration_sec=2.0)
            self._phase = "idle"
            self._release_clock()
        else:
            self.get_logger().warning(f"lockstep: no /wheel_torques after /clock {t:.3f} s within "
                                      f"{self._cfg.values['lockstep_timeout']} s; holding the last torque",
                                      throttle_duration_sec=2.0)
            self._phase = "idle"
            self._complete_period()

    # Peers must have been visible this long before the first period: discovery is not
    # symmetric, and a peer that has not matched /clock yet would miss the first ticks.
    STARTUP_SETTLE_S = 0.25

    def _on_startup_tick(self) -> None:
        self._publish_clock(0)
        v = self._cfg.values
        ready = (self.count_publishers(self._sub_torque.topic_name) > 0
                 and self._pub_clock.get_subscription_count() > 0)
        if v["lockstep_wait_for_features"]:
            ready = ready and self.count_publishers(self._sub_features.topic_name) > 0 \
                and self._pub_image.get_subscription_count() > 0
        if not ready:
            self._ready_since = None
            return
        now = time.monotonic()
        if self._ready_since is None:
            self._ready_since = now
        if now - self._ready_since < self.STARTUP_SETTLE_S:
            return
        self.destroy_timer(self._startup_timer)
        self._startup_timer = None
        self.get_logger().info("lockstep: peers found, starting")
        self._phase = "idle"
        self._begin_period()

    def _begin_period(self) -> None:
        """Step 1-2 of the protocol for the period starting at self._t_ns."""
        if self._check_finished():
            return
        image = self._publish_sensors(self._t_ns)
        if image and self._cfg.values["lockstep_wait_for_features"]:
            self._phase = "features"
            self._arm_timeout()
            return
        self._release_clock()

    def _release_clock(self) -> None:
        """Step 3-4: publish /clock, then wait for the torque (none at t = 0)."""
        self._publish_clock(self._t_ns)
        if self._t_ns == 0:
            self._complete_period()
            return
        self._phase = "torque"
        self._arm_timeout()

    def _complete_period(self) -> None:
        self._integrate_period()
        self._begin_period()

    # ---- realtime -------------------------------------------------------------------
    def _make_realtime_timer(self) -> None:
        if self._realtime_timer is not None:
            self.destroy_timer(self._realtime_timer)
        period = self._ctrl_ns / NS_PER_S / self._cfg.values["rate_factor"]
        self._realtime_timer = self.create_timer(period, self._on_realtime_tick, clock=self._steady)

    def _on_realtime_tick(self) -> None:
        if self._check_finished():
            return
        self._publish_sensors(self._t_ns)
        self._publish_clock(self._t_ns)
        self._integrate_period()

    # ---- simulation -----------------------------------------------------------------------
    def _check_finished(self) -> bool:
        if self._finished:
            return True
        duration = self._cfg.values["duration"]
        if duration > 0.0 and self._t_ns >= _period_ns(duration):
            self._finished = True
            self._phase = "idle"
            if self._realtime_timer is not None:
                self._realtime_timer.cancel()
            self._publish_sensors(self._t_ns)  # the final state, stamped t = duration
            x, y, yaw, v, w = self.physics.state
            self.get_logger().info(f"sim finished at t = {self._t_ns / NS_PER_S:.3f} s: "
                                   f"pose ({x:.3f}, {y:.3f}, {yaw:.3f}), v = {v:.3f} m/s, w = {w:.3f} rad/s")
            return True
        return False

    def _integrate_period(self) -> None:
        """Apply the held torque (zero after torque_timeout) over [t, t + T_control)."""
        timeout_ns = _period_ns(self._cfg.values["torque_timeout"])
        stale = self._cmd_time_ns is None or self._t_ns - self._cmd_time_ns > timeout_ns
        if stale and not self._timed_out and self._cmd_time_ns is not None:
            self.get_logger().warning(f"no valid /wheel_torques for {self._cfg.values['torque_timeout']} s "
                                      "(sim time): motors at zero torque", throttle_duration_sec=2.0)
        self._timed_out = stale
        tau = (0.0, 0.0) if stale else self._cmd
        self.physics.set_torques(*tau)
        self.physics.step(self._steps_per_period)
        self._t_ns += self._ctrl_ns

    def _publish_clock(self, t_ns: int) -> None:
        self._clock_msg.clock = _stamp(t_ns)
        self._pub_clock.publish(self._clock_msg)

    def _make_messages(self) -> None:
        """Messages reused every period: building an Odometry (two 36-element covariance
        arrays) costs more than publishing it."""
        self._clock_msg = ClockMsg()
        self._odom_msg = Odometry()
        self._odom_msg.header.frame_id = "odom"
        self._odom_msg.child_frame_id = "base_link"
        self._set_odometry_covariance()
        self._pose_msg = PoseStamped()
        self._pose_msg.header.frame_id = "world"
        self._true_msg = PointStamped()
        self._true_msg.header.frame_id = "camera_optical_frame"
        self._true_msg.point.z = 1.0

    def _set_odometry_covariance(self) -> None:
        p = self.physics.params
        sigma = self._cfg.values["odom_wheel_speed_noise"]
        cov = np.zeros(36)
        cov[0] = (p.wheel_radius * sigma) ** 2 / 2.0  # var(v)
        cov[35] = (p.wheel_radius * sigma) ** 2 / (2.0 * p.half_track ** 2)  # var(w)
        self._odom_msg.twist.covariance = cov

    def _publish_sensors(self, t_ns: int) -> bool:
        """Publish what is due at t_ns; True if an image was published."""
        stamp = _stamp(t_ns)
        x, y, yaw, _, _ = self.physics.state
        if t_ns % self._odom_ns == 0:
            self._publish_odometry(t_ns, stamp)
            self._publish_true_pose(stamp, x, y, yaw)
        if t_ns % self._image_ns:
            return False
        img = self.renderer.render(x, y, yaw)
        self._image_msg.header.stamp = stamp
        self._image_msg.data = img.tobytes()
        self._camera_info.header.stamp = stamp
        rho, theta = line_features(x, y, yaw, self._line, self._mount)
        true = self._true_msg
        true.header.stamp = stamp
        true.point.x, true.point.y = rho, theta
        self._pub_true.publish(true)
        self._pub_info.publish(self._camera_info)
        self._pub_image.publish(self._image_msg)
        return True

    def _publish_odometry(self, t_ns: int, stamp: TimeMsg) -> None:
        p = self.physics.params
        omega_l, omega_r = self.physics.wheel_speeds
        sigma = self._cfg.values["odom_wheel_speed_noise"]
        if sigma > 0.0:
            noise = self._rng.normal(0.0, sigma, 2)
            omega_l += float(noise[0])
            omega_r += float(noise[1])
        v = p.wheel_radius * (omega_r + omega_l) / 2.0
        w = p.wheel_radius * (omega_r - omega_l) / (2.0 * p.half_track)
        # Dead reckoning over the last odometry interval (midpoint heading).
        if self._odom_last_ns is not None:
            dt = (t_ns - self._odom_last_ns) / NS_PER_S
            heading = self._odom_pose[2] + 0.5 * w * dt
            self._odom_pose[0] += v * dt * math.cos(heading)
            self._odom_pose[1] += v * dt * math.sin(heading)
            self._odom_pose[2] += w * dt
        self._odom_last_ns = t_ns
        msg = self._odom_msg
        msg.header.stamp = stamp
        ox, oy, oyaw = self._odom_pose
        pose = msg.pose.pose
        pose.position.x, pose.position.y = ox, oy
        pose.orientation.z, pose.orientation.w = math.sin(oyaw / 2), math.cos(oyaw / 2)
        msg.twist.twist.linear.x = v
        msg.twist.twist.angular.z = w
        self._pub_odom.publish(msg)

    def _publish_true_pose(self, stamp: TimeMsg, x: float, y: float, yaw: float) -> None:
        msg = self._pose_msg
        msg.header.stamp = stamp
        msg.pose.position.x, msg.pose.position.y = x, y
        msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        self._pub_pose.publish(msg)

    def _make_camera_info(self) -> CameraInfo:
        k = self._intrinsics
        info = CameraInfo(width=k.width, height=k.height, distortion_model="plumb_bob")
        info.header.frame_id = "camera_optical_frame"
        info.d = [float(c) for c in k.distortion] + [0.0] * (5 - len(k.distortion))
        info.k = [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        info.p = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        return info


def spin_until_finished(node: SimNode) -> None:
    """Spin until shut down or, with ``duration`` > 0, until the run is finished."""
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not node.finished:
            executor.spin_once(timeout_sec=0.1)
        # Let the final messages reach late subscribers before exiting.
        drain_until = time.monotonic() + FINAL_DRAIN_S
        while rclpy.ok() and time.monotonic() < drain_until:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown(timeout_sec=1.0)


def main(args: Optional[list[str]] = None) -> int:
    """``ros2 run visionpf_ros sim_node``: exits 0 when a run of finite ``duration`` is
    finished, so a launch file can end the system on the simulator's exit."""
    return run_node(SimNode, "sim_node", args, spin_until_finished)


if __name__ == "__main__":
    raise SystemExit(main())
