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
The paper's control laws, each in one place, with their Lyapunov functions.

Theorem 1 (eq. 8), eq. 11, Theorem 2 (eq. 10) and the adaptive dynamic law (eq. 12-14);
not from the paper: the kinematic modes' velocity loop and the controlled stop's braking law.

Inputs are the features (rho, theta) of a virtual camera at the robot's centre, aligned
with the body (``interaction.to_virtual_centred``), and the body twist (v, w), with

    rho_dot = gamma v sin(theta),  theta_dot = -w      (eq. 3-4, ``interaction.feature_rates``)
    e = theta - delta(rho)                                             (tracking error)
    z2 = w - w_r,  z3 = v - v_d                                        (backstepping errors)

Derivations and every deviation from the paper: docs/conventions.md.

Curved paths (docs/curved_paths.md): a measurement with image-plane curvature kappa != 0
adds the path's turn rate gamma v c, c = kappa cos(theta) / (1 + kappa rho), to theta_dot
and the matching feed-forward to every law: delta' sin(theta) becomes
delta' sin(theta) - c wherever it stands for -e_dot's feature part. kappa = 0 runs the
straight-line expressions unchanged (bit for bit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .approach import ApproachAngle
from .interaction import (curvature_ratio, curvature_ratio_partials, feature_rates,
                          path_turn_rate, rho_acceleration)
from .robot import RobotParams, commands_from_accelerations
from ..validation import require_finite, require_positive


@dataclass(frozen=True)
class Gains:
    k_theta: float = 1.0        # K_theta [1/s]
    k_w: float = 1.0            # K_w [1/s] (the paper's K_c in Theorem 2)
    k_v: float = 1.0            # K_v [1/s]
    lambda_gamma: float = 10.0  # adaptation gain of gamma
    lambda_q: tuple[float, float, float, float] = (10.0, 10.0, 10.0, 10.0)
    approach: ApproachAngle = ApproachAngle()

    def __post_init__(self) -> None:
        require_positive(k_theta=self.k_theta, k_w=self.k_w, k_v=self.k_v,
                         lambda_gamma=self.lambda_gamma)
        if len(self.lambda_q) != 4:
            raise ValueError(f"lambda_q needs 4 gains, got {len(self.lambda_q)}")
        require_positive(**{f"lambda_q[{i}]": g for i, g in enumerate(self.lambda_q)})


@dataclass(frozen=True)
class Measurement:
    rho: float    # virtual centred camera, image-plane units
    theta: float  # [rad]
    v: float      # [m/s]
    w: float      # [rad/s]
    kappa: float = 0.0  # image-plane curvature at the nearest point (kappa_ground / gamma)

    def __post_init__(self) -> None:
        require_finite(rho=self.rho, theta=self.theta, v=self.v, w=self.w, kappa=self.kappa)


@dataclass(frozen=True)
class Reference:
    v_d: float          # desired forward speed [m/s]
    v_d_dot: float = 0.0  # its derivative [m/s^2]

    def __post_init__(self) -> None:
        require_finite(v_d=self.v_d, v_d_dot=self.v_d_dot)

    @property
    def travel_sign(self) -> int:
        return -1 if self.v_d < 0.0 else 1


@dataclass(frozen=True)
class Estimates:
    """
    Estimated parameters: gamma and q1 = p1, q2 = p1 gamma, q3 = p1 / p2, q4 = p2.

    (The paper's q2 = p1 / gamma does not match its own regressor f2, which multiplies
    rho_dot = gamma v sin theta.) All are physically positive.
    """

    gamma: float
    q1: float
    q2: float
    q3: float
    q4: float

    def __post_init__(self) -> None:
        require_positive(**self.as_dict())

    @classmethod
    def from_model(cls, robot: RobotParams, gamma: float) -> "Estimates":
        return cls(gamma, robot.p1, robot.p1 * gamma, robot.p1 / robot.p2, robot.p2)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        return (self.gamma, self.q1, self.q2, self.q3, self.q4)


@dataclass(frozen=True)
class PathError:
    e: float       # theta - delta [rad]
    delta: float   # approach angle [rad]
    d1: float      # d delta / d rho
    d2: float      # d^2 delta / d rho^2


def path_error(meas: Measurement, ref: Reference, approach: ApproachAngle) -> PathError:
    delta, d1, d2 = approach.evaluate(meas.rho, ref.travel_sign)
    return PathError(meas.theta - delta, delta, d1, d2)


def kinematic_turn_rate(err: PathError, meas: Measurement, gamma: float, k_theta: float) -> float:
    """
    Turn rate w = K_theta (theta - delta) - delta' gamma v sin(theta).

    Eq. 8 with delta_dot = delta' rho_dot expanded (eq. 11's form, gamma estimated there).
    """
    delta_dot, _ = feature_rates(meas.theta, meas.v, meas.w, err.d1 * gamma)
    w = k_theta * err.e - delta_dot
    if meas.kappa != 0.0:  # curvature feed-forward: the path's own turn rate
        w += path_turn_rate(meas.rho, meas.theta, meas.v, gamma, meas.kappa)
    return w


# --- Theorem 1 (eq. 8) and eq. 11 -------------------------------------------------------

@dataclass(frozen=True)
class KinematicResult:
    w: float            # commanded turn rate [rad/s]
    gamma_dot: float    # adaptation rate of gamma (0 for Theorem 1)
    error: PathError


def kinematic_law(meas: Measurement, ref: Reference, gamma: float,
                  gains: Gains) -> KinematicResult:
    """Theorem 1: w = K_theta (theta - delta) - delta_dot, gamma known."""
    require_positive(gamma=gamma)
    err = path_error(meas, ref, gains.approach)
    return KinematicResult(kinematic_turn_rate(err, meas, gamma, gains.k_theta), 0.0, err)


def gamma_update_rate(err: PathError, meas: Measurement, lambda_gamma: float) -> float:
    """
    gamma_hat_dot = -lambda_gamma (theta - delta) delta' sin(theta) v (eq. 11 and 14).

    On a curve delta' sin(theta) becomes delta' sin(theta) - c (docs/curved_paths.md).
    """
    if meas.kappa == 0.0:
        return -lambda_gamma * err.e * err.d1 * math.sin(meas.theta) * meas.v
    c = curvature_ratio(meas.rho, meas.theta, meas.kappa)
    return -lambda_gamma * err.e * (err.d1 * math.sin(meas.theta) - c) * meas.v


def yaw_update_rate(err: PathError, meas: Measurement, lambda_beta: float) -> float:
    """
    beta_hat_dot = -lambda_beta (theta - delta) delta' v cos(theta).

    The estimate of the camera's yaw error (docs/camera_mount.md, section 6): with the
    features turned by beta_hat, e_dot = -K_theta e + gamma delta' v cos(theta) beta~ +
    beta_hat_dot (beta~ = beta_hat - beta, to first order), and with
    V = e^2 / 2 + gamma beta~^2 / (2 lambda_beta) (gamma > 0 unknown, as p1 in V4)
    V_dot = -(K_theta + lambda_beta delta' v cos(theta)) e^2 <= 0 while
    lambda_beta theta_a k_delta |v| < K_theta. No gamma estimate is needed.
    """
    return -lambda_beta * err.e * err.d1 * meas.v * math.cos(meas.theta)


def adaptive_kinematic_law(meas: Measurement, ref: Reference, gamma_hat: float,
                           gains: Gains) -> KinematicResult:
    """Eq. 11: Theorem 1 with gamma replaced by an estimate adapted on-line."""
    require_positive(gamma_hat=gamma_hat)
    err = path_error(meas, ref, gains.approach)
    return KinematicResult(kinematic_turn_rate(err, meas, gamma_hat, gains.k_theta),
                           gamma_update_rate(err, meas, gains.lambda_gamma), err)


# --- Theorem 2 (eq. 10) ------------------------------------------------------------------

@dataclass(frozen=True)
class DynamicResult:
    force: float    # F [N]
    moment: float   # Gamma [N m]
    w_r: float      # desired turn rate [rad/s]
    z2: float       # w - w_r
    z3: float       # v - v_d
    error: PathError


def dynamic_law(meas: Measurement, ref: Reference, robot: RobotParams, gamma: float,
                gains: Gains) -> DynamicResult:
    """
    Theorem 2: backstepping on Theorem 1 with known, or nominal, m, I, gamma.

        Gamma = I [-delta_ddot + (K_theta + K_w)(theta_dot - delta_dot)
                   + (1 + K_theta K_w)(theta - delta)]
        F     = m (v_d_dot - K_v (v - v_d))

    theta_dot = -w is measured through odometry; rho_dot = gamma v sin(theta);
    delta_ddot = delta'' rho_dot^2 + delta' rho_ddot uses v_dot = F / m. (w_r is eq. 8's,
    with delta' applied to rho_dot after the product, not folded into gamma as in
    :func:`kinematic_turn_rate`: the two roundings of the same value are pinned by the
    experiment's regression metrics.) The paper's F = m v_d_dot - K_v (v - v_d) scales K_v
    by 1/m; we use section 3.3's u_com form so that one K_v means the same in every mode.
    """
    require_positive(gamma=gamma)
    err = path_error(meas, ref, gains.approach)
    z3 = meas.v - ref.v_d
    v_dot = ref.v_d_dot - gains.k_v * z3
    rho_dot, theta_dot = feature_rates(meas.theta, meas.v, meas.w, gamma, rho=meas.rho,
                                       kappa=meas.kappa)
    delta_dot = err.d1 * rho_dot
    delta_ddot = err.d2 * rho_dot ** 2 + rho_acceleration(meas.theta, meas.v, v_dot, theta_dot,
                                                          err.d1 * gamma)
    e_dot = theta_dot - delta_dot
    w_dot = (-delta_ddot + (gains.k_theta + gains.k_w) * e_dot
             + (1.0 + gains.k_theta * gains.k_w) * err.e)
    w_r = gains.k_theta * err.e - delta_dot
    if meas.kappa != 0.0:
        # feed-forward F = gamma v c in w_r, and its time derivative in w_dot (kappa constant)
        c = curvature_ratio(meas.rho, meas.theta, meas.kappa)
        c_rho, c_theta = curvature_ratio_partials(meas.rho, meas.theta, meas.kappa)
        w_r += gamma * meas.v * c
        w_dot += gamma * (v_dot * c + meas.v * (c_theta * theta_dot + c_rho * rho_dot))
    return DynamicResult(robot.mass * v_dot, robot.inertia * w_dot, w_r, meas.w - w_r, z3, err)


# --- Adaptive dynamic law (eq. 12-14) ----------------------------------------------------

@dataclass(frozen=True)
class AdaptiveResult:
    u_com: float                 # tau_L + tau_R [N m]
    u_dif: float                 # tau_R - tau_L [N m]
    rates: tuple[float, float, float, float, float]  # d/dt (gamma, q1, q2, q3, q4)
    w_r: float
    z2: float
    z3: float
    error: PathError


def adaptive_dynamic_law(meas: Measurement, ref: Reference, est: Estimates,
                         gains: Gains) -> AdaptiveResult:
    """
    Eq. 14 with the regressor derived from w_r of eq. 14 (docs/conventions.md).

        w_r  = K_theta e - delta' sin(theta) v gamma_hat
        f4   = v_d_dot - K_v z3,                      u_com = q4 f4
        f1   = -K_theta w + delta' w cos(theta) v gamma_hat - delta' sin(theta) v gamma_hat_dot
               - K_w z2 + e
        f2   = -K_theta delta' sin(theta) v - delta'' (sin(theta) v)^2 gamma_hat
        f3   = -delta' sin(theta) gamma_hat u_com,    u_dif = q1 f1 + q2 f2 + q3 f3
        q_i_dot = -lambda_i z2 f_i (i = 1..3),  q4_dot = -lambda_4 z3 f4

    The ``+ e`` in f1 is Theorem 2's backstepping cross term, which section 3.3 drops;
    without it V4 is not non-increasing. The regressor is rho_dot's expansion with gamma
    factored out (the linear parametrisation), so it spells sin(theta) v out. On a curve
    (kappa != 0) :func:`_curved_adaptive_dynamic_law` has the general regressor.
    """
    if meas.kappa != 0.0:
        return _curved_adaptive_dynamic_law(meas, ref, est, gains)
    err = path_error(meas, ref, gains.approach)
    s, c = math.sin(meas.theta), math.cos(meas.theta)
    gamma_dot = gamma_update_rate(err, meas, gains.lambda_gamma)
    w_r = kinematic_turn_rate(err, meas, est.gamma, gains.k_theta)
    z2 = meas.w - w_r
    z3 = meas.v - ref.v_d
    f4 = ref.v_d_dot - gains.k_v * z3
    u_com = est.q4 * f4
    f1 = (-gains.k_theta * meas.w + err.d1 * meas.w * c * meas.v * est.gamma
          - err.d1 * s * meas.v * gamma_dot - gains.k_w * z2 + err.e)
    f2 = -gains.k_theta * err.d1 * s * meas.v - err.d2 * (s * meas.v) ** 2 * est.gamma
    f3 = -err.d1 * s * est.gamma * u_com
    u_dif = est.q1 * f1 + est.q2 * f2 + est.q3 * f3
    l1, l2, l3, l4 = gains.lambda_q
    rates = (gamma_dot, -l1 * z2 * f1, -l2 * z2 * f2, -l3 * z2 * f3, -l4 * z3 * f4)
    return AdaptiveResult(u_com, u_dif, rates, w_r, z2, z3, err)


def _curved_adaptive_dynamic_law(meas: Measurement, ref: Reference, est: Estimates,
                                 gains: Gains) -> AdaptiveResult:
    """
    Eq. 14 on a path of constant image-plane curvature kappa (docs/curved_paths.md).

    With a = c - delta' sin(theta), c = kappa cos(theta) / (1 + kappa rho), the error obeys
    e_dot = -w + gamma v a, and

        w_r  = K_theta e + gamma_hat v a,      gamma_hat_dot = lambda_gamma e v a
        a_th = dc/dtheta - delta' cos(theta),  a_rho = dc/drho - delta'' sin(theta)
        f1   = -K_theta w + gamma_hat_dot v a - gamma_hat v a_th w - K_w z2 + e
        f2   = K_theta v a + gamma_hat v^2 (a_th c + a_rho sin(theta))
        f3   = gamma_hat a u_com

    which is the straight-line regressor when kappa = 0 (c = 0).
    """
    err = path_error(meas, ref, gains.approach)
    s, co = math.sin(meas.theta), math.cos(meas.theta)
    v, w, g = meas.v, meas.w, est.gamma
    c = curvature_ratio(meas.rho, meas.theta, meas.kappa)
    c_rho, c_theta = curvature_ratio_partials(meas.rho, meas.theta, meas.kappa)
    a = c - err.d1 * s
    a_th = c_theta - err.d1 * co
    a_rho = c_rho - err.d2 * s
    gamma_dot = gamma_update_rate(err, meas, gains.lambda_gamma)
    w_r = kinematic_turn_rate(err, meas, g, gains.k_theta)
    z2 = w - w_r
    z3 = v - ref.v_d
    f4 = ref.v_d_dot - gains.k_v * z3
    u_com = est.q4 * f4
    f1 = -gains.k_theta * w + gamma_dot * v * a - g * v * a_th * w - gains.k_w * z2 + err.e
    f2 = gains.k_theta * v * a + g * v * v * (a_th * c + a_rho * s)
    f3 = g * a * u_com
    u_dif = est.q1 * f1 + est.q2 * f2 + est.q3 * f3
    l1, l2, l3, l4 = gains.lambda_q
    rates = (gamma_dot, -l1 * z2 * f1, -l2 * z2 * f2, -l3 * z2 * f3, -l4 * z3 * f4)
    return AdaptiveResult(u_com, u_dif, rates, w_r, z2, z3, err)


# --- velocity loops: the kinematic modes' torque loop, the controlled stop -----------------

def velocity_tracking_commands(v: float, w: float, v_cmd: float, w_cmd: float,
                               v_cmd_dot: float, robot: RobotParams,
                               gains: Gains) -> tuple[float, float]:
    """
    Commands (u_com, u_dif) of a first-order velocity loop for the kinematic modes.

    v_dot = v_cmd_dot - K_v (v - v_cmd), w_dot = -K_w (w - w_cmd). Not from the paper: a
    torque-driven base needs some such loop to follow a kinematic command.
    """
    return commands_from_accelerations(v_cmd_dot - gains.k_v * (v - v_cmd),
                                       -gains.k_w * (w - w_cmd), robot)


def search_turn_rate(elapsed: float, last_rho: float | None, rate: float,
                     duration: float) -> float:
    """
    Turn-rate reference [rad/s] of the stop's search ``elapsed`` [s] after the stop began.

    ``rate`` towards the side where the line was last seen (``last_rho`` > 0: the line lies
    to the left, w > 0) for ``duration``, then 0; 0 without a rate or a last valid frame.
    """
    if rate > 0.0 and last_rho is not None and elapsed < duration:
        return math.copysign(rate, last_rho)
    return 0.0


def braking_law(v: float, w: float, ramp: Reference, w_r: float, est: Estimates,
                robot: RobotParams, gain: float) -> tuple[float, float]:
    """
    Commands (u_com, u_dif) of the controlled stop: track (ramp.v_d, w_r) to rest.

    The velocity loop of :func:`velocity_tracking_commands` with K_v = K_w = ``gain`` and
    the ramp's v_d_dot as feed-forward, on the best model at hand: p1 = q1, p2 = q4 of the
    estimates with the known geometry of ``robot``. Not from the paper.
    """
    model = RobotParams.from_p(est.q1, est.q4, robot.half_track, robot.wheel_radius)
    return velocity_tracking_commands(v, w, ramp.v_d, w_r, ramp.v_d_dot, model,
                                      Gains(k_w=gain, k_v=gain))


# --- Lyapunov functions ------------------------------------------------------------------

def lyapunov_v1(e: float) -> float:
    """V1 = (theta - delta)^2 / 2 (eq. 9)."""
    return 0.5 * e * e


def lyapunov_v2(e: float, gamma_hat: float, gamma_true: float, lambda_gamma: float) -> float:
    """V2 = V1 + (gamma_hat - gamma)^2 / (2 lambda_gamma)."""
    return lyapunov_v1(e) + (gamma_hat - gamma_true) ** 2 / (2.0 * lambda_gamma)


def lyapunov_tracking(e: float, z2: float, z3: float) -> float:
    """
    Theorem 2's function V = (e^2 + z2^2 + z3^2) / 2.

    Also the part of V3 and V4 the controller can evaluate without the true parameters.
    """
    return 0.5 * (e * e + z2 * z2 + z3 * z3)


def lyapunov_v4(e: float, z2: float, z3: float, est: Estimates, true: Estimates,
                robot_true: RobotParams, gains: Gains) -> float:
    """
    V4 = V3 + sum_i dq_i^2 / (2 p1 lambda_i) + dq4^2 / (2 p2 lambda_4).

    With V3 = (z2^2 + z3^2) / 2 + V2 (eq. 12 with the missing square restored).
    """
    v = lyapunov_tracking(e, z2, z3) + (est.gamma - true.gamma) ** 2 / (2.0 * gains.lambda_gamma)
    dq = [a - b for a, b in zip(est.as_tuple()[1:], true.as_tuple()[1:])]
    l1, l2, l3, l4 = gains.lambda_q
    v += (dq[0] ** 2 / l1 + dq[1] ** 2 / l2 + dq[2] ** 2 / l3) / (2.0 * robot_true.p1)
    v += dq[3] ** 2 / (2.0 * robot_true.p2 * l4)
    return v
