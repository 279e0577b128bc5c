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
The closed loop without DDS: physics, camera, detector, predictor and law called directly.

The ``core`` fidelity of the sweep (docs/sweep.md). It builds what the three nodes build
from the same parameter values (``sim_node``, ``line_detector`` and ``controller`` sections of
a parameter tree, checked by the nodes' parameter sets): the simulator's :class:`Simulation`,
the detector node's :class:`FeaturePipeline` (the line detector of any mount, its curve and
the tape's visible end) and the :class:`ControllerSupervisor`, and calls
them in the order of the lockstep protocol of docs/interfaces.md, with the same
integer-nanosecond clock and the same stamp conversions as the messages:

1. at t: odometry (every ``odom_period``), then image, true features and detection (every
   ``image_period``), all stamped t;
2. the controller's tick at t (none at t = 0), one torque;
3. the torque held over [t, t + ``control_period``) (zero after ``torque_timeout``), physics.

At ``t = duration`` the final sensors are taken and the run ends (no tick). Given the same
parameters, the result is that of the ``ros`` fidelity (the nodes in lockstep), which the
tests check. This module is the ``closed_loop`` plug-in (``visionpf_ros.plugins.ClosedLoop``,
declared in setup.py): the sweep finds it among the installed entry points, without importing
the simulator.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Mapping

import numpy as np

from visionpf_ros.core.geometry.camera import CameraIntrinsics, validate_camera_info
from visionpf_ros.core.control.controller import ESTIMATE_NAMES
from visionpf_ros.core.vision.feature_pipeline import NODE_PARAMETERS as DETECTOR_PARAMETERS
from visionpf_ros.core.vision.feature_pipeline import FeaturePipeline, NodeSettings
from visionpf_ros.core.vision.features import Features
from visionpf_ros.core.control.supervisor import PARAMETERS as SUPERVISOR_PARAMETERS
from visionpf_ros.core.control.supervisor import ControllerSupervisor
from visionpf_ros.core.run_metrics import RunTrace

from .config import PARAMETERS as SIM_PARAMETERS
from .config import SimConfig
from .simulation import Simulation

NS_PER_S = 1_000_000_000
IGNORED = frozenset({"use_sim_time"})  # node-level parameters without a meaning here


def _stamp_seconds(t_ns: int) -> float:
    """Return a message stamp as the nodes read it: sec + 1e-9 nanosec."""
    return t_ns // NS_PER_S + 1e-9 * (t_ns % NS_PER_S)


def _validated(parameters, values: Mapping[str, Any], node: str):
    values = {k: v for k, v in values.items() if k not in IGNORED}
    try:
        return parameters.validate(values)[1]
    except ValueError as exc:
        raise ValueError(f"{node}.{exc}") from None


def sim_config(values: Mapping[str, Any]) -> SimConfig:
    """Build the simulator's configuration from its ``sim_node`` parameters (as the node does)."""
    return _validated(SIM_PARAMETERS, values, "sim_node")


def detector_config(values: Mapping[str, Any]) -> NodeSettings:
    """Build the line detector node's configuration (mount, curvature) from its parameters."""
    return _validated(DETECTOR_PARAMETERS, values, "line_detector")


def controller_supervisor(values: Mapping[str, Any]) -> ControllerSupervisor:
    """Build the controller node's core (law, predictor, profile, safety rules) from parameters."""
    return ControllerSupervisor(_validated(SUPERVISOR_PARAMETERS, values, "controller"))


def detector_intrinsics(intr: CameraIntrinsics) -> CameraIntrinsics:
    """Return the intrinsics the detector node reads from the simulator's CameraInfo."""
    from .messages import camera_info

    info = camera_info(intr)
    return validate_camera_info(info.width, info.height, info.k, info.d, info.distortion_model,
                                info.binning_x, info.binning_y, info.roi.width, info.roi.height)


def _as_range(distance: float, visible: float) -> tuple[float, float]:
    """Return what sensor_msgs/Range carries of them (float32 fields), as the node reads it."""
    return float(np.float32(distance)), float(np.float32(visible))


def _as_path(poses: np.ndarray) -> np.ndarray:
    """Return what nav_msgs/Path carries of (x, y, yaw): yaw through its half-angle quaternion."""
    return np.array([(x, y, 2.0 * math.atan2(math.sin(0.5 * yaw), math.cos(0.5 * yaw)))
                     for x, y, yaw in poses], dtype=float).reshape(-1, 3)


def _record_truth(trace: RunTrace, t_ns: int, sensors) -> None:
    """Append the ground truth the simulator publishes with odometry (pose, path error)."""
    trace.truth_t_ns.append(t_ns)
    for name, value in zip(("pose_x", "pose_y", "pose_yaw"), sensors.pose):
        getattr(trace, name).append(float(value))
    error = sensors.path_error or (math.nan, math.nan, math.nan)
    for name, value in zip(("path_d", "path_heading", "path_s"), error):
        getattr(trace, name).append(float(value))


def run(sim: Mapping[str, Any], detector: Mapping[str, Any], controller: Mapping[str, Any],
        wall_timeout: float | None = None,
        should_stop: Callable[[], bool] = lambda: False) -> RunTrace:
    """
    One closed-loop run of ``sim['duration']`` sim seconds (> 0) from parameter values.

    Raises TimeoutError past ``wall_timeout`` wall seconds; ``should_stop()`` ends it early
    (``completed`` False).
    """
    cfg = sim_config(sim)
    if not cfg.timing.duration > 0.0:
        raise ValueError("sim_node.duration: must be > 0 for a closed-loop run")
    pipeline = FeaturePipeline(detector_config(detector))
    supervisor = controller_supervisor(controller)
    # the controller subscribes curve_features instead of line_features
    curve_input = supervisor.settings.feature_input == "curve"
    simulation = Simulation(cfg)
    intr = cfg.intrinsics
    detector_intr = detector_intrinsics(intr)
    pipeline.prepare(detector_intr)  # as the node does on the first CameraInfo
    step_bytes = intr.width * (1 if cfg.encoding == "mono8" else 3)
    ctrl_ns = cfg.timing.control_ns
    trace = RunTrace(control_period=ctrl_ns / NS_PER_S)
    started = time.monotonic()
    while True:
        final = simulation.reached_end()
        t = simulation.t_ns
        # what the controller node's clock reads when the sensors of t arrive: the last
        # /clock, released at the previous period (0 before the first)
        node_now = max(t - ctrl_ns, 0) * 1e-9
        stamp = _stamp_seconds(t)
        sensors = simulation.sensors()
        if sensors.odometry is not None:
            supervisor.on_odometry(stamp, sensors.odometry.v, sensors.odometry.w, node_now)
            pipeline.on_odometry(stamp, sensors.odometry.v, sensors.odometry.w)  # as the node
            _record_truth(trace, t, sensors)
        if sensors.image is not None:
            rho, theta = sensors.features
            trace.true_t_ns.append(t)
            trace.true_rho.append(rho)
            trace.true_theta.append(theta)
        if final:
            break
        if sensors.image is not None:
            image, order = pipeline.decode(sensors.image.tobytes(), intr.width, intr.height,
                                           step_bytes, cfg.encoding)
            found = pipeline.line(image, detector_intr, stamp, order or "rgb")
            trace.frames += 1
            # what the controller reads: line_features, or curve_features (published with
            # curvature_enabled only); a frame "with a line" is one whose features hold one
            features = Features.of_line(found)
            if curve_input:
                features = (Features.of_curve(pipeline.curve())
                            if pipeline.curvature.enabled else None)
            trace.frames_with_line += features is not None and features.confidence > 0.0 \
                and math.isfinite(features.rho)
            supervisor.on_tape_end(stamp, *_as_range(*pipeline.tape_end()), node_now)  # as
            supervisor.on_tape_path(stamp, _as_path(pipeline.tape_path()), node_now)  # the node
            if features is not None:
                supervisor.on_features(stamp, features.rho, features.theta, features.confidence,
                                       node_now, kappa=features.kappa)
            if should_stop():
                break
            if wall_timeout is not None and time.monotonic() - started > wall_timeout:
                raise TimeoutError(f"run exceeded the wall timeout of {wall_timeout:g} s at "
                                   f"sim t = {t / NS_PER_S:.2f} s")
        if t > 0:  # the controller's timer first fires one period after start
            result = supervisor.step(t * 1e-9)
            torques = result.torques
            simulation.command(torques)
            trace.torque_left.append(float(torques[0]))
            trace.torque_right.append(float(torques[1]))
            trace.line_lost.append(supervisor.line_lost)
            trace.saturated.append(bool(result.state["saturated"]))
        simulation.step()
    trace.sim_time = simulation.t_ns / NS_PER_S
    trace.completed = simulation.finished
    trace.loop_wall_time = time.monotonic() - started
    estimates = supervisor.controller.estimates
    trace.estimates = {name: float(getattr(estimates, name)) for name in ESTIMATE_NAMES}
    return trace


def validate(sim: Mapping[str, Any], detector: Mapping[str, Any],
             controller: Mapping[str, Any]) -> None:
    """Check the parameters of a run as the nodes would (ValueError naming the parameter)."""
    sim_config(sim)
    detector_config(detector)
    controller_supervisor(controller)
