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
The bend preview (issue 30): the tape in view as a base_link path, its sharpest bend, slowing.

bend_preview on synthetic paths (straight, an arc of radius R after a straight, noise);
tape_path of a found tape (the order of its points, the camera's offset and yaw, a forward
camera's reference point before the view); the facade's path of a drawn bend matching the
drawn centre line; the supervisor slowing before a bend it is shown, and not once the path
is stale.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from visionpf_ros.core.control.speed_regulation import (PREVIEW_MAX_TURN, PREVIEW_WINDOW,
                                                        RegulationSettings, allowed_speed,
                                                        bend_preview)
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.geometry.mount import CameraExtrinsics
from visionpf_ros.core.vision.centreline import CurveFeatures
from visionpf_ros.core.vision.detector import FloorMount, LineDetector
from visionpf_ros.core.vision.config import DetectorConfig
from visionpf_ros.core.vision.tape import TapeCurve
from visionpf_ros.core.vision.tape_path import (_gradient, _unwrap, detected_path, floor_frame,
                                                tape_path)

ON = RegulationSettings(regulate_curvature=True)
PAPER = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)


def straight_then_arc(lead: float, radius: float, turn: float = math.pi / 2,
                      step: float = 0.01, start=(0.0, 0.0)) -> np.ndarray:
    """Return poses (x, y, yaw) every ``step`` of a straight ``lead`` then a left arc."""
    s = np.arange(0.0, lead + radius * turn + 1e-9, step)
    a = np.clip((s - lead) / radius, 0.0, None)
    x = np.where(s <= lead, s, lead + radius * np.sin(a))
    y = np.where(s <= lead, 0.0, radius * (1.0 - np.cos(a)))
    return np.column_stack((x + start[0], y + start[1], a))


# ------------------------------------------------------------------------------ bend_preview
def test_a_straight_path_has_no_bend() -> None:
    s = np.linspace(0.0, 1.0, 30)
    assert bend_preview(np.column_stack((s, 0.3 * s, np.full_like(s, math.atan(0.3)))),
                        ON) is None
    assert bend_preview(np.zeros((0, 3)), ON) is None          # no line: no poses
    assert bend_preview(np.array([[0.0, 0.0, 0.0]]), ON) is None
    # a path shorter than the window cannot show a bend
    assert bend_preview(straight_then_arc(0.0, 0.3, 0.5)[:10], ON) is None


@pytest.mark.parametrize("lead, radius", [(0.3, 0.4), (0.6, 0.6), (0.0, 1.0), (0.5, 1.5)])
def test_an_arc_gives_its_curvature_where_it_begins(lead, radius) -> None:
    kappa, distance = bend_preview(straight_then_arc(lead, radius), ON)
    assert kappa == pytest.approx(1.0 / radius, rel=0.15)
    # where the bend begins, never later (the speed must be reached at the bend)
    assert lead - 0.5 * PREVIEW_WINDOW <= distance <= lead + 1e-9
    # the speed it allows is within 6 % of the exact one, sqrt(a/kappa + 2 a_dec lead)
    exact = math.sqrt(ON.max_lateral_accel * radius + 2.0 * ON.regulation_decel * lead)
    assert allowed_speed(5.0, ON, preview=(kappa, distance)) == pytest.approx(exact, rel=0.06)


def pieces(*parts: tuple[float, float], step: float = 0.01) -> np.ndarray:
    """Return poses every ``step`` along pieces of (length [m], curvature [1/m])."""
    kappa = np.concatenate([np.full(int(round(length / step)), k) for length, k in parts])
    yaw = np.concatenate(([0.0], np.cumsum(kappa * step)))
    mid = 0.5 * (yaw[1:] + yaw[:-1])
    x = np.concatenate(([0.0], np.cumsum(np.cos(mid) * step)))
    y = np.concatenate(([0.0], np.cumsum(np.sin(mid) * step)))
    return np.column_stack((x, y, yaw))


