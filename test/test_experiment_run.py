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
The experiment end to end on a short horizon.

The whole ROS system in lockstep, one bag per case, figures and a metrics table whose numbers
are recomputed here from the bags.
"""
from __future__ import annotations

import csv
import io
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _experiment_helpers import (MCAP_MAGIC, peak_torque_from_bag,  # noqa: E402
                                 read_topic_independently, stop_and_wait)
from _packaging_helpers import source_tree_env  # noqa: E402
from _polling import exited, poll  # noqa: E402

from visionpf_ros.experiment import run as experiment  # noqa: E402
from visionpf_ros.experiment.plots import FIGURES  # noqa: E402

DURATION = 2.5


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str, str]:
    out = tmp_path_factory.mktemp("experiment") / "run"
    capture = pytest.MonkeyPatch()
    stdout, stderr = io.StringIO(), io.StringIO()
    capture.setattr(sys, "stdout", stdout)
    capture.setattr(sys, "stderr", stderr)
    try:
        code = experiment.main(["--duration", str(DURATION), "--output", str(out), "--seed", "3"])
    finally:
        capture.undo()
    assert code == 0, stderr.getvalue()[-3000:]
    return out, stdout.getvalue(), stderr.getvalue()


def mcap_metadata(bag: Path) -> dict[str, dict[str, str]]:
    from mcap.reader import make_reader

    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def metrics_rows(out: Path) -> dict[str, dict[str, str]]:
    return {r["case"]: r for r in csv.DictReader((out / "metrics.csv").open())}


@pytest.mark.slow
def test_outputs_exist(run: tuple[Path, str, str]) -> None:
    out, stdout, stderr = run
    for name in FIGURES.values():
        assert (out / name).stat().st_size > 10_000
    for case in experiment.CASES:
        assert (out / "bags" / case / "metadata.yaml").is_file()
        assert (out / "params" / f"{case}.yaml").is_file()
    assert (out / "metrics.md").read_text().startswith("| case |")
    assert f"Results in {out}" in stdout and "| adaptive |" in stdout
    assert "sim s" in stderr  # the progress bar


@pytest.mark.slow
def test_each_case_ran_the_whole_system_for_the_duration(run: tuple[Path, str, str]) -> None:
    out, _, _ = run
    for case in experiment.CASES:
        bag = out / "bags" / case
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        counts = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in info["topics_with_message_count"]}
        periods = int(DURATION / 0.01)
        assert counts["/wheel_torques"] >= periods - 3  # lockstep: one torque per control period
        assert counts["/line_features"] >= int(DURATION / 0.1)  # the detector answered every image
        # the camera and the detection drawn on it, as image_transport's compressed streams
        for images in ("/camera/image_raw/compressed", "/line_detector/debug_image/compressed"):
            assert counts[images] >= int(DURATION / 0.1), images
            assert next(t["topic_metadata"]["type"] for t in info["topics_with_message_count"]
                        if t["topic_metadata"]["name"] == images) == \
                "sensor_msgs/msg/CompressedImage"
        assert counts["/sim/ground_truth/pose"] >= periods // 2
        # sim time in the bag spans the requested duration
        assert info["duration"]["nanoseconds"] == pytest.approx(DURATION * 1e9, abs=0.05e9)


@pytest.mark.slow
def test_metrics_are_the_bags_numbers(run: tuple[Path, str, str]) -> None:
    out, _, _ = run
    rows = metrics_rows(out)
    assert set(rows) == set(experiment.CASES)
    for case, row in rows.items():
        bag = out / "bags" / case
        assert float(row["peak_torque_nm"]) == pytest.approx(peak_torque_from_bag(bag))
        assert float(row["peak_torque_nm"]) > 0.0
        feats = read_topic_independently(bag, "/sim/ground_truth/line_features")
        t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in feats])
        rho = np.abs([m.point.x for _, m in feats])
        iae = float(np.sum(0.5 * (rho[1:] + rho[:-1]) * np.diff(t)))
        assert float(row["iae_rho_s"]) == pytest.approx(iae, rel=1e-9)
        last_state = read_topic_independently(bag, "/controller/state")[-1][1]
        last = dict(zip(last_state.name, last_state.position))
        for name in ("gamma", "q1", "q2", "q3", "q4"):
            assert float(row[name]) == pytest.approx(last[name])


@pytest.mark.slow
def test_a_bag_recorded_under_a_namespace_gives_the_same_run(
        run: tuple[Path, str, str], tmp_path: Path) -> None:
    """The experiment's bag written again with every topic under /robot1, then read back."""
    from visionpf_ros import topics
    from visionpf_ros.experiment.bagdata import TOPICS, load_run
    from visionpf_ros.recording import BagWriter, read_bag_raw, read_mcap_metadata

    out, _, _ = run
    original = out / "bags" / "adaptive"
    namespaced = tmp_path / "robot1_bag"
    registered = set()
    with BagWriter(namespaced) as writer:
        for name, record in read_mcap_metadata(original).items():
            writer.add_metadata(name, record)
        for item in read_bag_raw(original, topics=[topics.absolute(t) for t in TOPICS]):
            topic = "/robot1" + item.topic
            if topic not in registered:
                writer.add_topic(topic, item.type_name)
                registered.add(topic)
            writer.write(topic, item.data, item.log_time_ns)
    expected = load_run(original)
    for namespace in ("robot1", "/robot1", "/robot1/"):
        found = load_run(namespaced, namespace=namespace)
        for series in ("pose", "true_features", "features", "state", "torques"):
            want, got = getattr(expected, series), getattr(found, series)
            assert len(want) > 0 and np.array_equal(got.t, want.t), series
            assert all(np.array_equal(got[k], want[k], equal_nan=True) for k in want.values)
        assert found.name == expected.name == "adaptive"
    assert len(load_run(namespaced).true_features) == 0  # the root namespace holds nothing


