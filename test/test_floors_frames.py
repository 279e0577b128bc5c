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

"""The scene frames' truth is the rendered tape, through the project's own camera geometry."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from sim_node import floors
from visionpf_ros.core.geometry.camera import CameraIntrinsics
from visionpf_ros.core.geometry.mount import CameraExtrinsics, GroundProjection, VirtualCamera

# nuisances that hide or mimic the tape where the test samples it
HIDING = {"occlusion", "distractor", "wear", "specular", "shadow", "jpeg", "motion", "defocus"}


def _luma(frame: floors.Frame) -> np.ndarray:
    img = frame.image.astype(np.float32)
    if img.ndim == 2:
        return img
    rgb = img if frame.encoding == "rgb8" else img[..., ::-1]
    return rgb @ floors.LUMA.astype(np.float32)


def _projection(frame: floors.Frame) -> GroundProjection:
    m = frame.mount
    extrinsics = CameraExtrinsics(m["camera_d"], 0.0, m["camera_height"], m["camera_roll"],
                                  m["camera_pitch"], m["camera_beta"])
    return GroundProjection(extrinsics, CameraIntrinsics.from_camera_info(
        frame.width, frame.height, frame.k, frame.d))


def _contrast_along(frame: floors.Frame, centre: np.ndarray, normal: np.ndarray,
                    half_width_m: float, to_pixels) -> np.ndarray:
    """Tape minus floor luma at floor points ``centre`` (floor 2.5 half-widths to the side)."""
    luma = _luma(frame)

    def sample(points: np.ndarray) -> np.ndarray:
        uv = to_pixels(points).astype(np.float32)
        return cv2.remap(luma, uv[:, 0].reshape(1, -1), uv[:, 1].reshape(1, -1),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
    side = 2.5 * half_width_m * normal
    floor = 0.5 * (sample(centre + side) + sample(centre - side))
    return sample(centre) - floor


class _Pixels:
    """Floor points of the features' frame -> pixels of the frame's camera."""

    def __init__(self, gen: floors.FloorFrames, frame: floors.Frame) -> None:
        self.frame = frame
        self.projection = _projection(frame)
        # a tilted mount as told: the project's geometry; a downward camera is ~2 deg off
        # what the user tells, so its own rotation
        self.cam = None if frame.tilted else gen.camera(frame.index)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        if self.cam is None:
            return self.projection.ground_to_pixels(points)
        cam = self.cam
        world = np.column_stack((-points[:, 1], points[:, 0]))
        c = np.column_stack((world, np.full(len(world), -cam.height))) @ cam.rotation
        return cam.distort_normalized(c[:, :2] / c[:, 2:3])

    def seen(self, points: np.ndarray, margin: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
        """Pixels of floor points, and which are in the image on the floor (6 deg down)."""
        frame = self.frame
        _, front = self.projection.ground_to_normalized_points(points)
        camera = np.array([frame.mount["camera_d"], 0.0])
        depression = frame.camera_height / np.maximum(
            np.linalg.norm(points - camera, axis=1), 1e-9)
        ok = front & (depression > math.tan(math.radians(6.0)))
        # and inside the undistorted image (a distortion polynomial folds the outside back in)
        intr = self.projection.intrinsics
        corners = intr.pixels_to_normalized(np.array(
            [[0, 0], [frame.width - 1, 0], [0, frame.height - 1],
             [frame.width - 1, frame.height - 1]], float))
        normalized, _ = self.projection.ground_to_normalized_points(points)
        if self.cam is not None:   # the real (slightly tilted) camera's normalised points
            world = np.column_stack((-points[:, 1], points[:, 0]))
            c = np.column_stack((world, np.full(len(world), -self.cam.height))) @ self.cam.rotation
            normalized = c[:, :2] / c[:, 2:3]
        ok &= np.hypot(*normalized.T) < np.max(np.hypot(*corners.T))
        uv = np.full(points.shape, -1.0)
        uv[ok] = self(points[ok])
        ok &= ((uv[:, 0] > margin) & (uv[:, 0] < frame.width - 1 - margin)
               & (uv[:, 1] > margin) & (uv[:, 1] < frame.height - 1 - margin))
        return uv, ok


def _plain_frames(scenes: floors.Scenes, mount: str, n: int, seed: int = 5):
    """Frames with tape of one mount kind whose tape is neither hidden nor mimicked."""
    gen = floors.FloorFrames(seed, scenes=scenes)
    return [(frame, _Pixels(gen, frame)) for frame in _plain(gen, mount, n)]


def _plain(gen: floors.FloorFrames, mount: str, n: int):
    out = []
    for index in range(400):
        draw = gen._draw_scene(index)
        if draw["path"] is None or draw["nuisances"] & HIDING or draw["mount_off"] \
                or draw["tilted"] != (mount == "tilted"):
            continue
        frame = gen.frame(index)
        # sampled across, a narrower tape is its blurred edges; a faint one is the noise's
        if frame.tape_width_px >= 6.0 and abs(frame.info["luma_contrast"]) >= 30.0:
            out.append(frame)
        if len(out) == n:
            return out
    raise AssertionError(f"fewer than {n} plain {mount} frames")


@pytest.mark.parametrize("mount", ["downward", "tilted"])
def test_the_truth_path_seen_through_the_told_mount_lies_on_the_tape(mount: str) -> None:
    for frame, pixels in _plain_frames(floors.REALISTIC, mount, 6):
        truth = frame.truth
        path = truth.path_m
        tangent = np.gradient(path, axis=0)
        normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        # away from the image border and (ending tapes) 2 tape widths before the end
        uv, keep = pixels.seen(path)
        if truth.ends_in_view:
            keep[-int(2 * truth.width_m / 0.005) - 1:] = False
        # at least 4 px across on the image, else the sample is the tape's blurred edge
        edge, _ = pixels.seen(path + normal * truth.width_m / 2, margin=-1e9)
        keep &= np.linalg.norm(edge - uv, axis=1) >= 2.0
        assert keep.sum() >= 20, frame.index
        contrast = _contrast_along(frame, path[keep], normal[keep], truth.width_m / 2, pixels)
        sign = -1.0 if frame.info["luma_polarity"] == "dark" else 1.0
        expected = abs(frame.info["luma_contrast"])
        assert np.mean(sign * contrast > 0.4 * expected) >= 0.9, frame.index


def test_the_tangent_features_are_the_tape_at_the_reference_point() -> None:
    """Draw the truth features' line back through the documented cameras: it is on the tape."""
    frames = [(f, p) for f, p in _plain_frames(floors.REALISTIC, "tilted", 8)
              + _plain_frames(floors.REALISTIC, "downward", 8) if f.truth.shape == "straight"]
    assert len(frames) >= 6
    for frame, pixels in frames:
        truth = frame.truth
        if frame.tilted:   # the virtual camera's features, base_link metres
            line = VirtualCamera(frame.mount["virtual_camera_height"]).line_in_body(
                truth.rho, truth.theta)
        else:              # the physical camera's {Im} at gamma = 1 / h
            line = VirtualCamera(1.0 / truth.gamma).line_in_body(truth.rho, truth.theta)
        direction = line.direction
        s = np.linspace(-3.0, 3.0, 2401)
        points = np.array([line.x0, line.y0]) + s[:, None] * direction
        _, keep = pixels.seen(points)
        if truth.ends_in_view:
            along = (points - truth.reference_m) @ direction
            keep &= along < truth.end_distance_m - 2 * truth.width_m
        assert keep.sum() >= 20, frame.index
        normal = np.tile([-direction[1], direction[0]], (int(keep.sum()), 1))
        contrast = _contrast_along(frame, points[keep], normal, truth.width_m / 2, pixels)
        sign = -1.0 if frame.info["luma_polarity"] == "dark" else 1.0
        assert np.mean(sign * contrast > 0.4 * abs(frame.info["luma_contrast"])) >= 0.9, \
            frame.index
        # the direction of travel: forward for a tilted camera, up the image for a downward one
        assert abs(truth.theta) < math.pi / 2, frame.index