def speed_for(kappa: float, distance: float) -> float:
    """Return the exact speed a bend allows: sqrt(a_lat / kappa + 2 a_dec distance)."""
    return math.sqrt(ON.max_lateral_accel / kappa + 2.0 * ON.regulation_decel * distance)


def test_the_bend_that_limits_the_speed_most_is_chosen() -> None:
    # a gentle bend near (radius 2 m at 0.2 m), a tight one farther (radius 0.3 m at 0.8 m)
    path = pieces((0.2, 0.0), (0.6, 0.5), (0.5, 1.0 / 0.3))
    kappa, distance = bend_preview(path, ON)
    assert kappa > 2.0 and 0.8 - PREVIEW_WINDOW <= distance <= 0.8 + 1e-9
    exact = speed_for(1.0 / 0.3, 0.8)
    assert 0.94 * exact <= allowed_speed(5.0, ON, preview=(kappa, distance)) <= exact + 0.01
    # the same tight bend much farther: the gentle near one limits the speed more
    far = pieces((0.2, 0.0), (2.0, 0.5), (0.5, 1.0 / 0.3))
    kappa, distance = bend_preview(far, ON)
    assert kappa == pytest.approx(0.5, rel=0.15) and distance <= 0.2 + 1e-9


def test_noisy_poses_give_a_bounded_preview_near_the_truth() -> None:
    rng = np.random.default_rng(3)
    truth = straight_then_arc(0.4, 0.5, step=0.05)
    exact = math.sqrt(ON.max_lateral_accel * 0.5 + 2.0 * ON.regulation_decel * 0.4)
    for sigma in (0.01, 0.03):
        noisy = truth + np.column_stack((rng.normal(0, 0.003, (len(truth), 2)),
                                         rng.normal(0, sigma, len(truth))))
        kappa, distance = bend_preview(noisy, ON)
        assert kappa <= PREVIEW_MAX_TURN / PREVIEW_WINDOW
        # noise makes it conservative, never blind to the bend
        allowed = allowed_speed(5.0, ON, preview=(kappa, distance))
        assert 0.75 * exact <= allowed <= 1.05 * exact, (sigma, kappa, distance)
    wild = truth.copy()
    wild[::2, 2] += math.pi  # a tangent flipping back and forth: bounded, not infinite
    kappa, _ = bend_preview(wild, ON)
    assert math.isfinite(kappa) and kappa <= PREVIEW_MAX_TURN / PREVIEW_WINDOW + 1e-9


# --------------------------------------------------------------------------------- tape_path
def tape_of(points: np.ndarray) -> TapeCurve:
    return TapeCurve(np.asarray(points, float), 0.05, 0.9, False, "dark", "gray", ())


def features(reference, theta: float) -> CurveFeatures:
    return CurveFeatures(0.0, theta, 0.0, np.eye(3), 1.0, math.inf, tuple(reference))


def test_the_path_starts_on_the_tape_and_follows_the_direction_of_travel() -> None:
    truth = straight_then_arc(1.0, 0.5, step=0.1, start=(-0.6, 0.1))
    curve = features((0.0, 0.12), 0.0)  # a reference point 2 cm beside the tape
    forward = tape_path(tape_of(truth[:, :2]), curve)
    backward = tape_path(tape_of(truth[::-1, :2]), curve)  # the finder's order is free
    np.testing.assert_allclose(forward, backward, atol=1e-12)
    assert forward[0] == pytest.approx([0.0, 0.1, 0.0], abs=1e-9)  # its foot on the tape
    assert np.all(forward[1:, 0] > 0.0) and len(forward) == 1 + np.sum(truth[:, 0] > 1e-6)
    np.testing.assert_allclose(forward[-1], truth[-1], atol=0.1)  # one-sided tangent
    # travelled the other way (theta + pi): the path runs back along the tape
    back = tape_path(tape_of(truth[:, :2]), features((0.0, 0.12), math.pi))
    assert back[0, :2] == pytest.approx([0.0, 0.1], abs=1e-9)
    assert np.all(back[1:, 0] < 0.0) and math.cos(back[0, 2]) < -0.99