@pytest.mark.slow
def test_cases_use_their_estimates(run: tuple[Path, str, str]) -> None:
    rows = metrics_rows(run[0])
    exact = {n: float(rows["exact"][n]) for n in ("gamma", "q1", "q2", "q3", "q4")}
    assert exact == pytest.approx({"gamma": 1.0, "q1": 0.5, "q2": 0.5, "q3": 0.2, "q4": 2.5})
    off = {n: float(rows["nonadaptive"][n]) for n in exact}  # 50 % off, never adapted
    assert off == pytest.approx({"gamma": 0.5, "q1": 0.25, "q2": 0.125, "q3": 0.2, "q4": 1.25})
    adaptive = {n: float(rows["adaptive"][n]) for n in exact}
    assert any(not math.isclose(adaptive[n], off[n], rel_tol=1e-3) for n in exact)  # it adapted


@pytest.mark.slow
def test_run_metadata_in_the_bags(run: tuple[Path, str, str]) -> None:
    out, _, _ = run
    for case, spec in experiment.CASES.items():
        meta = mcap_metadata(out / "bags" / case)
        runmeta = meta["visionpf_ros.run"]
        assert runmeta["seed"] == "3"
        params = yaml.safe_load(runmeta["parameters_yaml"])
        assert params["/**/controller"]["ros__parameters"]["mode"] == spec.controller["mode"]
        assert params["/**/controller"]["ros__parameters"]["mass"] == spec.controller["mass"]
        assert params["/**/sim_node"]["ros__parameters"]["timing_mode"] == "lockstep"
        assert params["/**/sim_node"]["ros__parameters"]["seed"] == 3
        assert meta["visionpf_ros.experiment"]["case"] == case
        assert float(meta["visionpf_ros.experiment"]["true_q4"]) == pytest.approx(2.5)


