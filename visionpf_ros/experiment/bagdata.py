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
Time series of one recorded run, read back from its bag (visionpf_ros.recording's reader).

Only the recorded messages are used: metrics and figures never see the live system.
Times are sim seconds from the first stamped message of the run (header stamps where the
message has one, the bag's log time for ``/wheel_torques``, which has no header; that is sim
time when the recorder runs with ``use_sim_time``, and is re-aligned otherwise).
Topics are the package's relative names (``visionpf_ros.topics``), resolved in the namespace
the system ran in (``load_run(bag, namespace="/robot1")``).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from visionpf_ros import topics
from visionpf_ros.core.run_metrics import RunSeries, Series
from visionpf_ros.recording import RUN_METADATA_NAME, read_bag, read_mcap_metadata

EXPERIMENT_METADATA_NAME = "visionpf_ros.experiment"  # written by run.py
# what metrics and plots read (relative names: resolved in the run's namespace)
TOPICS = (topics.GROUND_TRUTH_POSE, topics.GROUND_TRUTH_FEATURES, topics.LINE_FEATURES,
          topics.CONTROLLER_STATE, topics.WHEEL_TORQUES, topics.GROUND_TRUTH_PATH_ERROR)


@dataclass
class RunData(RunSeries):
    """A recorded run: the metrics' series, the detector's features and the bag's records."""

    bag: Path
    metadata: dict[str, str]   # run metadata, updated with the experiment's case record
    features: Series           # rho, theta, confidence as measured by the line detector
    t0_ns: int                 # sim time of t = 0

    @property
    def label(self) -> str:
        """Legend text: the experiment's case description, else the name."""
        label = self.metadata.get("case_label")
        return f"{self.name}: {label}" if label else self.name


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def load_run(bag: str | os.PathLike[str], name: str | None = None,
             namespace: str = "/") -> RunData:
    """
    Read the topics used by metrics and plots from a bag directory (or .mcap file).

    ``namespace``: the one the nodes ran in (the launch file's ``namespace:=``, e.g.
    ``robot1``); the topics are the package's names resolved in it.
    """
    bag = Path(bag)
    wanted = tuple(topics.absolute(t, "/" + namespace.strip("/")) for t in TOPICS)
    pose_topic, true_topic, features_topic, state_topic, torques_topic, error_topic = wanted
    pose: list[tuple[int, float, float, float]] = []
    true_features: list[tuple[int, float, float]] = []
    features: list[tuple[int, float, float, float]] = []
    state_t: list[int] = []
    state_rows: list[dict[str, float]] = []
    torques: list[tuple[int, float, float]] = []
    path_error: list[tuple[int, float, float, float]] = []
    for item in read_bag(bag, topics=wanted):
        msg = item.msg
        if item.topic == pose_topic:
            p = msg.pose.position
            pose.append((_stamp_ns(msg.header), p.x, p.y, _yaw(msg.pose.orientation)))
        elif item.topic == true_topic:
            true_features.append((_stamp_ns(msg.header), msg.point.x, msg.point.y))
        elif item.topic == features_topic:
            features.append((_stamp_ns(msg.header), msg.point.x, msg.point.y, msg.point.z))
        elif item.topic == state_topic:
            state_t.append(_stamp_ns(msg.header))
            state_rows.append(dict(zip(msg.name, (float(v) for v in msg.position))))
        elif item.topic == error_topic:
            p = msg.point
            path_error.append((_stamp_ns(msg.header), p.x, p.y, p.z))
        elif item.topic == torques_topic:
            data = list(msg.data)
            if len(data) >= 2:
                torques.append((item.log_time_ns, float(data[0]), float(data[1])))
    try:
        records = read_mcap_metadata(bag)
    except Exception:  # noqa: BLE001 - a bag without metadata still plots
        records = {}
    metadata = {**records.get(RUN_METADATA_NAME, {}), **records.get(EXPERIMENT_METADATA_NAME, {})}
    starts = [rows[0][0] for rows in (pose, true_features) if rows]
    starts += [state_t[0]] if state_t else []
    t0 = min(starts) if starts else 0

    if torques and starts and abs(min(r[0] for r in torques) - t0) > 3600 * 1_000_000_000:
        # Log times on another clock (a recorder without use_sim_time): align the first
        # torque with the first controller state, which the controller publishes alongside.
        anchor = state_t[0] if state_t else t0
        shift = min(r[0] for r in torques) - anchor
        torques = [(t - shift, left, right) for t, left, right in torques]

    def series(rows: list[tuple], names: tuple[str, ...]) -> Series:
        if not rows:
            return Series.empty(names)
        rows = sorted(rows, key=lambda r: r[0])
        arr = np.asarray(rows, dtype=float)
        t = (np.asarray([r[0] for r in rows], dtype=np.int64) - t0) * 1e-9
        return Series(t, {n: arr[:, i + 1] for i, n in enumerate(names)})

    state = Series.empty()
    if state_rows:
        fields_seen = list(dict.fromkeys(k for row in state_rows for k in row))
        order = np.argsort(np.asarray(state_t, dtype=np.int64), kind="stable")
        state = Series((np.asarray(state_t, dtype=np.int64)[order] - t0) * 1e-9,
                       {f: np.asarray([state_rows[i].get(f, math.nan) for i in order])
                        for f in fields_seen})
    run_name = name or metadata.get("case") or (bag.name if bag.is_dir() else bag.parent.name)
    return RunData(name=run_name, pose=series(pose, ("x", "y", "yaw")),
                   true_features=series(true_features, ("rho", "theta")), state=state,
                   torques=series(torques, ("tau_left", "tau_right")),
                   path_error=series(path_error, ("d", "heading", "s")), bag=bag,
                   metadata=metadata, features=series(features, ("rho", "theta", "confidence")),
                   t0_ns=t0)
