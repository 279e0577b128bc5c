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

"""Bring-up of the whole system: in one process (one executor) and as one process per node."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from _packaging_helpers import source_tree_env
from _polling import exited, poll
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.domains import claim_ros_domain
from visionpf_ros.bringup.system import ALL_NODES, InProcessSystem, default_params_file

REPO = Path(__file__).resolve().parent.parent


def bag_counts(bag_dir: Path) -> dict[str, int]:
    """Per-topic message counts from the bag's metadata.yaml (rosbag2 layout)."""
    try:
        text = (bag_dir / "metadata.yaml").read_text()
        info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return {}
    return {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]}


def overlay(tmp_path: Path, overrides: dict) -> Path:
    """Write a parameter file with ``overrides``, read after config/paper.yaml."""
    return paramfile.write_parameter_file(tmp_path / "overlay.yaml",
                                          paramfile.merge_trees({}, overrides))


@pytest.mark.slow
def test_in_process_runs_the_loop_and_stops_cleanly(tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    files = [default_params_file(), overlay(tmp_path, {
        "sim_node": {"timing_mode": "lockstep", "duration": 0.5},
        "recorder": {"bag_dir": str(bag_dir)},
    })]
    domain, lock = claim_ros_domain()  # a domain of its own, as the experiment uses
    with lock, InProcessSystem(files, log_level="warn", domain_id=domain) as system:
        assert system.context.get_domain_id() == domain
        assert set(system.nodes) == set(ALL_NODES)
        assert len(system.executor.get_nodes()) == len(ALL_NODES)
        sim = system.nodes["sim_node"]
        assert not sim.finished_future.done()
        # as the experiment spins: the executor's own loop until the simulator finishes
        assert system.spin_until(lambda: sim.finished, timeout=60.0, wake=sim.finished_future)
        assert sim.finished_future.done()
        assert sim.sim_time_ns == 500_000_000
        assert sim.torque_messages >= 45  # the controller closed the loop every period
        context = system.context
    assert not context.ok()  # the context is shut down on exit
    counts = bag_counts(bag_dir)  # the recorder finished its bag when it was destroyed
    assert counts["/wheel_torques"] >= 45 and counts["/line_features"] >= 5
    assert counts["/sim/ground_truth/pose"] >= 25
    assert counts["/visualizer/markers/world"] >= 3  # the visualizer, every 0.1 s of sim time


def test_in_process_nodes_take_the_clock_once_and_all_follow_it(tmp_path: Path) -> None:
    """One time source's /clock subscription sets every sim-time node's clock."""
    files = [default_params_file(), overlay(tmp_path, {
        "sim_node": {"timing_mode": "lockstep", "duration": 0.5},
        "recorder": {"bag_dir": str(tmp_path / "bag")},
    })]
    domain, lock = claim_ros_domain()
    with lock, InProcessSystem(files, log_level="warn", domain_id=domain) as system:
        sim = system.nodes["sim_node"]
        sim_timed = [n for n in system.nodes.values()
                     if n.get_parameter("use_sim_time").value]
        assert len(sim_timed) >= 3
        # no node takes /clock twice (before: its time source's and its own, recorder and
        # controller), and the visualizer, which only needs the time, not at all
        takers = [i.node_name for i in sim.get_subscriptions_info_by_topic("/clock")]
        assert len(takers) == len(set(takers)) and "visualizer" not in takers, takers
        assert len(takers) <= len(sim_timed)
        assert system.spin_until(lambda: sim.finished, timeout=60.0)
        assert sim.sim_time_ns == 500_000_000

        def clocks() -> set[int]:
            return {n.get_clock().now().nanoseconds for n in sim_timed}
        # every node at the sim's last /clock (the time of the last step, 10 ms before its end)
        assert system.spin_until(lambda: clocks() == {490_000_000}, timeout=10.0), clocks()


def test_in_process_failure_destroys_what_was_built(tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    files = [default_params_file(), overlay(tmp_path, {
        "sim_node": {"use_sim_time": True},  # the sim refuses this: it owns /clock
        "recorder": {"bag_dir": str(bag_dir)},
    })]
    with pytest.raises(ValueError, match="use_sim_time"):
        InProcessSystem(files, names=["recorder", "sim_node"])
    # The recorder made before the failure was destroyed, which finished its bag.
    assert (bag_dir / "bag_0.mcap").read_bytes()[-8:] == b"\x89MCAP0\r\n"


def test_in_process_lockstep_starts_once_the_recorder_matched_every_publisher(
        tmp_path: Path) -> None:
    """Nothing of the start is missing from the bag: the first image and odometry are there."""
    from visionpf_ros.recording.bag_reader import read_bag

    bag_dir = tmp_path / "bag"
    files = [default_params_file(), overlay(tmp_path, {
        "sim_node": {"timing_mode": "lockstep", "duration": 0.3},
        "recorder": {"bag_dir": str(bag_dir)},
    })]
    with InProcessSystem(files, log_level="warn") as system:
        sim, recorder = system.nodes["sim_node"], system.nodes["recorder"]
        assert system.spin_until(lambda: sim.finished, timeout=60.0)
        assert recorder.unmatched_publishers() == []
        system.spin_until(lambda: False, timeout=0.3)  # the last messages reach the bag
    first: dict[str, int] = {}
    # the recorder stores the camera as image_transport's compressed stream (image_format png)
    for m in read_bag(bag_dir, topics=["/camera/image_raw/compressed", "/odom",
                                       "/sim/ground_truth/pose"]):
        stamp = m.msg.header.stamp.sec * 1_000_000_000 + m.msg.header.stamp.nanosec
        first[m.topic] = min(first.get(m.topic, stamp), stamp)
    assert first == {"/camera/image_raw/compressed": 0, "/odom": 0, "/sim/ground_truth/pose": 0}


def bringup(args: list[str], tmp_path: Path) -> subprocess.Popen:
    env = source_tree_env()
    return subprocess.Popen([sys.executable, "-m", "visionpf_ros.bringup.system", *args],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["--processes", "--in-process"])
def test_bringup_command_stops_on_sigint(mode: str, tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    args = [mode, "--bag-dir", str(bag_dir), "--set", "sim_node.timing_mode=lockstep",
            "--log-level", "warn"]
    if mode == "--processes":
        args += ["--log-dir", str(tmp_path / "logs")]
    proc = bringup(args, tmp_path)
    try:
        # Messages crossing between the nodes reach the recorder's bag: the system runs.
        running = poll(lambda: bag_counts(bag_dir).get("/wheel_torques", 0) > 20, 90.0,
                       period=0.2, abort=exited(proc))
        ended = proc.communicate(timeout=30)[0] if proc.poll() is not None else ""
        assert running, f"no torques recorded; output:\n{ended}"
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=45)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    logs = ""
    if mode == "--processes":
        logs = "\n".join(f"--- {p.name}\n{p.read_text()[-2000:]}"
                         for p in (tmp_path / "logs").iterdir())
    assert proc.returncode == 0, out + logs
    assert "bringup: stopped" in out
    counts = bag_counts(bag_dir)
    assert counts["/wheel_torques"] > 20 and counts["/controller/state"] > 20
    assert (bag_dir / "bag_0.mcap").read_bytes()[-8:] == b"\x89MCAP0\r\n"  # finished file
    if mode == "--processes":
        assert {p.name for p in (tmp_path / "logs").iterdir()} == {f"{n}.log" for n in ALL_NODES}
        pids = [int(m) for m in re.findall(r"\(pid (\d+)\)", out)]
        assert len(pids) == len(ALL_NODES)
        for pid in pids:  # no child outlives the bring-up
            with pytest.raises(ProcessLookupError, match="No such process"):
                os.kill(pid, 0)
