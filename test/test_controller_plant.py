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
The controller node closed around a test-only plant over real messages.

The plant is the core's ReferencePlant: convergence from the paper's set-up, and latency
compensation checked against the ground-truth features.
"""
from __future__ import annotations

import numpy as np
import pytest

from _controller_helpers import Driver, PlantLoop, connect, sim_params
from conftest import make_executor
from visionpf_ros.core.geometry.camera import CameraMount
from visionpf_ros.nodes.controller import ControllerNode

pytestmark = pytest.mark.slow  # closed loops around the reference plant, over real messages

OFF_50 = dict(mass=5.0, inertia=0.5, gamma=0.5)  # every estimate 50 % off the truth
EXACT = dict(mass=10.0, inertia=1.0, gamma=1.0)


@pytest.fixture
def loop_rig(ros_module_context):
    executor = make_executor(ros_module_context)
    driver = Driver(ros_module_context, name="plant_driver")
    executor.add_node(driver)
    made = []

    def make(mount: CameraMount = CameraMount(), latency_ticks: int = 0, noise: float = 0.0,
             **overrides) -> PlantLoop:
        params = sim_params(camera_d=mount.d, camera_phi=mount.phi, camera_beta=mount.beta,
                            **overrides)
        node = ControllerNode(context=ros_module_context, autostart=True,
                              parameter_overrides=params)
        executor.add_node(node)
        connect(executor, driver, node)
        made.append(node)
        return PlantLoop(executor, driver, node, mount=mount, latency_ticks=latency_ticks,
                         noise=noise)

    try:
        yield make
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in made + [driver]:
            node.destroy_node()


def settled_time(t, rho, theta, tol: float = 0.05) -> float:
    """First time after which |rho| and |theta| stay below tol (inf if never)."""
    bad = np.flatnonzero((np.abs(rho) >= tol) | (np.abs(theta) >= tol))
    if bad.size == 0:
        return t[0]
    return t[bad[-1] + 1] if bad[-1] + 1 < len(t) else np.inf


@pytest.mark.parametrize("mode, model", [("adaptive", OFF_50), ("dynamic", OFF_50),
                                         ("kinematic_adaptive", EXACT)])
def test_converges_from_the_paper_start(loop_rig, mode, model) -> None:
    """
    Dynamic laws converge with every estimate 50 % off.

    The kinematic laws (with their velocity loop) are slower with a wrong model and get the
    exact one here.
    """
    loop = loop_rig(mode=mode, noise=0.005, **model)
    run = loop.run(20.0)
    t, rho, theta = np.array(run.t), np.array(run.true_rho), np.array(run.true_theta)
    assert settled_time(t, rho, theta) < 15.0
    tau = np.array(run.torques)
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) <= 20.0
    if mode == "adaptive":  # the estimates moved (towards the truth for q4 = m r = 2.5)
        s = run.states[-1]
        assert s["q4"] > 1.25 * 1.5 and s["gamma"] > 0.5


def test_latency_compensation_matches_ground_truth(loop_rig) -> None:
    """
    Frames arrive 50 ms late (stamped at capture).

    The features the law uses at t must be the true features at t, not those of the late
    frame.
    """
    loop = loop_rig(mode="dynamic", latency_ticks=5, **EXACT)
    run = loop.run(6.0)
    t = np.array(run.t)
    used = np.array([(s["rho"], s["theta"]) for s in run.states])
    truth = np.column_stack((run.centred_rho, run.centred_theta))
    age = np.array([s["frame_age"] for s in run.states])
    active = np.array([s["active"] for s in run.states]) == 1.0
    assert active[t > 0.1].all()
    err = np.abs(used - truth)[active]
    assert age[active].min() >= 0.05 - 1e-9  # the frame in use is always >= 50 ms old
    assert err.max() < 5e-3, err.max()
    # without the replay, using the late frame's features as they are would be far worse
    stale_err = np.abs(np.diff(truth[:, 0]) / 0.01 * 0.05).max()
    assert err[:, 0].max() < 0.1 * stale_err


def test_offset_camera_uses_the_virtual_centred_features(loop_rig) -> None:
    mount = CameraMount(d=0.3, phi=0.0, beta=0.0)
    loop = loop_rig(mount=mount, mode="dynamic", **EXACT)
    run = loop.run(12.0)
    used = np.array([(s["rho"], s["theta"]) for s in run.states])
    truth = np.column_stack((run.centred_rho, run.centred_theta))
    active = np.array([s["active"] for s in run.states]) == 1.0
    assert np.abs(used - truth)[active].max() < 5e-3
    t = np.array(run.t)
    assert settled_time(t, truth[:, 0], truth[:, 1]) < 12.0
