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
Path-following controller: one control period of the chosen law.

With the estimates' integration, projection and freezing, and torque saturation. ROS-free;
``ControllerSupervisor`` (supervisor.py) calls :meth:`PathFollowingController.step` at
100 Hz. The specs of its parameters, :data:`CONTROLLER_PARAMETERS`, sit next to
:class:`ControllerConfig`.

Modes
- ``kinematic``: Theorem 1 (eq. 8) with the nominal gamma; ``kinematic_adaptive``: eq. 11.
  Both command a turn rate (for a velocity-controlled base, cmd_vel) and track
  (v_d, w_cmd) with the torque loop of :func:`laws.velocity_tracking_commands`.
- ``dynamic``: Theorem 2 (eq. 10) with the nominal m, I, gamma.
- ``adaptive``: eq. 14 (default).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Mapping

from .approach import ApproachAngle
from ..geometry.camera import CameraMount
from .interaction import to_virtual_centred
from .laws import (Estimates, Gains, Measurement, Reference, adaptive_dynamic_law,
                   adaptive_kinematic_law, dynamic_law, kinematic_law, lyapunov_tracking,
                   velocity_tracking_commands, yaw_update_rate)
from ..geometry.mount import mount_specs, rotate_line_about
from ..parameters import ParameterSet, ParamSpec
from .robot import RobotParams, commands_from_force_moment, saturate_torques
from ..validation import require_finite, require_positive


class Mode(str, Enum):
    """The control law."""

    KINEMATIC = "kinematic"
    KINEMATIC_ADAPTIVE = "kinematic_adaptive"
    DYNAMIC = "dynamic"
    ADAPTIVE = "adaptive"

    @classmethod
    def parse(cls, name: str) -> "Mode":
        try:
            return cls(name)
        except ValueError:
            raise ValueError(f"mode must be one of {[m.value for m in cls]}, "
                             f"got {name!r}") from None