@pytest.mark.slow
def test_plot_command_on_an_experiment_bag(run: tuple[Path, str, str], tmp_path: Path) -> None:
    from visionpf_ros.experiment import plots

    bag = run[0] / "bags" / "adaptive"
    assert plots.main([str(bag), "-o", str(tmp_path), "--no-metrics"]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(FIGURES.values())


@pytest.mark.parametrize("bad, reason", [
    (["--duration", "0"], "--duration must be a positive number"),
    (["--vd", "-1"], "--vd must be a positive speed"),
    (["--cases", "nope"], "unknown case(s) ['nope']"),
    (["--seed", "-2"], "--seed must be >= 0"),
])
def test_bad_options(bad: list[str], reason: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit, match="^2$"):  # argparse's usage error
        experiment.main(bad)
    assert reason in capsys.readouterr().err


def test_cases_file(tmp_path: Path) -> None:
    assert list(experiment.CASES) == ["nonadaptive", "adaptive", "exact"]
    assert experiment.CASES["nonadaptive"].controller == {"mode": "dynamic", "mass": 5.0,
                                                          "inertia": 0.5, "gamma": 0.5}
    assert experiment.CASES["adaptive"].controller["mode"] == "adaptive"
    assert experiment.CASES["exact"].controller == {"mode": "dynamic", "mass": 10.0,
                                                    "inertia": 1.0, "gamma": 1.0}
    good = tmp_path / "cases.yaml"
    good.write_text("cases:\n  slow:\n    overrides:\n      controller: {v_d: 0.2}\n"
                    "      sim_node: {noise_sigma: 0.0}\n")
    (case,) = experiment.load_cases(good).values()
    tree = experiment.case_tree({"controller": {"v_d": 0.5, "mode": "adaptive"}}, case,
                                tmp_path / "bag", 2.0, 4, None)
    assert tree["controller"] == {"v_d": 0.2, "mode": "adaptive"}  # the base's section
    # a node the base has no section for gets one that applies under any namespace
    assert tree["/**/sim_node"] == {"noise_sigma": 0.0, "timing_mode": "lockstep",
                                    "duration": 2.0, "seed": 4}
    assert tree["/**/recorder"]["bag_dir"] == str(tmp_path / "bag")
    for text, reason in (
            ("cases: {}\n", "expected a non-empty 'cases:' mapping"),
            ("cases:\n  a:\n    overrides: {controller: 3}\n", "overrides must map node names"),
            ("cases:\n  a:\n    overrides: {controller: {mass: {x: 1}}}\n",
             "case a: controller: parameter mass"),
            ("cases:\n  a/b: {}\n", "case name 'a/b' is not a folder name"),
            ("nothing: 1\n", "expected a non-empty 'cases:' mapping")):
        good.write_text(text)
        with pytest.raises(ValueError, match=re.escape(reason)):
            experiment.load_cases(good)


def test_bad_cases_file_is_a_usage_error(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "cases.yaml"
    bad.write_text("nothing: 1\n")
    with pytest.raises(SystemExit, match="^2$"):
        experiment.main(["--cases-file", str(bad)])
    assert "(give one with --cases-file)" in capsys.readouterr().err


@pytest.mark.slow
def test_runs_in_a_private_domain_unless_one_is_given(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """
    Without ROS_DOMAIN_ID the experiment claims a free domain (the test sessions' lock files).

    So concurrent runs on one machine never hear each other: with all but one domain held by
    others, it runs on that one.
    """
    import fcntl
    import tempfile

    from visionpf_ros.bringup.domains import DOMAINS, domain_lock_path

    free = 37
    held = [open(domain_lock_path(d, tmp_path), "w") for d in DOMAINS if d != free]
    for handle in held:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.delenv("ROS_DOMAIN_ID")
    try:
        code = experiment.main(["--duration", "0.3", "--cases", "exact", "--no-images",
                                "--no-progress", "--output", str(tmp_path / "run")])
    finally:
        for handle in held:
            handle.close()
    assert code == 0
    assert "private ROS domain 37" in capsys.readouterr().err
    assert metrics_rows(tmp_path / "run")["exact"]["peak_torque_nm"] != "nan"


@pytest.mark.slow
def test_ctrl_c_leaves_finished_bags(tmp_path: Path) -> None:
    import signal
    import subprocess

    out = tmp_path / "run"
    env = source_tree_env()
    proc = subprocess.Popen([sys.executable, "-m", "visionpf_ros.experiment", "--duration", "60",
                             "--cases", "adaptive", "--no-images", "--output", str(out)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        mcap = out / "bags" / "adaptive" / "adaptive_0.mcap"

        def torques_on_disk() -> int:  # the recorder rewrites metadata.yaml as chunks land
            try:
                info = yaml.safe_load((mcap.parent / "metadata.yaml").read_text())
                topics = info["rosbag2_bagfile_information"]["topics_with_message_count"]
            except (OSError, TypeError, KeyError, yaml.YAMLError):
                return 0
            return sum(t["message_count"] for t in topics
                       if t["topic_metadata"]["name"] == "/wheel_torques")

        poll(lambda: torques_on_disk() >= 100, 60, period=0.2, abort=exited(proc))
    finally:
        err = stop_and_wait(proc, signal.SIGINT, 30)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted" in err
    assert mcap.read_bytes()[-8:] == MCAP_MAGIC  # the recorder finished the file
    from visionpf_ros.experiment.bagdata import load_run
    assert len(load_run(mcap.parent).torques) > 100
