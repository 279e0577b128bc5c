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

"""World files (sim_node.world): the examples load, bad fields are one line naming the key."""
from __future__ import annotations

import math
from pathlib import Path as FilePath

import pytest
import yaml

from sim_node.config import PARAMETERS, world_overrides
from sim_node.world import PAPER_WORLD, WorldError, load_world, parse_world
from visionpf_ros.core.parameters import ParameterError

REPO = FilePath(__file__).resolve().parents[1]
WORLDS = sorted((REPO / "config" / "worlds").glob("*.yaml"))
EXPECTED = {"paper", "oval", "scurve", "tight_loop", "office", "warehouse", "autorace",
            "two_robots"}
TAPE = {"type": "waypoints", "points": [[0, 0], [2, 0], [2, 2]], "radius": 0.5}


def world(**top) -> dict:
    return {"tapes": [dict(TAPE)], **top}


def test_every_example_world_loads_and_its_tapes_are_built():
    assert {w.stem for w in WORLDS} == EXPECTED
    for file in WORLDS:
        w = load_world(file)
        assert w.name == file.stem and w.robots and w.tapes
        for tape in w.tapes:
            assert (tape.line is None) != (tape.path is None)
            assert tape.path is None or tape.path.length > 1.0
    scurve = load_world(REPO / "config" / "worlds" / "scurve.yaml").main_tape.path
    radii = sorted({round(1.0 / abs(g.kappa), 6) for g in scurve.segments if g.kappa})
    assert radii == [0.6, 1.5] and not scurve.closed
    tight = load_world(REPO / "config" / "worlds" / "tight_loop.yaml").main_tape.path
    assert tight.closed and min(1.0 / abs(g.kappa) for g in tight.segments if g.kappa) == \
        pytest.approx(0.4)
    two = load_world(REPO / "config" / "worlds" / "two_robots.yaml")
    assert [r.name for r in two.robots] == ["robot1", "robot2"]
    assert two.robots[1].yaw == pytest.approx(math.pi)
    office = load_world(REPO / "config" / "worlds" / "office.yaml")
    assert office.floor.type == "wood" and office.main_tape.width == 0.019
    assert office.main_tape.gaps and len(office.tapes) == 2  # the T-junction's branch


def test_the_paper_world_is_the_default_parameters():
    paper = load_world(REPO / "config" / "worlds" / "paper.yaml")
    assert paper.is_single_tape_world
    defaults = PARAMETERS.defaults()
    for name, value in world_overrides(paper).items():
        assert defaults[name] == pytest.approx(value), name
    assert world_overrides(PAPER_WORLD) == world_overrides(paper)


@pytest.mark.parametrize("document, key, words", [
    ({}, "tapes", "missing"),
    ({"tapes": []}, "tapes", "at least one tape"),
    (world(colour_of_floor=1), "colour_of_floor", "unknown key"),
    ({"tapes": [{**TAPE, "radius": -1}]}, "tapes[0].radius", ">= 0"),
    ({"tapes": [{**TAPE, "radius": 5.0}]}, "tapes[0].points", "too large"),
    ({"tapes": [{**TAPE, "type": "spline"}]}, "tapes[0].type", "one of line, arc"),
    ({"tapes": [{**TAPE, "width": "wide"}]}, "tapes[0].width", "must be a number"),
    ({"tapes": [{**TAPE, "colour": [1, 2]}]}, "tapes[0].colour", "needs 3 numbers"),
    ({"tapes": [{**TAPE, "gaps": [[1.0, 0.5]]}]}, "tapes[0].gaps[0]", "s_end > s_start"),
    ({"tapes": [{**TAPE, "wear": 2}]}, "tapes[0].wear", "<= 1"),
    ({"tapes": [{"type": "svg", "d": "M 0 0 Q 1"}]}, "tapes[0].d", "needs 4 numbers"),
    ({"tapes": [{"type": "pieces", "start": [0, 0, 0], "pieces": [{"turn": 1}]}]},
     "tapes[0].pieces[0]", "exactly one of straight, arc, clothoid"),
    ({"tapes": [{"type": "csv", "file": "nowhere.csv"}]}, "tapes[0].file", "file not found"),
    (world(floor={"type": "marble"}), "floor.type", "one of uniform, wood"),
    (world(floor={"type": "wood", "contrast": 3}), "floor.contrast", "unknown key"),
    (world(floor={"type": "image"}), "floor.file", "missing"),
    (world(lighting={"shadows": [{"polygon": [[0, 0], [1, 0]]}]}),
     "lighting.shadows[0].polygon", "at least 3"),
    (world(camera_effects={"distortion": [0.1, 0.0]}), "camera_effects.distortion",
     "needs 0 or 4 or 5"),
    (world(robots=[]), "robots", "at least one robot"),
    (world(robots=[{"x": 0, "y": 0}, {"name": "robot1", "x": 1, "y": 0}]), "robots",
     "appears twice"),
    (world(robots=[{"name": "robot 1", "x": 0, "y": 0}]), "robots[0].name", "ROS name"),
    (world(robots=[{"name": "r", "y": 0}]), "robots[0].x", "missing"),
    (world(params_file="missing.yaml"), "params_file", "file not found"),
])
def test_a_bad_field_is_one_line_naming_file_key_and_reason(tmp_path, document, key, words):
    file = tmp_path / "bad.yaml"
    file.write_text(yaml.safe_dump(document), encoding="utf-8")
    with pytest.raises(WorldError) as caught:
        load_world(file)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{file}: {key}: "), message
    assert words in message, message