def test_the_camera_offset_and_yaw_move_the_path_into_base_link() -> None:
    truth = straight_then_arc(0.5, 0.5, step=0.05, start=(-0.2, 0.0))
    curve = features((0.0, 0.0), 0.0)
    mount = CameraExtrinsics(0.3, 0.1, 1.0, 0.0, math.pi / 2, 0.5)  # d, phi, beta
    path = tape_path(tape_of(truth[:, :2]), curve, floor_frame(FloorMount(), mount))
    camera = tape_path(tape_of(truth[:, :2]), curve)
    c, s = math.cos(0.5), math.sin(0.5)
    np.testing.assert_allclose(path[:, :2], camera[:, :2] @ np.array([[c, s], [-s, c]])
                               + [0.3, 0.1], atol=1e-12)
    np.testing.assert_allclose(path[:, 2], camera[:, 2] + 0.5, atol=1e-12)
    # the virtual camera's features are in base_link already: the believed mount is not used
    virtual = floor_frame(FloorMount(mount, 1.0), mount)
    np.testing.assert_allclose(tape_path(tape_of(truth[:, :2]), curve, virtual), camera)


def test_a_reference_point_before_the_view_starts_the_path_behind_it() -> None:
    seen = np.column_stack((np.linspace(0.4, 1.2, 9), np.full(9, 0.02)))  # a forward camera
    path = tape_path(tape_of(seen), features((0.0, 0.02), 0.0))
    assert path[0] == pytest.approx([0.0, 0.02, 0.0], abs=1e-9)
    assert len(path) == 10 and path[-1, 0] == pytest.approx(1.2)


def draw_tape(centre: np.ndarray, width_m: float = 0.05, seed: int = 0) -> np.ndarray:
    """Draw a dark tape along ``centre`` (floor frame of the paper's downward camera)."""
    rng = np.random.default_rng(seed)
    image = np.clip(rng.normal(170.0, 3.0, (480, 640)), 0, 255).astype(np.uint8)
    uv = np.column_stack((319.5 - 160.0 * centre[:, 1], 239.5 - 160.0 * centre[:, 0]))
    cv2.polylines(image, [np.round(uv * 16).astype(np.int32)], False, 40,
                  int(round(160.0 * width_m)), cv2.LINE_AA, shift=4)
    return image


@pytest.mark.xfail(strict=True, reason="finding (issue 28): the path ends 0.19 m short of the "
                   "drawn tape's end in view (0.15 asked): the first stage's line stops the "
                   "search; Tuning.stop_explained (off by default) fixes it")
def test_the_detected_path_of_a_drawn_bend_lies_on_it() -> None:
    truth = straight_then_arc(1.5, 0.5, step=0.005, start=(-1.2, 0.1))
    detector = LineDetector(DetectorConfig(), FloorMount())
    assert detector.process(draw_tape(truth), PAPER, 1.0).found
    path = detected_path(detector, CameraExtrinsics(z=1.0))
    assert len(path) >= 5
    # every pose on the drawn centre line (within 3 cm, the tape is 5 cm wide), its yaw the
    # tangent there; from the point under the camera to near the end in view
    gap = np.hypot(path[:, None, 0] - truth[None, :, 0], path[:, None, 1] - truth[None, :, 1])
    nearest = np.argmin(gap, axis=1)
    assert gap[np.arange(len(path)), nearest].max() < 0.03
    yaw_error = np.abs(path[:, 2] - truth[nearest, 2])
    assert np.median(yaw_error) < 0.1 and yaw_error.max() < 0.4  # the last one: one-sided
    assert path[0, :2] == pytest.approx([0.0, 0.1], abs=0.03)
    assert np.hypot(*(path[-1, :2] - truth[-1, :2])) < 0.15
    kappa, distance = bend_preview(path, ON)
    exact = speed_for(2.0, 0.3)  # the arc begins 0.3 m ahead
    assert 0.85 * exact <= allowed_speed(5.0, ON, preview=(kappa, distance)) <= 1.1 * exact
    # no line: no path
    assert not detector.process(np.full((480, 640), 170, np.uint8), PAPER, 1.1).found
    assert detected_path(detector, CameraExtrinsics(z=1.0)).shape == (0, 3)


