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

import numpy as np

from visionpf_ros import topics
from visionpf_ros.core.run_metrics import RunSeries, Series
from visionpf_ros.recording import RUN_METADATA_NAME, read_mcap_metadata
from visionpf_ros.recording.bag_reader import find_mcap, read_bag_fields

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


def _yaw(x: float, y: float, z: float, w: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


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
    state_rows: list[tuple[tuple[str, ...], tuple[float, ...]]] = []  # names, positions
    torques: list[tuple[int, float, float]] = []
    path_error: list[tuple[int, float, float, float]] = []
    # the fields only, read from the CDR bytes (recording.cdr_fields; same values as decoding)
    mcap = find_mcap(bag)  # once: it may parse metadata.yaml
    for item in read_bag_fields(mcap, topics=wanted):
        f = item.msg
        if item.topic == pose_topic:
            _, x, y, _z, qx, qy, qz, qw = f
            pose.append((f[0], x, y, _yaw(qx, qy, qz, qw)))
        elif item.topic == true_topic:
            true_features.append(f[:3])
        elif item.topic == features_topic:
            features.append(f)
        elif item.topic == state_topic:
            state_t.append(f[0])
            state_rows.append((f[1], f[2]))
        elif item.topic == error_topic:
            path_error.append(f)
        elif item.topic == torques_topic:
            data = f[0]
            if len(data) >= 2:
                torques.append((item.log_time_ns, data[0], data[1]))
    try:
        records = read_mcap_metadata(mcap)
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
        order = np.argsort(np.asarray(state_t, dtype=np.int64), kind="stable")
        names = state_rows[0][0]
        if (len(set(names)) == len(names) and all(
                row[0] == names and len(row[1]) == len(names) for row in state_rows)):
            # the same labels in every message (the controller's case): one array
            table = np.asarray([row[1] for row in state_rows], dtype=float)[order]
            columns = {n: table[:, j].copy() for j, n in enumerate(names)}
        else:
            rows = [dict(zip(*row)) for row in state_rows]
            fields_seen = list(dict.fromkeys(k for row in rows for k in row))
            columns = {f: np.asarray([rows[i].get(f, math.nan) for i in order], dtype=float)
                       for f in fields_seen}
        state = Series((np.asarray(state_t, dtype=np.int64)[order] - t0) * 1e-9, columns)
    run_name = name or metadata.get("case") or (bag.name if bag.is_dir() else bag.parent.name)
    return RunData(name=run_name, pose=series(pose, ("x", "y", "yaw")),
                   true_features=series(true_features, ("rho", "theta")), state=state,
                   torques=series(torques, ("tau_left", "tau_right")),
                   path_error=series(path_error, ("d", "heading", "s")), bag=bag,
                   metadata=metadata, features=series(features, ("rho", "theta", "confidence")),
                   t0_ns=t0)