def test_a_downward_tangent_is_the_undistorted_pixel_line_of_the_truth() -> None:
    for frame, _ in _plain_frames(floors.REALISTIC, "downward", 5):
        rho, theta = floors.truth_features(frame)
        assert rho == pytest.approx(frame.truth.rho, abs=1e-9)
        assert theta == pytest.approx(frame.truth.theta, abs=1e-9)


@pytest.mark.parametrize("radius, sign", [(0.3, 1.0), (0.8, -1.0), (2.5, 1.0)])
def test_the_curvature_truth_of_a_known_arc(radius: float, sign: float) -> None:
    """An arc of radius R: kappa = h / R for a downward camera at h, h_v / R for the virtual."""
    gen = floors.FloorFrames(3, scenes=floors.REALISTIC)
    height = 0.7
    cam = floors.Camera(640, 480, 400.0, 319.5, 239.5, (), height, 0.0, 0.0)
    # a circle whose point nearest the origin is (0, 0.05 sign), travelled forward there
    centre = np.array([0.0, sign * (radius + 0.05)])
    a0 = -sign * math.radians(150.0)
    start = centre + radius * np.array([math.cos(a0), math.sin(a0)])
    path = floors.TapePath((float(start[0]), float(start[1]), a0 + sign * math.pi / 2),
                           ((sign / radius, math.radians(120.0) * radius),))
    smp = gen._path_samples(cam, path, 0.0)
    physical = gen._reference(cam, path, smp, False, 0.0)
    virtual = gen._reference(cam, path, smp, True, 0.0)
    assert physical["kappa"] == pytest.approx(sign * height / radius, rel=1e-3)
    assert virtual["kappa"] == pytest.approx(sign * 1.0 / radius, rel=1e-3)
    assert physical["kappa_g"] == sign / radius
    assert physical["point"] == pytest.approx((0.0, sign * 0.05), abs=1e-5)
    assert physical["rho"] == pytest.approx(sign * 0.05 / height, abs=1e-5)
    assert virtual["rho"] == pytest.approx(sign * 0.05, abs=1e-5)
    assert physical["theta"] == pytest.approx(0.0, abs=1e-3)