def test_unreadable_and_malformed_files_are_one_line(tmp_path):
    with pytest.raises(WorldError, match="cannot read the world file"):
        load_world(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("tapes: [\n", encoding="utf-8")
    with pytest.raises(WorldError, match=r"bad.yaml: line \d+: not valid YAML"):
        load_world(bad)


def test_csv_polylines_with_a_radius_column_and_svg_tapes(tmp_path):
    (tmp_path / "track.csv").write_text("x,y,radius\n0,0,0\n3,0,0.5\n3,3,0.8\n0,3,0\n",
                                        encoding="utf-8")
    w = parse_world({"tapes": [{"type": "csv", "file": "track.csv"},
                               {"type": "svg", "d": "M 0 -4 h 2 a 1 1 0 0 1 0 2", "scale": 1.0}]},
                    str(tmp_path / "w.yaml"))
    radii = sorted({round(1.0 / abs(g.kappa), 6) for g in w.tapes[0].path.segments if g.kappa})
    assert radii == [0.5, 0.8]
    arc = [g for g in w.tapes[1].path.segments if g.kappa]
    assert arc and arc[0].kappa == pytest.approx(-1.0)  # SVG's clockwise sweep, y flipped


def test_world_file_parameter_overrides_and_names_itself_when_bad(tmp_path):
    cfg = PARAMETERS.build({"world_file": str(REPO / "config" / "worlds" / "scurve.yaml"),
                            "start_x": 9.0})
    assert cfg.start.x == pytest.approx(0.3)  # the world's robot wins over the parameter
    assert cfg.path is cfg.world.main_tape.path and not cfg.path.closed
    bad = tmp_path / "bad.yaml"
    bad.write_text("tapes: [{type: arc, centre: [0, 0], radius: 0}]\n", encoding="utf-8")
    with pytest.raises(ParameterError, match=r"world_file: .*bad.yaml: tapes\[0\].radius: "
                                             "must be > 0"):
        PARAMETERS.build({"world_file": str(bad)})


def test_experiment_refuses_a_bad_world_in_one_line_before_starting(tmp_path, capsys):
    from visionpf_ros.experiment.run import main

    bad = tmp_path / "bad.yaml"
    bad.write_text("tapes: [{type: line, a: 1, b: 0, direction: 2}]\n", encoding="utf-8")
    assert main(["--world", str(bad), "--output", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "tapes[0].direction: must be +1 or -1, got 2" in err
    assert not (tmp_path / "out").exists()  # nothing started


def test_a_world_file_read_again_is_parsed_once_and_an_edit_is_read_anew(tmp_path):
    file = tmp_path / "world.yaml"
    tape = {"type": "waypoints", "points": [[0, 0], [2, 0], [2, 2]], "radius": 0.5}
    file.write_text(yaml.safe_dump({"tapes": [tape]}), encoding="utf-8")
    first = load_world(file)
    assert load_world(file) is first  # immutable: shared, with its path's lookup tables
    tape["radius"] = 0.3
    file.write_text(yaml.safe_dump({"tapes": [tape]}), encoding="utf-8")
    edited = load_world(file)
    assert edited.tapes[0].path.length != first.tapes[0].path.length
    file.write_text("tapes: [\n", encoding="utf-8")
    with pytest.raises(WorldError, match="not valid YAML"):
        load_world(file)