MODIFICATIONS = ("none", "sigma", "e_modification")
# how many of (gamma, q1..q4) each mode adapts (the first n)
ADAPTED = {Mode.KINEMATIC: 0, Mode.KINEMATIC_ADAPTIVE: 1, Mode.DYNAMIC: 0, Mode.ADAPTIVE: 5}
ESTIMATE_NAMES = ("gamma", "q1", "q2", "q3", "q4")
# labels of ControlOutput.state, in publication order
STATE_FIELDS = ("rho", "theta", "v", "w", "v_d", "delta", "e", "z2", "z3", "w_cmd",
                "u_com", "u_dif", "tau_left", "tau_right", "lyapunov", *ESTIMATE_NAMES,
                "beta_hat", "saturated", "adapting")


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the law needs: mode, gains, the nominal model and the camera mount."""

    mode: Mode = Mode.ADAPTIVE
    gains: Gains = field(default_factory=Gains)
    robot: RobotParams = field(default_factory=RobotParams)  # nominal (estimated) model
    gamma: float = 1.0                 # nominal gamma = f / h [1/m] (stands for the height)
    camera_d: float = 0.0              # optical centre at (d cos phi, d sin phi) [m] in the body
    camera_phi: float = 0.0            # [rad]
    camera_beta: float = 0.0           # yaw of the camera frame from the body frame [rad]
    torque_limit: float = 10.0         # per wheel [N m]
    estimate_min_ratio: float = 0.05   # projection bounds, relative to the initial estimates
    estimate_max_ratio: float = 20.0
    curvature_feedforward: bool = True  # use the measured path curvature in the law
    # on-line estimate of the camera's yaw error (docs/camera_mount.md, section 5); off = paper
    yaw_estimate: bool = False
    lambda_beta: float = 0.5           # its adaptation gain
    yaw_bound: float = 0.35            # projection: |beta_hat| <= this [rad]
    yaw_pivot_x: float = 0.0           # the optical centre in the features' image plane
    yaw_pivot_y: float = 0.0
    # robust modification of the adaptive laws (docs/controller.md, "Robust adaptation")
    adaptation_modification: str = "none"   # none (the paper) | sigma | e_modification
    adaptation_sigma: float = 0.3      # leakage gain towards the nominal values
    adaptation_dead_zone: float = 0.0  # no adaptation while |(e, z2, z3)| <= this (0: off)

    def __post_init__(self) -> None:
        require_positive(gamma=self.gamma, torque_limit=self.torque_limit,
                         estimate_min_ratio=self.estimate_min_ratio,
                         estimate_max_ratio=self.estimate_max_ratio)
        if not self.estimate_min_ratio < 1.0 < self.estimate_max_ratio:
            raise ValueError("estimate bounds must satisfy min_ratio < 1 < max_ratio, got "
                             f"{self.estimate_min_ratio}, {self.estimate_max_ratio}")
        _ = self.mount  # CameraMount checks d, phi and beta
        require_positive(lambda_beta=self.lambda_beta, yaw_bound=self.yaw_bound)
        require_finite(yaw_pivot_x=self.yaw_pivot_x, yaw_pivot_y=self.yaw_pivot_y)
        if self.adaptation_modification not in MODIFICATIONS:
            raise ValueError(f"adaptation_modification must be one of {MODIFICATIONS}, got "
                             f"{self.adaptation_modification!r}")
        require_positive(adaptation_sigma=self.adaptation_sigma)
        if not self.adaptation_dead_zone >= 0.0:
            raise ValueError("adaptation_dead_zone must be >= 0, got "
                             f"{self.adaptation_dead_zone}")

    @property
    def mount(self) -> CameraMount:
        """Return the nominal camera mount; its height is 1 / gamma."""
        return CameraMount(height=1.0 / self.gamma, d=self.camera_d, phi=self.camera_phi,
                           beta=self.camera_beta)

    @property
    def initial_estimates(self) -> Estimates:
        return Estimates.from_model(self.robot, self.gamma)


def build_controller_config(values: Mapping[str, Any]) -> ControllerConfig:
    """Build the ControllerConfig from the values of :data:`CONTROLLER_PARAMETERS`."""
    gains = Gains(k_theta=values["k_theta"], k_w=values["k_w"], k_v=values["k_v"],
                  lambda_gamma=values["lambda_gamma"],
                  lambda_q=tuple(values[f"lambda_q{i}"] for i in range(1, 5)),
                  approach=ApproachAngle(theta_a=values["theta_a"], k_delta=values["k_delta"]))
    robot = RobotParams(mass=values["mass"], inertia=values["inertia"],
                        half_track=values["half_track"], wheel_radius=values["wheel_radius"])
    return ControllerConfig(
        mode=Mode.parse(values["mode"]), gains=gains, robot=robot, gamma=values["gamma"],
        camera_d=values["camera_d"], camera_phi=values["camera_phi"],
        camera_beta=values["camera_beta"], torque_limit=values["torque_limit"],
        estimate_min_ratio=values["estimate_min_ratio"],
        estimate_max_ratio=values["estimate_max_ratio"],
        curvature_feedforward=values["curvature_feedforward"],
        yaw_estimate=values["yaw_estimate"], lambda_beta=values["lambda_beta"],
        yaw_bound=values["yaw_bound"], yaw_pivot_x=values["yaw_pivot_x"],
        yaw_pivot_y=values["yaw_pivot_y"],
        adaptation_modification=values["adaptation_modification"],
        adaptation_sigma=values["adaptation_sigma"],
        adaptation_dead_zone=values["adaptation_dead_zone"])


_LAMBDA_Q = ("p1", "p1 gamma", "p1 / p2", "p2")
# The paper's scenario (section 4); config/paper.yaml holds the 50 %-off nominal model.
CONTROLLER_PARAMETERS: ParameterSet[ControllerConfig] = ParameterSet((
    ParamSpec("mode", Mode.ADAPTIVE.value, "control law: kinematic (Thm 1), kinematic_adaptive "
              "(eq. 11), dynamic (Thm 2), adaptive (eq. 14)",
              choices=tuple(m.value for m in Mode)),
    ParamSpec("k_theta", 1.0, "K_theta: heading-error gain", "1/s", 1e-3, 100.0),
    ParamSpec("k_w", 1.0, "K_w: turn-rate backstepping gain (the paper's K_c)", "1/s", 1e-3,
              100.0),
    ParamSpec("k_v", 1.0, "K_v: speed-tracking gain", "1/s", 1e-3, 100.0),
    ParamSpec("lambda_gamma", 10.0, "adaptation gain of gamma", "", 1e-6, 1e4),
    *(ParamSpec(f"lambda_q{i}", 10.0, f"adaptation gain of q{i} = {q}", "", 1e-6, 1e4)
      for i, q in enumerate(_LAMBDA_Q, start=1)),
    ParamSpec("theta_a", math.pi / 4, "approach angle theta_a of delta(rho), eq. 7", "rad", 1e-3,
              math.pi / 2),
    ParamSpec("k_delta", 1.0, "k_delta of delta(rho) = -theta_a tanh(k_delta rho)", "", 1e-3,
              100.0),
    ParamSpec("mass", 10.0, "nominal (initial estimate) mass m", "kg", 1e-3, 1e4),
    ParamSpec("inertia", 1.0, "nominal (initial estimate) yaw inertia I", "kg m^2", 1e-4, 1e4),
    ParamSpec("gamma", 1.0, "nominal (initial estimate) gamma = f / h", "1/m", 1e-3, 1e3),
    ParamSpec("half_track", 0.5, "half the wheel track l (known geometry)", "m", 1e-3, 10.0),
    ParamSpec("wheel_radius", 0.25, "wheel radius r (known geometry)", "m", 1e-3, 10.0),
    *mount_specs("camera_d", "camera_phi", "camera_beta", read_only=False),
    ParamSpec("torque_limit", 20.0, "per-wheel torque limit", "N m", 1e-3, 1e4),
    ParamSpec("estimate_min_ratio", 0.05, "projection: lower bound of each estimate, relative "
              "to its nominal value", "", 1e-6, 1.0),
    ParamSpec("estimate_max_ratio", 20.0, "projection: upper bound of each estimate, relative "
              "to its nominal value", "", 1.0, 1e6),
    ParamSpec("curvature_feedforward", True, "feed the measured path curvature forward in the "
              "law (docs/curved_paths.md); false: the straight-line law on curves"),
    ParamSpec("yaw_estimate", False, "estimate the camera's yaw error on-line and turn the "
              "features back by it (docs/camera_mount.md); false = the paper"),
    ParamSpec("lambda_beta", 0.5, "adaptation gain of the yaw estimate (stable while "
              "lambda_beta theta_a k_delta |v| < k_theta)", "", 1e-6, 1e4),
    ParamSpec("yaw_bound", 0.35, "projection: |beta_hat| <= yaw_bound", "rad", 1e-3, 1.5),
    ParamSpec("yaw_pivot_x", 0.0, "the point a yaw error turns the floor seen about, the "
              "optical centre, in the features' image plane (ground projection: its base_link "
              "x / virtual_camera_height)", "image-plane units", -100.0, 100.0),
    ParamSpec("yaw_pivot_y", 0.0, "that point's y (ground projection: base_link y / "
              "virtual_camera_height)", "image-plane units", -100.0, 100.0),
    ParamSpec("adaptation_modification", "none", "robust modification of the adaptive laws: "
              "none (the paper), sigma (leakage sigma (x_nominal - x)) or e_modification "
              "(leakage sigma |(e, z2, z3)| (x_nominal - x)); with the projection",
              choices=MODIFICATIONS),
    ParamSpec("adaptation_sigma", 0.3, "leakage gain of the robust modification", "1/s", 1e-6,
              100.0),
    ParamSpec("adaptation_dead_zone", 0.0, "no adaptation while |(e, z2, z3)| is at most this "
              "(0: off)", "", 0.0, 10.0),
), build_controller_config)


@dataclass(frozen=True)
class ControlOutput:
    tau_left: float           # [N m]
    tau_right: float          # [N m]
    w_cmd: float              # turn rate the law asks for (w_r, or w in kinematic modes)
    saturated: bool
    adapted: bool             # the estimates were integrated this period
    state: dict[str, float]   # labelled internal state for recording and plots


class PathFollowingController:
    """The law of the configured mode with its estimates (the only state)."""

    def __init__(self, config: ControllerConfig) -> None:
        self._config = config
        self._estimates = config.initial_estimates
        self._bounds = self._make_bounds(config)
        self._beta_hat = 0.0

    @staticmethod
    def _make_bounds(config: ControllerConfig) -> list[tuple[float, float]]:
        return [(config.estimate_min_ratio * x, config.estimate_max_ratio * x)
                for x in config.initial_estimates.as_tuple()]

    @property
    def config(self) -> ControllerConfig:
        return self._config

    @property
    def estimates(self) -> Estimates:
        return self._estimates

    @property
    def beta_hat(self) -> float:
        """Return the estimate of the camera's yaw error [rad] (0 unless yaw_estimate)."""
        return self._beta_hat

    def reconfigure(self, config: ControllerConfig) -> None:
        """
        Apply new gains and limits from the next step.

        The estimates are kept unless the nominal model or the projection bounds changed
        (then they restart from the new nominal values).
        """
        model_changed = (config.robot != self._config.robot or config.gamma != self._config.gamma
                         or config.estimate_min_ratio != self._config.estimate_min_ratio
                         or config.estimate_max_ratio != self._config.estimate_max_ratio)
        self._config = config
        self._bounds = self._make_bounds(config)
        if model_changed:
            self._estimates = config.initial_estimates
        if not config.yaw_estimate:
            self._beta_hat = 0.0
        self._beta_hat = min(max(self._beta_hat, -config.yaw_bound), config.yaw_bound)

    def centred_features(self, rho_c: float, theta_c: float,
                         kappa: float = 0.0) -> tuple[float, float]:
        """
        Map physical-camera features to the virtual centred camera (gamma estimate).

        kappa: the path's image-plane curvature (the same for both cameras). With the yaw
        estimate on, the floor seen is turned back by the estimated yaw error.
        """
        cfg = self._config
        mount = cfg.mount
        if not mount.is_centred:
            rho_c, theta_c = to_virtual_centred(rho_c, theta_c, self._estimates.gamma, mount,
                                                kappa)
        if cfg.yaw_estimate:  # turn the floor seen back by the yaw error's estimate
            rho_c, theta_c = rotate_line_about(rho_c, theta_c, self._beta_hat, cfg.yaw_pivot_x,
                                               cfg.yaw_pivot_y)
        return rho_c, theta_c

    def step(self, rho: float, theta: float, v: float, w: float, ref: Reference, dt: float,
             adapt: bool = True, kappa: float = 0.0) -> ControlOutput:
        """
        Run one control period.

        (rho, theta) are virtual-centred features, kappa the path's image-plane curvature
        (used only with ``curvature_feedforward``); dt [s] is the period over which the
        estimates' rates are integrated (explicit Euler, projected onto the bounds).
        Adaptation is frozen when ``adapt`` is False or the torques saturate.
        """
        require_positive(dt=dt)
        meas = Measurement(rho, theta, v, w, kappa if self._config.curvature_feedforward else 0.0)
        try:
            err, w_cmd, z2, z3, u_com, u_dif, rates = self._apply_law(meas, ref)
        except ArithmeticError as exc:  # overflow on huge but finite inputs
            raise ValueError(f"control law failed for {meas}: {exc}") from exc
        cfg = self._config
        tau_left, tau_right, saturated = saturate_torques(u_com, u_dif, cfg.torque_limit)
        rates = self._robust_rates(rates, err.e, z2, z3)
        adapted = adapt and not saturated and any(r != 0.0 for r in rates)
        if adapted:
            self._estimates = self._integrate(self._estimates, rates, dt)
        if cfg.yaw_estimate and adapt and not saturated:
            rate = yaw_update_rate(err, meas, cfg.lambda_beta)
            require_finite(rate=rate)
            self._beta_hat = min(max(self._beta_hat + dt * rate, -cfg.yaw_bound), cfg.yaw_bound)
        state = {
            "rho": rho, "theta": theta, "v": v, "w": w, "v_d": ref.v_d,
            "delta": err.delta, "e": err.e, "z2": z2, "z3": z3, "w_cmd": w_cmd,
            "u_com": u_com, "u_dif": u_dif, "tau_left": tau_left, "tau_right": tau_right,
            "lyapunov": lyapunov_tracking(err.e, z2, z3),
            **self._estimates.as_dict(), "beta_hat": self._beta_hat,
            "saturated": float(saturated), "adapting": float(adapted),
        }
        return ControlOutput(tau_left, tau_right, w_cmd, saturated, adapted, state)

    def _apply_law(self, meas: Measurement, ref: Reference):
        """Path error, w_cmd, z2, z3, u_com, u_dif and estimate rates of the mode's law."""
        v, w = meas.v, meas.w
        cfg, est, mode = self._config, self._estimates, self._config.mode
        rates = (0.0,) * 5
        if mode in (Mode.KINEMATIC, Mode.KINEMATIC_ADAPTIVE):
            if mode is Mode.KINEMATIC:
                kin = kinematic_law(meas, ref, est.gamma, cfg.gains)
            else:
                kin = adaptive_kinematic_law(meas, ref, est.gamma, cfg.gains)
                rates = (kin.gamma_dot, 0.0, 0.0, 0.0, 0.0)
            err, w_cmd = kin.error, kin.w
            z2, z3 = w - w_cmd, v - ref.v_d
            u_com, u_dif = velocity_tracking_commands(v, w, ref.v_d, w_cmd, ref.v_d_dot,
                                                      cfg.robot, cfg.gains)
        elif mode is Mode.DYNAMIC:
            robot = RobotParams.from_p(est.q1, est.q4, cfg.robot.half_track,
                                       cfg.robot.wheel_radius)
            dyn = dynamic_law(meas, ref, robot, est.gamma, cfg.gains)
            err, w_cmd, z2, z3 = dyn.error, dyn.w_r, dyn.z2, dyn.z3
            u_com, u_dif = commands_from_force_moment(dyn.force, dyn.moment, robot)
        else:
            ada = adaptive_dynamic_law(meas, ref, est, cfg.gains)
            err, w_cmd, z2, z3 = ada.error, ada.w_r, ada.z2, ada.z3
            u_com, u_dif = ada.u_com, ada.u_dif
            rates = ada.rates
        return err, w_cmd, z2, z3, u_com, u_dif, rates

    def _robust_rates(self, rates: tuple[float, ...], e: float, z2: float,
                      z3: float) -> tuple[float, ...]:
        """
        Apply the robust modification to the law's adaptation rates.

        Dead zone: no adaptation while |(e, z2, z3)| <= adaptation_dead_zone; sigma: rate
        + sigma (x_0 - x); e-modification: rate + sigma |(e, z2, z3)| (x_0 - x), x_0 the
        nominal value. Only the estimates the mode adapts leak.
        """
        cfg = self._config
        kind, zone = cfg.adaptation_modification, cfg.adaptation_dead_zone
        adapted = ADAPTED[cfg.mode]
        if (kind == "none" and zone == 0.0) or not adapted:
            return rates
        norm = math.sqrt(e * e + z2 * z2 + z3 * z3)
        if norm <= zone:
            return (0.0,) * len(rates)
        if kind == "none":
            return rates
        leak = cfg.adaptation_sigma * (norm if kind == "e_modification" else 1.0)
        nominal = self._config.initial_estimates.as_tuple()
        return tuple(r + leak * (x0 - x) if i < adapted else r
                     for i, (r, x, x0) in enumerate(zip(rates, self._estimates.as_tuple(),
                                                        nominal)))

    def _integrate(self, est: Estimates, rates: tuple[float, ...], dt: float) -> Estimates:
        values = []
        for x, r, (lo, hi) in zip(est.as_tuple(), rates, self._bounds):
            require_finite(rate=r)
            values.append(float(min(max(x + dt * r, lo), hi)))
        return Estimates(*values)


def zero_output_state(estimates: Estimates, v: float = math.nan, w: float = math.nan,
                      v_d: float = math.nan, beta_hat: float = math.nan) -> dict[str, float]:
    """
    State with the labels of :meth:`PathFollowingController.step` for zero torque.

    What is published while the line is lost or the data is stale.
    """
    state = dict.fromkeys(STATE_FIELDS, math.nan)
    state.update(v=v, w=w, v_d=v_d, u_com=0.0, u_dif=0.0, tau_left=0.0, tau_right=0.0,
                 saturated=0.0, adapting=0.0, beta_hat=beta_hat, **estimates.as_dict())
    return state