def test_a_tape_ends_where_the_truth_says() -> None:
    gen = floors.FloorFrames(5, scenes=floors.REALISTIC)
    checked = 0
    for index in range(300):
        draw = gen._draw_scene(index)
        if draw["path"] is None or not math.isfinite(draw["s_end"]) \
                or draw["nuisances"] & HIDING or draw["mount_off"]:
            continue
        frame = gen.frame(index)
        truth = frame.truth
        assert truth.ends_in_view and truth.end_distance_m > 0
        path = draw["path"]
        s_end = draw["ref"]["s"] + truth.end_distance_m
        pixels = _Pixels(gen, frame)
        for offset, on_tape in ((-3.0, True), (+3.0, False)):
            s = s_end + offset * truth.width_m + np.linspace(-0.2, 0.2, 5) * truth.width_m
            x, y, psi, _ = path.poses(s)
            centre = np.column_stack((x, y))
            normal = np.column_stack((-np.sin(psi), np.cos(psi)))
            contrast = _contrast_along(frame, centre, normal, truth.width_m / 2, pixels)
            sign = -1.0 if frame.info["luma_polarity"] == "dark" else 1.0
            seen = np.mean(sign * contrast > 0.4 * abs(frame.info["luma_contrast"]))
            assert (seen >= 0.8) if on_tape else (seen <= 0.2), (index, offset)
        checked += 1
        if checked == 4:
            break
    assert checked == 4


def test_the_node_set_has_groups_of_one_mount_four_of_five_tilted() -> None:
    gen = floors.FloorFrames(2, scenes=floors.NODE_SET)
    mounts = [gen._draw_scene(i)["told"] for i in range(200)]
    groups = [mounts[g * 5:(g + 1) * 5] for g in range(40)]
    assert all(all(m == group[0] for m in group) for group in groups)
    tilted = [g[0]["camera_pitch"] != math.pi / 2 for g in groups]
    assert sum(tilted) == 32
    heights = [g[0]["camera_height"] for g, t in zip(groups, tilted) if t]
    pitches = [math.degrees(g[0]["camera_pitch"]) for g, t in zip(groups, tilted) if t]
    assert 0.10 <= min(heights) and max(heights) <= 0.40
    assert 20.0 <= min(pitches) and max(pitches) <= 60.0


