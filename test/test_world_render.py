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

"""Worlds in the renderer (sim_node.render, sim_node.world_render): what each layer draws."""
from __future__ import annotations

import math
from pathlib import Path as FilePath

import cv2
import numpy as np
import pytest

from sim_node.config import PARAMETERS
from sim_node.messages import camera_info
from sim_node.simulation import Simulation
from sim_node.world import parse_world

REPO = FilePath(__file__).resolve().parents[1]
WORLDS = sorted((REPO / "config" / "worlds").glob("*.yaml"))


def simulation(world: dict | str, tmp_path=None, **values) -> Simulation:
    """
    Simulate a world file, or a world given as a dict (written to tmp_path).

    A dict world's camera has no noise unless it says otherwise (the world's camera effects
    win over the parameters).
    """
    if isinstance(world, dict):
        world = {**world, "camera_effects": {"noise_sigma": 0.0,
                                             **world.get("camera_effects", {})}}
        file = tmp_path / "world.yaml"
        import yaml

        file.write_text(yaml.safe_dump(world), encoding="utf-8")
        world = str(file)
    return Simulation(PARAMETERS.build({"world_file": world, **values}))


def luma(rgb) -> float:
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


def tape_pixel(sim: Simulation, x: float, y: float, yaw: float) -> tuple[int, int]:
    """Pixel (row, column) of the first tape's point nearest the downward camera."""
    p = sim.config.path.nearest(x, y)
    c, s = math.cos(yaw), math.sin(yaw)
    fwd, left = c * (p.x - x) + s * (p.y - y), -s * (p.x - x) + c * (p.y - y)
    k, h = sim.config.intrinsics, sim.config.mount.height
    return int(round(k.cy - fwd * k.fy / h)), int(round(k.cx - left * k.fx / h))


@pytest.mark.parametrize("file", WORLDS, ids=lambda f: f.stem)
def test_every_example_world_renders_its_tape_under_the_robot(file):
    sim = simulation(str(file))
    start = sim.config.start
    colour = Simulation(PARAMETERS.build({"world_file": str(file), "encoding": "bgr8"})) \
        .renderer.render(start.x, start.y, start.yaw)
    assert colour.shape == (480, 640, 3) and colour.dtype == np.uint8
    img = sim.renderer.render(start.x, start.y, start.yaw).astype(float)
    assert img.shape == (480, 640)
    tape = sim.config.world.main_tape
    if tape.path is None:
        return  # the paper's line: test_the_paper_world_renders_bit_identically
    row, col = tape_pixel(sim, start.x, start.y, start.yaw)
    patch = img[row - 1:row + 2, col - 1:col + 2]
    floor = np.median(img)
    # the tape's centre is nearer the tape's level than the floor's median is
    assert abs(patch.mean() - luma(tape.colour)) < abs(floor - luma(tape.colour)) - 20.0


def test_the_paper_world_renders_bit_identically_to_the_default_parameters():
    for encoding in ("mono8", "rgb8"):
        plain = Simulation(PARAMETERS.build({"encoding": encoding})).renderer
        world = Simulation(PARAMETERS.build({
            "encoding": encoding,
            "world_file": str(REPO / "config" / "worlds" / "paper.yaml")})).renderer
        for pose in ((0.0, -2.0, 0.0), (0.3, 0.2, 0.7)):
            assert np.array_equal(plain.render(*pose), world.render(*pose))


def test_a_gap_leaves_bare_floor_and_the_tape_goes_on_after_it(tmp_path):
    tape = {"type": "waypoints", "points": [[-3, 0], [3, 0]], "gaps": [[2.9, 3.3]]}
    sim = simulation({"tapes": [tape]}, tmp_path)
    img = sim.renderer.render(0.0, 0.0, 0.0).astype(float)  # the gap: x in (-0.1, 0.3)
    column = img[:, 320]  # the tape's centre line, forward is up
    k = sim.config.intrinsics
    rows_of = {x: int(round(k.cy - x * k.fy)) for x in (-0.5, 0.1, 0.8)}
    tape_level, floor_level = luma((40, 40, 40)), np.median(img)
    assert abs(column[rows_of[-0.5]] - tape_level) < 15.0
    assert abs(column[rows_of[0.8]] - tape_level) < 15.0
    assert abs(column[rows_of[0.1]] - floor_level) < 40.0 and column[rows_of[0.1]] > 100.0


def test_shadows_and_spots_are_fixed_in_the_world(tmp_path):
    world = {"tapes": [{"type": "line", "a": 0.0, "b": 5.0}], "floor": {"contrast": 0.0},
             "lighting": {"shadows": [{"polygon": [[0, -5], [5, -5], [5, 5], [0, 5]],
                                       "darkness": 0.5, "softness": 0.0}],
                          "spots": [{"centre": [-1.0, 0.0], "radius": 0.1, "intensity": 60}]}}
    sim = simulation(world, tmp_path)
    k = sim.config.intrinsics
    for yaw in (0.0, 0.4):  # the shadow's edge x = 0 stays where it is in the world
        img = sim.renderer.render(0.0, 0.0, yaw).astype(float)
        ahead = img[int(k.cy - 0.5 * k.fy * math.cos(yaw)), int(k.cx + 0.5 * k.fx
                                                                * math.sin(yaw))]
        behind = img[int(k.cy + 0.5 * k.fy * math.cos(yaw)), int(k.cx - 0.5 * k.fx
                                                                 * math.sin(yaw))]
        assert ahead == pytest.approx(0.5 * behind, rel=0.03)
    img = sim.renderer.render(-1.0, 0.0, 0.0).astype(float)
    assert img[240, 320] == pytest.approx(170.0 + 60.0, abs=2.0)  # under the spot
    assert img[240, 500] == pytest.approx(170.0, abs=2.0)


