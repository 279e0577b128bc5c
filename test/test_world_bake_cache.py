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
A world's bakes kept on disk (sim_node.world_render.stored) change no pixel.

A new process that starts a world seen before reads its floor, light, wear and tape layers
(and the uniform floor's texture) from the cache folder: its frames, noise included, must be
those of the process that baked them. A damaged entry is baked again; a different world is
never served another one's bake; an empty ``VISIONPF_CACHE_DIR`` keeps nothing on disk.
"""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from sim_node import render
from sim_node.config import PARAMETERS
from sim_node.simulation import Simulation
from sim_node.world_render import CACHE_ENV

SMALL = {"image_width": 160, "image_height": 120, "fx": 40.0, "fy": 40.0, "cx": 79.5,
         "cy": 59.5}
POSES = [(0.0, 0.0, 0.0), (0.5, 0.3, 0.8), (-1.0, 0.4, 2.5)]


def world(seed: int) -> dict:
    return {"floor": {"type": "wood", "seed": seed},
            "tapes": [{"type": "waypoints", "points": [[-2, 0], [2, 0], [2, 1.5]], "radius": 0.4,
                       "wear": 0.5, "gaps": [[1.0, 1.2]]}],
            "lighting": {"gradient": [0.05, 0.0],
                         "spots": [{"centre": [0.5, 0.0], "radius": 0.3, "intensity": 40}]}}


def frames(tmp_path, seed: int = 3) -> list[np.ndarray]:
    """Frames of a fresh process: the renderer's in-memory caches emptied first."""
    for cache in (render._GEOMETRY, render._TEXTURES, render._NOISE, render._WORLD_LAYERS):
        cache.clear()
    file = tmp_path / f"world{seed}.yaml"
    file.write_text(yaml.safe_dump(world(seed)), encoding="utf-8")
    sim = Simulation(PARAMETERS.build({"world_file": str(file), **SMALL}))
    assert sim.renderer.world is not None  # the world renderer, with its baked layers
    return [sim.renderer.render(*pose) for pose in POSES]


def test_a_world_read_back_from_the_disk_renders_the_same_frames(tmp_path, monkeypatch):
    folder = tmp_path / "bakes"
    monkeypatch.setenv(CACHE_ENV, str(folder))
    first = frames(tmp_path)
    entries = sorted(folder.glob("*.npz"))
    assert len(entries) >= 4  # texture, floor, light, wear, tape
    again = frames(tmp_path)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    for entry in entries:  # damaged: baked again, same frames
        entry.write_bytes(b"not a bake")
    assert all(np.array_equal(a, b) for a, b in zip(first, frames(tmp_path)))
    other = frames(tmp_path, seed=4)  # another floor: its own bake
    assert not any(np.array_equal(a, b) for a, b in zip(first, other))


@pytest.mark.parametrize("value", ["", "  "])
def test_an_empty_cache_folder_keeps_nothing_on_disk(tmp_path, monkeypatch, value):
    monkeypatch.setenv(CACHE_ENV, value)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    frames(tmp_path)
    assert not list(tmp_path.rglob("*.npz"))
