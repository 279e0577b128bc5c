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
Sweep files: invalid entries are rejected naming their field; runs are reproducible.

Every invalid entry is rejected before any run; every run is reproducible from its seed
alone; factors reach the parameters they describe.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from _sweep_helpers import write_spec
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.sweep import cli
from visionpf_ros.sweep.spec import SpecError, load_spec, node_values, parse_spec

BASE = {"runs": 3, "laws": ["nonadaptive", "adaptive"]}
PAPER_SIM = {"mass": 10.0, "inertia": 1.0, "camera_height": 1.0, "line_a": 1.0, "line_b": 0.0,
             "line_direction": 1, "start_x": 0.0, "start_y": -2.0, "start_yaw": 0.0}


def spec(**fields):
    return parse_spec({**BASE, **fields})


@pytest.mark.parametrize("fields, field_name, match", [
    ({"factors": {"masss_ratio": {"uniform": [1, 2]}}}, "factors.masss_ratio", "unknown factor"),
    ({"factors": {"mass_ratio": {"uniform": [2.0, 1.0]}}}, "factors.mass_ratio.uniform",
     "empty range"),
    ({"factors": {"v_d": {"uniform": [1.0, 1.0]}}}, "factors.v_d.uniform", "empty range"),
    ({"factors": {"k": {"choice": []}}}, "factors.k.choice", "empty choice"),
    ({"factors": {"gamma_ratio": {"loguniform": [0.0, 3.0]}}}, "factors.gamma_ratio.loguniform",
     "low > 0"),
    ({"factors": {"mass_ratio": {"normal": [1, 2]}}}, "factors.mass_ratio.normal",
     "unknown distribution"),
    ({"factors": {"start_side": {"choice": ["left", "up"]}}}, "factors.start_side.choice",
     "left or right"),
    ({"factors": {"bogus_node.mass": 1.0}}, "factors.bogus_node.mass", "unknown factor"),
    ({"runs": -5}, "runs", "positive number"),
    ({"runs": 0}, "runs", "positive number"),
    ({"runs": 2.5}, "runs", "integer"),
    ({"laws": ["adaptive", "magic"]}, "laws[1]", "unknown law 'magic'"),
    ({"laws": []}, "laws", "non-empty"),
    ({"duration": -1.0}, "duration", "> 0"),
    ({"fidelity": "gazebo"}, "fidelity", "one of core, ros"),
    ({"seed": -1}, "seed", r"\[0, "),
    ({"sedd": 1}, "sedd", "unknown field"),
])
def test_invalid_entries_name_their_field(fields, field_name, match) -> None:
    with pytest.raises(SpecError, match=match) as info:
        spec(**fields)
    assert info.value.field == field_name
    assert str(info.value).startswith(f"{field_name}: ")


def test_cli_rejects_a_bad_file_before_any_run(tmp_path: Path, capsys) -> None:
    path = write_spec(tmp_path, laws=["adaptive", "telepathic"])
    output = tmp_path / "out"
    assert cli.main(["run", str(path), "--output", str(output)]) == 2
    err = capsys.readouterr().err
    assert "laws[1]: unknown law 'telepathic'" in err
    assert not output.exists()  # nothing started, nothing written


def test_cli_rejects_a_negative_count_override(tmp_path: Path, capsys) -> None:
    path = write_spec(tmp_path)
    assert cli.main(["run", str(path), "--runs", "-3", "--output", str(tmp_path / "o")]) == 2
    assert "runs: must be a positive number of seeds, got -3" in capsys.readouterr().err


