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
The simulated world of a run (sim_node.simulation), without DDS.

What is due when, the torque hold and its timeout, the end of the run.
"""
from __future__ import annotations

import numpy as np
import pytest

from sim_node.config import PARAMETERS
from sim_node.physics import DiffDrivePhysics
from sim_node.simulation import Simulation
from visionpf_ros.core.geometry.camera import line_features

MS = 1_000_000
SMALL = {"image_width": 64, "image_height": 48, "fx": 16.0, "fy": 16.0, "cx": 31.5, "cy": 23.5}


def simulation(**values) -> Simulation:
    return Simulation(PARAMETERS.build({**SMALL, **values}))


def test_sensors_are_due_on_their_periods_with_the_true_state() -> None:
    sim = simulation()
    due = []
    for _ in range(21):
        s = sim.sensors()
        due.append((s.t_ns, s.odometry is not None, s.image is not None))
        if s.image is not None:
            assert s.image.shape == (48, 64)
            assert s.features == line_features(*s.pose, sim.config.line, sim.config.mount)
        sim.step()
    assert [t for t, odom, _ in due if odom] == [k * 20 * MS for k in range(11)]
    assert [t for t, _, image in due if image] == [0, 100 * MS, 200 * MS]


def test_torques_are_held_then_zeroed_after_the_timeout() -> None:
    sim = simulation(torque_timeout=0.05)
    applied = []
    original = sim.physics.set_torques
    sim.physics.set_torques = lambda *tau: applied.append(original(*tau))
    sim.step()  # no command yet: zero torque
    assert sim.command([1.0, 2.0])
    assert not sim.command([3.0]) and not sim.command([float("nan"), 1.0])
    assert not sim.command([float("inf"), 1.0])
    stale = [sim.step() for _ in range(7)]  # command at 10 ms: held on [10, 60] ms
    assert applied == [(0.0, 0.0)] + [(1.0, 2.0)] * 6 + [(0.0, 0.0)]
    assert stale == [False] * 6 + [True]  # True once, when it goes stale
    assert sim.command([50.0, -50.0]) and not sim.step()
    assert applied[-1] == (20.0, -20.0)  # saturated at torque_limit


def test_the_physics_run_is_the_offline_one() -> None:
    sim = simulation()
    offline = DiffDrivePhysics(sim.config.physics, 0.0, -2.0, 0.0)
    for k in range(50):
        tau = [1.0 + 0.01 * k, 1.2]
        sim.command(tau)
        sim.step()
        offline.set_torques(*tau)
        offline.step(10)
    np.testing.assert_array_equal(sim.physics.state, offline.state)
    assert sim.t_ns == 500 * MS


def test_the_run_ends_once_at_its_duration_and_the_live_values_apply() -> None:
    sim = simulation(duration=0.03)
    ends = []
    for _ in range(5):
        ends.append(sim.reached_end())
        if not sim.finished:
            sim.step()
    assert ends == [False, False, False, True, False] and sim.finished and sim.t_ns == 30 * MS
    sim.reconfigure(PARAMETERS.build({**SMALL, "torque_limit": 2.0,
                                      "odom_wheel_speed_noise": 0.1}))
    assert sim.physics.set_torques(5.0, 0.0) == (2.0, 0.0)
    assert sim.odometry.wheel_speed_noise == 0.1
    with pytest.raises(ValueError, match="fixed per run"):
        sim.reconfigure(PARAMETERS.build({**SMALL, "mass": 5.0}))


def test_forever_without_a_duration() -> None:
    sim = simulation()
    for _ in range(3):
        assert not sim.reached_end()
        sim.step()
    assert not sim.finished
