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

"""Helpers for the experiment/bring-up tests: synthetic bags and independent bag reading."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def write_synthetic_bag(bag_dir: Path, case: str, duration: float = 4.0, settle_rate: float = 1.5,
                        torque_amplitude: float = 3.0, metadata: dict | None = None,
                        torque_log_offset_ns: int = 0) -> None:
    """
    Write a bag with the topics metrics and plots read, from an analytic trajectory.

    rho, theta decay as exp(-settle_rate t) from (0.6, 0.8); torques are sinusoids; the
    estimates move linearly from half to the paper's true values. Stamps are sim times;
    ``torque_log_offset_ns`` puts /wheel_torques' log times on another clock.
    """
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PointStamped, PoseStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from visionpf_ros.core.control.controller import STATE_FIELDS
    from visionpf_ros.recording import BagWriter, default_run_metadata

    meta = default_run_metadata(parameters_yaml="controller: {}\n", seed=7,
                                extra={"case": case, **(metadata or {})})
    truth = {"gamma": 1.0, "q1": 0.5, "q2": 0.5, "q3": 0.2, "q4": 2.5}
    t0_ns = 0
    with BagWriter(bag_dir, metadata=meta) as writer:
        writer.add_topic("/sim/ground_truth/pose", "geometry_msgs/msg/PoseStamped")
        writer.add_topic("/sim/ground_truth/line_features", "geometry_msgs/msg/PointStamped")
        writer.add_topic("/controller/state", "sensor_msgs/msg/JointState")
        writer.add_topic("/wheel_torques", "std_msgs/msg/Float64MultiArray")
        steps = int(round(duration / 0.01))
        for k in range(steps + 1):
            t_ns = t0_ns + k * 10_000_000
            t = k * 0.01
            stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
            decay = math.exp(-settle_rate * t)
            if k % 2 == 0:
                pose = PoseStamped()
                pose.header.stamp = stamp
                pose.header.frame_id = "world"
                pose.pose.position.x = 0.5 * t
                pose.pose.position.y = -2.0 * decay + 0.5 * t
                pose.pose.orientation.z = math.sin(0.25 * decay)
                pose.pose.orientation.w = math.cos(0.25 * decay)
                writer.write("/sim/ground_truth/pose", serialize_message(pose), t_ns)
            if k % 10 == 0:
                feat = PointStamped()
                feat.header.stamp = stamp
                feat.header.frame_id = "camera_optical_frame"
                feat.point.x = 0.6 * decay
                feat.point.y = 0.8 * decay
                feat.point.z = 1.0
                writer.write("/sim/ground_truth/line_features", serialize_message(feat), t_ns)
            frac = min(1.0, t / duration)
            state = JointState()
            state.header.stamp = stamp
            values = dict.fromkeys(STATE_FIELDS, 0.0)
            values.update({n: v * (0.5 + 0.5 * frac) for n, v in truth.items()})
            tau_l = torque_amplitude * math.sin(2.0 * t)
            tau_r = torque_amplitude * math.cos(3.0 * t)
            values.update(rho=0.6 * decay, theta=0.8 * decay, tau_left=tau_l, tau_right=tau_r)
            state.name = list(values)
            state.position = [float(v) for v in values.values()]
            writer.write("/controller/state", serialize_message(state), t_ns)
            torques = Float64MultiArray(data=[tau_l, tau_r])
            writer.write("/wheel_torques", serialize_message(torques), t_ns + torque_log_offset_ns)


def read_topic_independently(bag_dir: Path, topic: str) -> list[tuple[int, object]]:
    """
    Return (log_time_ns, decoded message) of one topic.

    Read with mcap + mcap_ros2 directly, not through visionpf_ros.recording.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_path,) = sorted(Path(bag_dir).glob("*.mcap"))
    out = []
    with open(mcap_path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, _channel, message, decoded in reader.iter_decoded_messages(topics=[topic]):
            out.append((message.log_time, decoded))
    return out


def peak_torque_from_bag(bag_dir: Path) -> float:
    values = [abs(v) for _, msg in read_topic_independently(bag_dir, "/wheel_torques")
              for v in msg.data]
    return float(np.max(values))


MCAP_MAGIC = b"\x89MCAP0\r\n"   # the last 8 bytes of a finished MCAP file


def stop_and_wait(proc, signum: int, timeout: float) -> str:
    """Send ``signum`` to a process, wait for it (killed past ``timeout``); return its stderr."""
    err = ""
    try:
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            _, err = proc.communicate()
    return err
