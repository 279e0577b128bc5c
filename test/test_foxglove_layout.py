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
config/foxglove_layout.json.

The committed file is what visionpf_ros.experiment.foxglove builds, every topic it reads is
recorded by default, and the labelled state fields resolve to the right index; the matplotlib
rendering of the same panels draws from a bag.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

from visionpf_ros import topics
from visionpf_ros.experiment import foxglove
from visionpf_ros.core.control.supervisor import STATE_NAMES
from visionpf_ros.recording.image_compression import recorded_as

REPO = Path(__file__).resolve().parent.parent
LAYOUT = REPO / "config" / "foxglove_layout.json"


def _leaves(tree):
    if isinstance(tree, str):
        return [tree]
    return _leaves(tree["first"]) + _leaves(tree["second"])


def test_committed_layout_is_the_generated_one():
    assert json.loads(LAYOUT.read_text(encoding="utf-8")) == foxglove.layout(), \
        ("regenerate: ./run.sh python -m visionpf_ros.experiment.foxglove layout "
         "config/foxglove_layout.json")


def test_every_panel_is_placed_and_reads_recorded_topics():
    layout = foxglove.layout()
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"]) == \
        sorted(foxglove.PANELS)
    # by default the recorder stores each raw image topic T as T/compressed (image_format png)
    recorded = {recorded_as(topics.absolute(t), type_name, "png")[0]
                for t, type_name in topics.RECORDED.items()}
    text = json.dumps(layout["configById"])
    used = set(re.findall(r'"(/[a-z_/]+?)(?:\.|")', text))
    used.discard("/controller")  # a hardware id, not a topic
    assert used <= recorded, used - recorded
    assert {"/line_detector/debug_image/compressed", "/visualizer/markers/world", "/diagnostics",
            "/wheel_torques", "/sim/ground_truth/line_features"} <= used


def test_state_paths_index_the_labelled_fields():
    for name in ("rho", "delta", *foxglove.ESTIMATES):
        index = int(foxglove.state_path(name).rsplit("[", 1)[1].rstrip("]"))
        assert STATE_NAMES[index] == name
