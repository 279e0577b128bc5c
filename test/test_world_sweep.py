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

"""The sweep's world and floor factors (visionpf_ros.sweep.spec) and the checks before runs."""
from __future__ import annotations

from pathlib import Path

import pytest

from _sweep_helpers import write_spec
from visionpf_ros.sweep import cli
from visionpf_ros.sweep.spec import SpecError, load_spec, parse_spec

REPO = Path(__file__).resolve().parents[1]
WORLDS = REPO / "config" / "worlds"
BASE = {"runs": 4, "laws": ["adaptive"]}


def test_world_files_are_found_beside_the_sweep_file_and_reach_the_simulator(tmp_path):
    (tmp_path / "mine.yaml").write_text((WORLDS / "scurve.yaml").read_text(), encoding="utf-8")
    sweep = tmp_path / "sweep.yaml"
    spec = parse_spec({**BASE, "factors": {
        "world": {"choice": ["mine.yaml", str(WORLDS / "oval.yaml")]},
        "floor": {"choice": ["wood", "uniform"]}}}, str(sweep))
    assert spec.factors["world"].args == (str((tmp_path / "mine.yaml").resolve()),
                                          str((WORLDS / "oval.yaml").resolve()))
    seen = set()
    for seed in spec.seeds:
        task = spec.task(seed, {})
        sim = task.overrides["adaptive"]["sim_node"]
        assert sim["world_file"] == task.factors["world"]
        assert sim["floor_type"] == task.factors["floor"]
        seen.add((sim["world_file"], sim["floor_type"]))
    assert len(seen) > 1


@pytest.mark.parametrize("factors, field, words", [
    ({"world": {"value": "nowhere.yaml"}}, "factors.world.value", "world file not found"),
    ({"world": {"uniform": [0.0, 1.0]}}, "factors.world.uniform", "world takes world files"),
    ({"floor": {"choice": ["wood", "marble"]}}, "factors.floor.choice", "floor takes uniform"),
    ({"world": {"value": str(WORLDS / "oval.yaml")}, "start_distance": {"value": 0.1}},
     "factors.start_distance", "start factors"),
])
def test_bad_world_and_floor_factors_name_their_field(factors, field, words):
    with pytest.raises(SpecError) as info:
        parse_spec({**BASE, "factors": factors})
    assert info.value.field == field and words in str(info.value)


def test_a_bad_world_file_is_refused_before_any_run(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tapes: [{type: waypoints, points: [[0, 0]]}]\n", encoding="utf-8")
    path = write_spec(tmp_path, factors={"world": {"value": str(bad)}})
    with pytest.raises(SpecError, match=r"world_file: .*tapes\[0\]\.points: needs a list of "
                                        "at least 2") as info:
        cli.build_jobs(load_spec(path))
    assert info.value.field == "factors"
