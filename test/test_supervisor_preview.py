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

"""The bend preview of a tape path, computed when read: the same as computed on arrival."""
import math

import numpy as np

from visionpf_ros.core.control.speed_regulation import bend_preview
from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor


def bend_path(start: float = 0.2, radius: float = 0.3) -> np.ndarray:
    """Return (x, y, yaw) poses: straight for ``start`` m, then an arc of ``radius``."""
    s = np.linspace(0.0, start + 0.6, 50)
    arc = np.maximum(s - start, 0.0)
    yaw = arc / radius
    x = np.where(s < start, s, start + radius * np.sin(yaw))
    y = np.where(s < start, 0.0, radius * (1.0 - np.cos(yaw)))
    return np.column_stack((x, y, yaw))


def supervisor(regulate: bool) -> ControllerSupervisor:
    return ControllerSupervisor(PARAMETERS.build({"v_d": 0.8, "regulate_curvature": regulate,
                                                  "feature_input": "curve"}))


def test_the_preview_read_later_is_the_one_computed_on_arrival():
    path = bend_path()
    eager, lazy = supervisor(True), supervisor(False)
    for sup in (eager, lazy):
        assert sup.on_tape_path(1.0, path, 1.0) is None
    assert eager.preview == lazy.preview == (1.0, *bend_preview(path, eager.config.regulation))
    # the caller's array may change afterwards: the preview is of what came
    path = bend_path()
    assert lazy.on_tape_path(2.0, path, 2.0) is None
    path[:, 2] = 0.0
    assert lazy.preview == (2.0, *bend_preview(bend_path(), eager.config.regulation))
    # a straight: no bend (kappa 0)
    straight = np.column_stack((np.linspace(0, 1, 20), np.zeros(20), np.zeros(20)))
    assert lazy.on_tape_path(3.0, straight, 3.0) is None
    assert lazy.preview == (3.0, 0.0, math.inf)


def test_a_path_is_refused_for_the_same_reasons_either_way():
    for regulate in (True, False):
        sup = supervisor(regulate)
        assert "stamp" in sup.on_tape_path(math.nan, bend_path(), 0.0)
        assert sup.on_tape_path(1.0, bend_path(), 1.0) is None
        assert "older" in sup.on_tape_path(0.5, bend_path(), 1.0)
        assert "ignored" in sup.on_tape_path(2.0, np.ones(7), 2.0)  # not (N, 3)
        assert sup.preview[0] == 1.0
        # a preview of the features (a newer stamp) replaces the path's
        assert sup.on_features(3.0, 0.0, 0.0, 1.0, 3.0, 0.0, preview=(2.0, 0.4)) is None
        assert sup.preview == (3.0, 2.0, 0.4)
        assert "older" in sup.on_tape_path(2.5, bend_path(), 3.0)


def test_switching_the_regulation_on_slows_for_a_path_that_came_while_off():
    """The path of k = 40 limits the speed from the switch at k = 45, before the next path."""
    path = bend_path()
    sup, on = supervisor(False), supervisor(True)
    speeds = [0.8]
    for k in range(50):
        now = round(k * 0.01, 10)
        if k % 2 == 0:
            sup.on_odometry(now, speeds[-1], 0.0, now)
        if k % 10 == 0:
            assert sup.on_tape_path(now, path, now) is None
            assert sup.on_features(now, 0.0, 0.0, 1.0, now, 0.0) is None
        if k == 45:
            sup.reconfigure(on.config)
        speeds.append(sup.step(now).state["v_d"])
    assert speeds[1:46] == [0.8] * 45  # off: the constant v_d
    assert speeds[-1] < speeds[46] < 0.8  # on: slowing for the bend of k = 40