SMALL = {"image_width": 160, "image_height": 120, "fx": 40.0, "fy": 40.0, "cx": 79.5,
         "cy": 59.5}  # the paper's field of view, 2.5 cm pixels: small bakes


def test_procedural_and_image_floors_are_textured_in_world_coordinates(tmp_path):
    for kind in ("wood", "tiles", "carpet", "concrete", "terrazzo", "vinyl"):
        world = {"tapes": [{"type": "line", "a": 0.0, "b": 2.0}],  # at the view's edge
                 "floor": {"type": kind, "colour": [160, 150, 140]}}
        sim = simulation(world, tmp_path, **SMALL)
        a = sim.renderer.render(0.0, 0.0, 0.0).astype(float)
        assert a.std() > 1.0 and abs(a.mean() - luma((160, 150, 140))) < 25.0, kind
        # a quarter turn in place shows the same floor turned: the centre stays put
        # (turned left, what was ahead is on the right: the image turned clockwise)
        b = np.rot90(sim.renderer.render(0.0, 0.0, math.pi / 2).astype(float))
        centre, turned = a[50:70, 70:90], b[70:90, 50:70]
        assert np.abs(centre - turned).mean() < 0.3 * np.abs(centre - centre.mean()).mean() \
            + 1.0, kind
    picture = np.zeros((100, 200, 3), np.uint8)
    picture[:, 100:] = 255  # right half white: world x > 1 m with 1 cm pixels from x = 0
    cv2.imwrite(str(tmp_path / "floor.png"), picture)
    world = {"tapes": [{"type": "line", "a": 0.0, "b": 2.0}],
             "floor": {"type": "image", "file": "floor.png", "metres_per_pixel": 0.01,
                       "origin": [0.0, -0.5]}}
    img = simulation(world, tmp_path).renderer.render(1.0, 0.0, 0.0).astype(float)
    # 1 m ahead (x = 1.9) white, 0.6 m behind (x = 0.4) black
    assert img[100, 320] > 200.0 and img[335, 320] < 50.0


def test_camera_effects_vignetting_shot_noise_motion_blur_and_distortion(tmp_path):
    line = {"type": "line", "a": 1e-3, "b": 0.0}
    flat = {"contrast": 0.0}
    plain = simulation({"tapes": [line], "floor": flat, "camera_effects": {"noise_sigma": 0.0}},
                       tmp_path).renderer
    vignetted = simulation({"tapes": [line], "floor": flat, "camera_effects": {
        "noise_sigma": 0.0, "vignetting": 0.4}}, tmp_path).renderer
    img = vignetted.render(0.0, -1.0, 0.0).astype(float)
    assert img[0, 0] == pytest.approx(0.6 * 170.0, abs=2.0) and img[240, 320] > 168.0
    noisy = simulation({"tapes": [line], "floor": flat, "camera_effects": {
        "noise_sigma": 0.0, "shot_noise": 1.0}}, tmp_path).renderer
    img = noisy.render(0.0, -1.0, 0.0).astype(float)
    # variance = signal (the floor's 170 grey levels, right of the tape)
    assert img[:100, 400:].std() == pytest.approx(math.sqrt(170.0), rel=0.1)
    # a tape across the robot's travel: moving along x smears its edges over v exposure
    across = {"type": "line", "a": 1e6, "b": 0.0}
    blurred = simulation({"tapes": [across], "floor": flat, "camera_effects": {
        "noise_sigma": 0.0, "motion_blur": 0.05}}, tmp_path).renderer
    still = blurred.render(0.0, 0.0, 0.0).astype(float)[:, 320]
    moving = blurred.render(0.0, 0.0, 0.0, 1.0, 0.0).astype(float)[:, 320]
    grey = lambda col: int(np.sum((col > 50.0) & (col < 160.0)))  # noqa: E731
    assert grey(moving) >= grey(still) + 6  # 5 cm of travel = 8 px at 6.25 mm per px
    assert plain.render(0.0, 0.0, 0.0, 1.0, 0.0).tobytes() == \
        plain.render(0.0, 0.0, 0.0).tobytes()  # no exposure: no blur
    bent = simulation({"tapes": [line], "camera_effects": {"distortion": [-0.1, 0.01, 0, 0, 0]}},
                      tmp_path)
    assert list(camera_info(bent.config.intrinsics).d) == [-0.1, 0.01, 0.0, 0.0, 0.0]


def test_floor_type_parameter_puts_a_procedural_floor_under_the_parameters_tape():
    sim = Simulation(PARAMETERS.build({"floor_type": "tiles", "noise_sigma": 0.0}))
    assert sim.config.world is not None and sim.config.world.floor.type == "tiles"
    img = sim.renderer.render(0.0, -2.0, 0.0)
    assert img.std() > 1.0
    assert Simulation(PARAMETERS.build({"floor_type": "uniform"})).config.world is None
    world = parse_world({"tapes": [{"type": "line"}]}, "w.yaml")
    assert world.is_single_tape_world
