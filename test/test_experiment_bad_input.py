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

"""A parameter file that a node refuses: the experiment says so in one line and exits 2."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent


def refused(tmp_path: Path, sim_node: dict) -> str:
    tree = yaml.safe_load((REPO / "config" / "paper.yaml").read_text())
    tree["/**/sim_node"]["ros__parameters"].update(sim_node)
    params = tmp_path / "bad.yaml"
    params.write_text(yaml.safe_dump(tree))
    result = subprocess.run(
        [sys.executable, "-m", "visionpf_ros.experiment", "--params-file", str(params),
         "--duration", "1", "--no-images", "--no-progress", "--output", str(tmp_path / "out")],
        cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stderr[-3000:]
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    return result.stderr.strip().splitlines()[-1]


@pytest.mark.slow
@pytest.mark.parametrize("sim_node, names", [
    ({"path_type": "waypoints", "path_waypoints": [-2.5, -1.0, 2.5, -1.0, 2.5]},
     "sim_node: path_waypoints needs x, y pairs, got 5 numbers"),
    ({"path_type": "waypoints", "path_waypoints": [-2.5, -1.0, 2.5, -1.0, 2.5, 1.0],
      "path_fillet_radius": 1}, "path_fillet_radius"),
    # refused alike: integers where the node declares doubles, scalar or array
    ({"path_type": "waypoints", "path_waypoints": [-2, -1, 2, -1, 2, 1]},
     "path_waypoints: must be of type double_array, got integers"),
])
def test_a_refused_parameter_is_one_line_naming_it(tmp_path: Path, sim_node: dict,
                                                   names: str) -> None:
    line = refused(tmp_path, sim_node)
    assert line.startswith("experiment: invalid parameters") and names in line, line