def test_the_downward_set_is_like_the_held_out_set_one() -> None:
    """DOWNWARD: downward cameras 0.4-1.2 m up, tapes 1-5 cm, mostly straight, some without."""
    gen = floors.FloorFrames(1, scenes=floors.DOWNWARD)
    draws = [gen._draw_scene(i) for i in range(120)]
    assert not any(d["tilted"] for d in draws)
    heights = [d["told"]["camera_height"] for d in draws]
    assert 0.4 <= min(heights) and max(heights) <= 1.2
    taped = [d for d in draws if d["tape"] != "none"]
    assert 0.8 * len(draws) <= len(taped) < len(draws)
    assert all(0.01 <= d["width_m"] <= 0.05 for d in taped)
    shapes = [d["shape"] for d in taped]
    assert shapes.count("s-bend") == 0 and 0 < shapes.count("arc") < shapes.count("straight")
    assert len({d["floor"] for d in draws}) == len(floors.FLOORS)


def test_the_straight_tape_frames_are_unchanged_by_the_scene_option() -> None:
    """FloorFrames(seed) draws what it drew before scene frames existed (other tests rely)."""
    frame = floors.FloorFrames(1).frame(182)
    assert frame.truth is None and frame.mount == {}
    assert frame.has_tape == (frame.truth_px is not None)
    scene = floors.FloorFrames(1, scenes=floors.REALISTIC).frame(182)
    assert scene.image.shape != frame.image.shape or not np.array_equal(scene.image, frame.image)


def test_the_told_mount_is_the_generators_camera() -> None:
    """floors.Camera and core/geometry/mount.py put every pixel on the same floor point."""
    gen = floors.FloorFrames(5, scenes=floors.REALISTIC)
    seen = set()
    for index in range(60):
        draw = gen._draw_scene(index)
        if draw["mount_off"] or draw["tilted"] in seen:
            continue
        seen.add(draw["tilted"])
        cam = draw["cam"]
        if not draw["tilted"]:   # a downward camera is about 2 deg off: compare the exact one
            cam = floors.Camera(cam.width, cam.height_px, cam.f, cam.cx, cam.cy, cam.d,
                                cam.height, 0.0, 0.0)
        told = dict(draw["told"], camera_height=cam.height)
        frame = floors.Frame(index, np.zeros((cam.height_px, cam.width), np.uint8), "mono8",
                             cam.width, cam.height_px, cam.k, cam.d, cam.height, 0.02, 0.0, None,
                             (), {}, None, told)
        uv = np.array([[0.3 * cam.width, 0.8 * cam.height_px],
                       [0.7 * cam.width, 0.6 * cam.height_px]])
        n = cam.undistort_px(uv)
        wx, wy, _ = cam.ray_to_floor(n[:, 0], n[:, 1])
        expected = np.column_stack(gen._to_features_floor(wx, wy, draw["offset"]))
        ground, hits = _projection(frame).pixels_to_ground(uv)
        assert hits.all()
        np.testing.assert_allclose(ground, expected, atol=1e-6)
    assert seen == {True, False}


def test_the_benchmark_scores_the_truth_a_hit_and_a_turned_line_a_miss() -> None:
    from bench import bench_detector_floors as bench

    for frame, _ in _plain_frames(floors.REALISTIC, "tilted", 2) \
            + _plain_frames(floors.REALISTIC, "downward", 2):
        truth = frame.truth
        assert bench.score(frame, True, truth.rho, truth.theta)["hit"]
        deg, dist = bench.tolerance(frame)
        turned = bench.score(frame, True, truth.rho, truth.theta + math.radians(1.5 * deg))
        assert not turned["hit"] and turned["ang"] == pytest.approx(1.5 * deg)
        # shifted sideways by twice the tolerance (px: / f, m: * gamma)
        shift = 2 * dist / frame.k[0] if truth.camera == "physical" else 2 * dist * truth.gamma
        shifted = bench.score(frame, True, truth.rho + shift, truth.theta)
        assert not shifted["hit"] and shifted["off"] == pytest.approx(2 * dist)
        assert not bench.score(frame, True, truth.rho, truth.theta + math.pi)["hit"]