# -------------------------------------------------------------------------------- supervisor
def regulated_speeds(path: np.ndarray | None, seconds: float = 2.0,
                     path_until: float = math.inf) -> np.ndarray:
    """Run the supervisor on a straight line at v_d 0.8 with ``path`` in view; v_d per tick."""
    from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor

    sup = ControllerSupervisor(PARAMETERS.build({"v_d": 0.8, "regulate_curvature": True,
                                                 "feature_input": "curve"}))
    speeds = [0.8]
    for k in range(int(round(seconds / 0.01))):
        now = round(k * 0.01, 10)
        if k % 2 == 0:  # the robot follows v_d
            sup.on_odometry(now, speeds[-1], 0.0, now)
        if k % 10 == 0:
            if path is not None and now < path_until:
                assert sup.on_tape_path(now, path, now) is None
            assert sup.on_features(now, 0.0, 0.0, 1.0, now, 0.0) is None
        speeds.append(sup.step(now).state["v_d"])
    return np.array(speeds[1:])


def test_the_supervisor_slows_before_a_bend_it_sees() -> None:
    bend = straight_then_arc(0.2, 0.3)  # 0.2 m ahead, radius 0.3 m: sqrt(0.12 + 0.2) m/s
    straight = np.column_stack((np.linspace(0, 1, 20), np.zeros(20), np.zeros(20)))
    assert regulated_speeds(straight).min() == pytest.approx(0.8)
    slowed = regulated_speeds(bend)
    kappa, distance = bend_preview(bend, ON)

    def allowed(ahead: float) -> float:
        return math.sqrt(ON.max_lateral_accel / kappa + 2 * ON.regulation_decel * ahead)

    # between frames the bend comes nearer by what the robot travels (0.1 s at most)
    last = slowed[-100:]
    assert allowed(distance) < 0.7
    assert np.all(last <= allowed(distance) + 1e-9)
    assert np.all(last >= allowed(distance - 0.1 * allowed(distance)) - 1e-9)
    # a path no longer published is stale after feature_timeout: full speed again
    recovered = regulated_speeds(bend, seconds=4.0, path_until=1.0)
    assert recovered[90] < 0.7 and recovered[-1] == pytest.approx(0.8)
    # an empty path (no line) clears the preview
    sup_speeds = regulated_speeds(np.zeros((0, 3)))
    assert sup_speeds.min() == pytest.approx(0.8)


def test_a_tape_path_with_a_bad_stamp_is_refused() -> None:
    from visionpf_ros.core.control.supervisor import PARAMETERS, ControllerSupervisor

    sup = ControllerSupervisor(PARAMETERS.build({"regulate_curvature": True}))
    assert "stamp" in sup.on_tape_path(math.nan, straight_then_arc(0.2, 0.3), 0.0)
    assert sup.on_tape_path(1.0, straight_then_arc(0.2, 0.3), 1.0) is None
    assert "older" in sup.on_tape_path(0.5, straight_then_arc(0.2, 0.3), 1.0)


@pytest.mark.parametrize("spacing", ["uneven", "uniform"])
def test_gradient_and_unwrap_are_numpys_bit_for_bit(spacing):
    """The path's own gradient and unwrap give np.gradient's and np.unwrap's bits."""
    rng = np.random.default_rng(7)
    for n in range(2, 40):
        f = rng.normal(size=(n, 2))
        s = (np.arange(n) * 0.01 if spacing == "uniform"
             else np.concatenate(([0.0], np.cumsum(rng.uniform(1e-3, 0.1, n - 1)))))
        ours = _gradient(f, s)
        for column in range(2):
            assert ours[:, column].tobytes() == np.gradient(f[:, column], s).tobytes()
        angles = rng.uniform(-3 * math.pi, 3 * math.pi, n)  # jumps beyond pi unwrapped
        angles[n // 2] = -0.0
        assert _unwrap(angles).tobytes() == np.unwrap(angles).tobytes()