def test_a_file_that_is_not_utf8_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes(write_spec(tmp_path).read_bytes() + "# caf\xe9\n".encode("latin-1"))
    assert cli.main(["run", str(path), "--output", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not UTF-8 text" in err and "Traceback" not in err, err


def test_a_bad_waypoint_list_in_the_parameter_file_names_that_file(tmp_path: Path) -> None:
    params = tmp_path / "odd.yaml"
    params.write_text("/**/sim_node:\n  ros__parameters:\n    path_type: waypoints\n"
                      "    path_waypoints: [-2.5, -1.0, 2.5, -1.0, 2.5]\n")
    path = write_spec(tmp_path, params_file=str(params))
    with pytest.raises(SpecError, match="path_waypoints needs x, y pairs") as info:
        cli.build_jobs(load_spec(path))
    assert info.value.field == "params_file"


def test_parameters_a_node_would_refuse_are_rejected_before_any_run(tmp_path: Path) -> None:
    # k_theta must be > 0 for the controller: the error names the run and the parameter
    path = write_spec(tmp_path, factors={"controller.k_theta": {"value": -1.0}})
    with pytest.raises(SpecError, match=r"run s0000000_nonadaptive .*k_theta") as info:
        cli.build_jobs(load_spec(path))
    assert info.value.field == "factors"
    path = write_spec(tmp_path, factors={"sim_node.no_such_parameter": {"value": 1.0}})
    with pytest.raises(SpecError, match="sim_node.no_such_parameter: unknown parameter"):
        cli.build_jobs(load_spec(path))


def test_each_run_is_reproducible_from_its_seed_alone() -> None:
    a = spec(factors={"mass_ratio": {"loguniform": [0.3, 3.0]},
                      "start_heading": {"uniform": [-3.0, 3.0]}})
    # another factor, another order, another base seed and count: the same draws per seed
    b = spec(seed=5, runs=100, factors={"v_d": {"uniform": [0.25, 2.0]},
                                        "start_heading": {"uniform": [-3.0, 3.0]},
                                        "mass_ratio": {"loguniform": [0.3, 3.0]}})
    for seed in (5, 6, 7):
        da, db = a.draw(seed), b.draw(seed)
        assert da["mass_ratio"] == db["mass_ratio"] and da["start_heading"] == db["start_heading"]
    assert a.draw(5) != a.draw(6)
    ratios = [a.draw(s)["mass_ratio"] for s in range(200)]
    assert 0.3 <= min(ratios) and max(ratios) <= 3.0


def test_paired_by_default_and_unpaired_cycles_the_laws() -> None:
    paired = spec()
    assert paired.paired and paired.total_runs == 6
    assert set(paired.task(0, PAPER_SIM).overrides) == {"nonadaptive", "adaptive"}
    unpaired = spec(paired=False)
    assert unpaired.total_runs == 3
    assert [list(unpaired.task(s, PAPER_SIM).overrides) for s in range(3)] == \
        [["nonadaptive"], ["adaptive"], ["nonadaptive"]]


def test_factors_reach_the_parameters() -> None:
    s = spec(laws=["nonadaptive", "adaptive", "exact"], factors={
        "mass_ratio": {"value": 2.0}, "inertia_ratio": {"value": 0.5},
        "gamma_ratio": {"value": 3.0}, "start_side": {"value": "left"},
        "start_distance": {"value": 1.5}, "start_heading": {"value": 0.25},
        "v_d": {"value": 1.5}, "k": {"value": 2.0}, "lambda": {"value": 5.0},
        "image_noise": {"value": 7.0}, "camera_yaw_error": {"value": 0.05}})
    task = s.task(11, PAPER_SIM)
    sim = task.overrides["adaptive"]["sim_node"]
    ctrl = task.overrides["adaptive"]["controller"]
    assert (ctrl["mode"], ctrl["mass"], ctrl["inertia"], ctrl["gamma"]) == \
        ("adaptive", 20.0, 0.5, 3.0)
    assert task.overrides["nonadaptive"]["controller"]["mode"] == "dynamic"
    exact = task.overrides["exact"]["controller"]
    assert (exact["mode"], exact["mass"], exact["inertia"], exact["gamma"]) == \
        ("dynamic", 10.0, 1.0, 1.0)
    assert ctrl["k_theta"] == ctrl["k_w"] == ctrl["k_v"] == 2.0 and ctrl["lambda_q4"] == 5.0
    assert ctrl["v_d"] == 1.5
    assert (sim["noise_sigma"], sim["camera_beta"], sim["seed"], sim["timing_mode"]) == \
        (7.0, 0.05, 11, "lockstep")
    # 1.5 m left of y = x (travelled towards +x), heading 0.25 rad from the line's
    signed = (sim["start_y"] - sim["start_x"]) / math.sqrt(2.0)
    assert signed == pytest.approx(1.5)
    assert sim["start_yaw"] == pytest.approx(math.pi / 4 + 0.25)
    # the right side (the paper's) by default; no start factor keeps the file's start
    right = spec(factors={"start_distance": {"value": 1.0}}).task(0, PAPER_SIM)
    sim = right.overrides["adaptive"]["sim_node"]
    assert (sim["start_y"] - sim["start_x"]) / math.sqrt(2.0) == pytest.approx(-1.0)
    assert "start_x" not in spec().task(0, PAPER_SIM).overrides["adaptive"]["sim_node"]


def test_the_truth_is_built_through_the_simulators_specs() -> None:
    # what the sim section leaves out is the specs' default (the paper's robot and camera)
    exact = spec(laws=["exact"]).task(0, {}).overrides["exact"]["controller"]
    assert (exact["mass"], exact["inertia"], exact["gamma"]) == (10.0, 1.0, 1.0)
    exact = spec(laws=["exact"]).task(0, {"camera_height": 0.5}).overrides["exact"]
    assert exact["controller"]["gamma"] == 2.0
    # a bad value in the file's sim section is one line naming the field
    with pytest.raises(SpecError, match=r"params_file: sim_node.camera_height: must be in"):
        spec().task(0, {**PAPER_SIM, "camera_height": -1.0})


def test_the_documented_example_is_valid() -> None:
    example = load_spec(Path(__file__).resolve().parent.parent / "config" / "sweep.yaml")
    assert example.laws == ("nonadaptive", "adaptive") and example.paired
    assert example.runs == 500 and example.fidelity == "core"
    _, jobs = cli.build_jobs(parse_spec({**example.as_yaml(), "runs": 3}, example.source))
    assert [j.seed for j in jobs] == [0, 1, 2]


def test_docs_tables_are_the_generated_ones() -> None:
    from visionpf_ros.sweep.spec import factors_markdown, laws_markdown

    doc_path = Path(__file__).resolve().parent.parent / "docs" / "sweep.md"
    doc = doc_path.read_text(encoding="utf-8")
    assert factors_markdown() in doc
    assert laws_markdown() in doc


CONFIG = Path(__file__).resolve().parent.parent / "config"


def test_a_tilted_mount_factor_needs_a_ground_projecting_detector(tmp_path: Path) -> None:
    path = write_spec(tmp_path, factors={"camera_pitch": {"uniform": [0.5, 0.9]}})
    with pytest.raises(SpecError, match="factors.camera_pitch: a tilted mount needs"):
        cli.build_jobs(load_spec(path))
    tilted = write_spec(tmp_path, name="tilted", laws=["adaptive", "exact"],
                        params_file=str(CONFIG / "tilted.yaml"),
                        factors={"camera_pitch": {"value": 0.75},
                                 "camera_pitch_error": {"value": 0.02},
                                 "gamma_ratio": {"value": 2.0}})
    (job,) = cli.build_jobs(load_spec(tilted))[1][:1]
    adaptive, exact = ({node: node_values(job.trees[law], node) for node in SYSTEM.closed_loop}
                       for law in ("adaptive", "exact"))
    # the detector is told the mount; the camera is 0.02 rad off it
    assert adaptive["line_detector"]["camera_pitch"] == 0.75
    assert adaptive["sim_node"]["camera_pitch"] == pytest.approx(0.77)
    assert "camera_pitch" not in adaptive["controller"]  # not the controller's parameter
    # the laws see the virtual downward camera: gamma's truth is 1 / virtual_camera_height
    h_v = adaptive["sim_node"]["virtual_camera_height"]
    assert h_v != adaptive["sim_node"]["camera_height"]
    assert adaptive["controller"]["gamma"] == pytest.approx(2.0 / h_v)
    assert exact["controller"]["gamma"] == pytest.approx(1.0 / h_v)


@pytest.mark.slow
def test_start_factors_follow_a_curved_path(tmp_path: Path) -> None:
    from visionpf_ros.core.geometry.path import path_from_parameters

    path = write_spec(tmp_path, runs=20, laws=["adaptive"], params_file=str(CONFIG / "track.yaml"),
                      factors={"start_side": {"choice": ["left", "right"]},
                               "start_distance": {"uniform": [0.1, 0.6]},
                               "start_heading": {"uniform": [-0.5, 0.5]}})
    for job in cli.build_jobs(load_spec(path))[1]:
        sim = node_values(job.trees["adaptive"], "sim_node")
        near = path_from_parameters(sim).nearest(sim["start_x"], sim["start_y"])
        # at start_distance on start_side of the oval (the path is left of a start on the
        # right), yawed start_heading from the tape's direction of travel there
        side = 1.0 if job.factors["start_side"] == "left" else -1.0
        assert -near.distance == pytest.approx(side * job.factors["start_distance"], abs=1e-9)
        assert sim["start_yaw"] - near.heading == pytest.approx(job.factors["start_heading"],
                                                                abs=1e-9)


@pytest.mark.parametrize("name", ["sweep_tilted.yaml", "sweep_track.yaml"])
def test_the_tilted_and_track_examples_are_valid(name: str) -> None:
    example = load_spec(CONFIG / name)
    _, jobs = cli.build_jobs(parse_spec({**example.as_yaml(), "runs": 3}, example.source))
    assert [j.seed for j in jobs] == [0, 1, 2] and example.laws == ("nonadaptive", "adaptive")
