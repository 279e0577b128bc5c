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

"""Figures of a run in a world file draw that world's tape (experiment.plots, run.py)."""
from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np
import pytest

from sim_node.world import load_world
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.experiment import plots
from visionpf_ros.experiment.bagdata import RunData
from visionpf_ros.experiment.run import _track_evaluation
from visionpf_ros.core.run_metrics import Series

REPO = FilePath(__file__).resolve().parents[1]
SCURVE = REPO / "config" / "worlds" / "scurve.yaml"


def _world_params_yaml(world: FilePath) -> str:
    """Return config/track.yaml (the oval) with sim_node's world_file, as the experiment runs."""
    text = (REPO / "config" / "track.yaml").read_text(encoding="utf-8")
    anchor = "    path_type: waypoints"
    assert anchor in text
    return text.replace(anchor, f"    world_file: {world}\n{anchor}", 1)


def _recorded(parameters_yaml: str) -> RunData:
    t = np.linspace(0.0, 1.0, 5)
    pose = Series(t, {"x": 0.3 + 0.1 * t, "y": np.full(5, -0.03), "yaw": np.zeros(5)})
    return RunData(name="case", pose=pose, true_features=Series.empty(("rho", "theta")),
                   state=Series.empty(), torques=Series.empty(("tau_left", "tau_right")),
                   path_error=Series.empty(("d", "heading", "s")), bag=FilePath("bag"),
                   metadata={"parameters_yaml": parameters_yaml},
                   features=Series.empty(("rho", "theta", "confidence")), t0_ns=0)


def test_fig4_of_a_world_run_draws_the_worlds_tape_not_the_parameters_path(tmp_path, monkeypatch):
    scurve = load_world(SCURVE).tapes[0].path
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    plots.plot_paths([_recorded(_world_params_yaml(SCURVE))], tmp_path / "fig4.png")
    ax = figures[0].axes[0]
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert "tape (path)" in labels and "desired path y = x" not in labels
    (drawn,) = [line for line in ax.get_lines() if line.get_label() == "tape (path)"]
    x, y = drawn.get_xdata(), drawn.get_ydata()
    sx, sy = scurve.points(np.linspace(0.0, scurve.length, 2000))
    # the S-curve's ends and extent, not the oval's (x in [-3.5, 3.5], y in [-2, 2])
    assert (x[0], y[0]) == pytest.approx((sx[0], sy[0]))
    assert (x[-1], y[-1]) == pytest.approx((sx[-1], sy[-1]))
    assert np.max(y) == pytest.approx(np.max(sy)) and np.min(x) == pytest.approx(np.min(sx))
    assert not scurve.closed and np.hypot(x[-1] - x[0], y[-1] - y[0]) > 1.0


def test_the_experiments_track_evaluation_takes_the_worlds_tape(monkeypatch, tmp_path):
    base = paramfile.merge_trees(
        paramfile.load_parameter_file(REPO / "config" / "track.yaml"),
        {"sim_node": {"world_file": str(SCURVE)}})  # what --world adds to the base tree
    seen = []
    monkeypatch.setattr("visionpf_ros.experiment.track.evaluate",
                        lambda runs, sim, output: seen.append(sim))
    _track_evaluation([], base, tmp_path)
    from visionpf_ros.experiment.track import tape_path

    path = tape_path(seen[0])
    scurve = load_world(SCURVE).tapes[0].path
    assert not path.closed and path.length == pytest.approx(scurve.length)
    assert path.segments == scurve.segments
