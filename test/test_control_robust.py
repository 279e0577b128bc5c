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
Issue 30, points 2 and 3: robust adaptation and a stop that keeps its deceleration.

The robust modification's zero case is the paper's law bit for bit; under a persistent
disturbance (a constant unmodelled torque) the paper's estimates drift to the projection
bounds while the sigma-modification's stay inside; the controlled stop after the paper
law's convergence (estimates several times too large) brakes within 10 % of stop_decel.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from visionpf_ros.core.control.controller import ControllerConfig, PathFollowingController
from visionpf_ros.core.control.laws import Reference, adaptive_dynamic_law, Measurement
from visionpf_ros.core.control.plant import ReferencePlant
from visionpf_ros.core.control.robot import RobotParams
from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor

RNG = np.random.default_rng(30)
OFF_50 = {"mass": 5.0, "inertia": 0.5, "gamma": 0.5}


def test_no_modification_is_the_paper_law_bit_for_bit() -> None:
    cfg = ControllerConfig(adaptation_modification="none", adaptation_dead_zone=0.0)
    ctl = PathFollowingController(cfg)
    for _ in range(200):
        rho, theta, v, w = RNG.uniform([-1, -1, -1, -1], [1, 1, 1, 1])
        ref = Reference(RNG.uniform(-1, 1), RNG.uniform(-1, 1))
        before = ctl.estimates
        out = ctl.step(rho, theta, v, w, ref, 0.01)
        law = adaptive_dynamic_law(Measurement(rho, theta, v, w), ref, before, cfg.gains)
        assert (out.state["u_com"], out.state["u_dif"]) == (law.u_com, law.u_dif)
        if out.adapted:
            want = [min(max(x + 0.01 * r, lo), hi) for x, r, (lo, hi)
                    in zip(before.as_tuple(), law.rates, ctl._bounds)]
            assert list(ctl.estimates.as_tuple()) == want


def test_sigma_leaks_back_to_the_nominal_values_without_excitation() -> None:
    """At rest on the line the law's rates vanish: sigma pulls every estimate to nominal."""
    cfg = ControllerConfig(adaptation_modification="sigma", adaptation_sigma=1.0)
    ctl = PathFollowingController(cfg)
    ctl.step(0.5, 0.3, 0.5, 0.2, Reference(0.5), 0.01)  # excite once: estimates move
    moved = np.array(ctl.estimates.as_tuple())
    nominal = np.array(cfg.initial_estimates.as_tuple())
    assert np.any(moved != nominal)
    for _ in range(500):  # 5 s, tiny errors keep the law's rates non-zero but negligible
        ctl.step(1e-9, 0.0, 0.5, 0.0, Reference(0.5), 0.01)
    after = np.array(ctl.estimates.as_tuple())
    assert np.all(np.abs(after - nominal) <= 0.02 * np.abs(moved - nominal) + 1e-9)


def test_the_dead_zone_stops_adaptation_for_small_errors() -> None:
    cfg = ControllerConfig(adaptation_modification="none", adaptation_dead_zone=0.1)
    ctl = PathFollowingController(cfg)
    out = ctl.step(0.01, 0.01, 0.5, 0.0, Reference(0.5), 0.01)
    assert not out.adapted and ctl.estimates == cfg.initial_estimates
    out = ctl.step(0.5, 0.3, 0.2, 0.2, Reference(0.5), 0.01)
    assert out.adapted


def disturbed_run(values: dict, seconds: float, bias: float) -> PathFollowingController:
    """
    Adaptive law on the x axis with a constant unmodelled turning torque ``bias`` [N m].

    A persistent disturbance (a dragging wheel): the paper's law has nothing to absorb it
    with but its estimates.
    """
    sup = ControllerSupervisor(PARAMETERS.build({**OFF_50, **values}))
    plant = ReferencePlant(RobotParams())
    state = np.array([0.0, 0.3, 0.0, 0.0, 0.0])
    for k in range(int(round(seconds / 0.01))):
        now = k * 0.01
        if k % 2 == 0:
            sup.on_odometry(now, state[3], state[4], now)
        if k % 10 == 0:
            sup.on_features(now, -state[1], -state[2], 1.0, now)
        r = sup.step(now)
        tau_l, tau_r = r.torques
        state = plant.step(state, tau_l - bias / 2, tau_r + bias / 2, 0.01)
    return sup.controller


def at_a_bound(ctl: PathFollowingController) -> bool:
    return any(x <= lo * 1.001 or x >= hi * 0.999
               for x, (lo, hi) in zip(ctl.estimates.as_tuple(), ctl._bounds))


def test_sigma_keeps_the_estimates_bounded_under_a_persistent_disturbance() -> None:
    paper = disturbed_run({"adaptation_modification": "none"}, 60.0, bias=0.3)
    robust = disturbed_run({"adaptation_modification": "sigma"}, 60.0, bias=0.3)
    assert at_a_bound(paper), paper.estimates
    assert not at_a_bound(robust), robust.estimates
    nominal = np.array(robust.config.initial_estimates.as_tuple())
    ratio = np.array(robust.estimates.as_tuple()) / nominal
    assert np.all((ratio > 0.2) & (ratio < 5.0)), ratio


def converged_then_stopped(v0: float, stop_at: float = 30.0):
    """Run the paper law on a straight tape for ``stop_at`` s, then stop the features."""
    sup = ControllerSupervisor(PARAMETERS.build({
        **OFF_50, "v_d": v0, "adaptation_modification": "none"}))
    plant = ReferencePlant(RobotParams())
    state = np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    samples, start, q4 = [], None, None
    for k in range(int(round((stop_at + v0 + 3.0) / 0.01))):
        now = k * 0.01
        if k % 2 == 0:
            sup.on_odometry(now, state[3], state[4], now)
            if start is not None:
                samples.append((now, state[0], state[3]))
        if k % 10 == 0 and now < stop_at:
            sup.on_features(now, -state[1], -state[2], 1.0, now)
        r = sup.step(now)
        if start is None and r.state["braking"] == 1.0:
            start, q4 = len(samples), sup.controller.estimates.q4
            samples.append((now, state[0], state[3]))
        state = plant.step(state, *r.torques, 0.01)
    return np.array(samples), q4


@pytest.mark.parametrize("v0", [0.5, 2.0])
def test_the_stop_keeps_its_deceleration_with_wrong_estimates(v0) -> None:
    s, q4 = converged_then_stopped(v0)
    decel = -np.diff(s[:, 2]) / np.diff(s[:, 0])
    rest = np.flatnonzero(np.abs(s[:, 2]) < 0.005)[0]
    distance = s[rest, 1] - s[0, 1]
    stop_decel = PARAMETERS.build({}).settings.stop_decel
    print(f"\nstop from {s[0, 2]:.2f} m/s with q4 = {q4:.2f} (true 2.5): peak decel "
          f"{decel.max():.3f} m/s^2, distance {distance:.3f} m")
    assert q4 > 1.1 * 2.5 or v0 < 1.0  # the adapted model is wrong (4x at 2 m/s)
    assert 0.9 * stop_decel <= decel.max() <= 1.1 * stop_decel
    assert distance == pytest.approx(s[0, 2] ** 2 / (2 * stop_decel), rel=0.15)
    assert math.isfinite(distance)
