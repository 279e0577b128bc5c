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
Issue 30: the real controller node stops AT the tape's end, fed by /tape_end.

The node closed around the reference plant over real messages (lockstep, the test owns
/clock) on an open straight tape; a test publisher stands in for the detector's
sensor_msgs/Range (the detector's own publisher is another helper's): range = arc length
from the robot's centre to the tape's end while it is within the visible length, +inf
beyond, max_range = the visible length.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from sensor_msgs.msg import Range

from _controller_helpers import PlantLoop, time_msg, wait_for
from visionpf_ros import topics

pytestmark = pytest.mark.slow  # a closed loop over real messages

END = 1.5      # [m] along the tape (y = x, from the origin)
VISIBLE = 1.5  # [m]


class TapeEndLoop(PlantLoop):
    """The plant loop, plus the tape's end with every image."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.end_pub = self.driver.create_publisher(Range, topics.TAPE_END, 10)
        self.sent = 0
        self.end_hidden = False  # the detector no longer sees the end (range inf)

    def along(self) -> float:
        return (self.state[0] + self.state[1]) / math.sqrt(2.0)

    def step(self, out=None) -> None:
        if self.k % self.image_period == 0:
            ahead = END - self.along()
            msg = Range(radiation_type=Range.INFRARED, min_range=0.0, max_range=VISIBLE)
            msg.header.stamp = time_msg(self.k * 10_000_000)
            msg.header.frame_id = "base_link"
            seen = ahead <= VISIBLE and not self.end_hidden
            msg.range = max(ahead, 0.0) if seen else math.inf
            self.end_pub.publish(msg)
            self.sent += 1
        super().step(out)


@pytest.fixture
def rig(ros_module_context):
    from _controller_helpers import Driver, connect, sim_params
    from conftest import make_executor
    from visionpf_ros.nodes.controller import ControllerNode

    executor = make_executor(ros_module_context)
    driver = Driver(ros_module_context, name="tape_end_driver")
    executor.add_node(driver)
    node = ControllerNode(context=ros_module_context, autostart=True,
                          parameter_overrides=sim_params(
                              v_d=0.5, regulate_tape_end=True, mass=5.0, inertia=0.5,
                              gamma=0.5))
    executor.add_node(node)
    try:
        connect(executor, driver, node)
        yield executor, driver, node
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        driver.destroy_node()


def test_the_node_stops_at_the_tape_end(rig) -> None:
    executor, driver, node = rig
    loop = TapeEndLoop(executor, driver, node, start=(0.0, 0.0, math.pi / 4))
    assert wait_for(executor, lambda: loop.end_pub.get_subscription_count() >= 1, 5.0)
    run = loop.run(9.0)
    along = loop.along()
    v_d = np.array([s["v_d"] for s in run.states])
    print(f"\nstopped {100 * (along - END):+.1f} cm from the tape's end, v {loop.state[3]:.4f}")
    assert abs(along - END) < 0.05
    assert abs(loop.state[3]) < 0.005  # at rest: the stop latched, no creep
    assert v_d.max() == pytest.approx(0.5) and v_d[-1] == 0.0  # down to the end
    assert all(s["active"] == 1.0 and s["braking"] == 0.0 for s in run.states)  # the law
    # the end leaves the view (range inf), the line still seen: the robot stays
    loop.end_hidden = True
    run = loop.run(3.0)
    assert abs(loop.along() - along) < 0.01, (along, loop.along())
    assert all(s["v_d"] == 0.0 for s in run.states)
    # re-activated (the operator's new start): it sets off along the line again
    from rclpy.lifecycle import TransitionCallbackReturn
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    loop.run(3.0)
    assert loop.along() > along + 0.1, (along, loop.along())
