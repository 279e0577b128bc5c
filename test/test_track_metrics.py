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

"""Track metrics (core.run_metrics): the window, the events, the overshoot (docs/experiment.md)."""
import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.run_metrics import (FALSE_LINE_BOUND, RunSeries, Series, compute_metrics,
                                           end_overshoot, track_errors)
from visionpf_ros.experiment.metrics import csv_table
from visionpf_ros.experiment.track import track_metrics, TrackRun

REPO = FilePath(__file__).resolve().parents[1]


def scurve() -> Path:
    """Return an open path: 1 m straight, a bend, 1 m straight (length 2 + pi / 2)."""
    return Path.from_waypoints([0, 0, 2, 0, 2, 2], 1.0, closed=False)


def run_of(t, d, s, lost_t=(), lost=(), saturated=(), x_end=0.0, y_end=0.0) -> RunSeries:
    state = Series(np.asarray(lost_t, float), {"line_lost": np.asarray(lost, float)})
    if len(saturated):
        state.values["saturated"] = np.asarray(saturated, float)
    pose = Series(np.array([0.0, t[-1]]), {"x": np.array([0.0, x_end]),
                                           "y": np.array([0.0, y_end]), "yaw": np.zeros(2)})
    return RunSeries("run", pose, Series.empty(("rho", "theta")), state,
                     Series.empty(("tau_left", "tau_right")),
                     Series(np.asarray(t, float), {"d": np.asarray(d, float),
                                                   "heading": np.zeros(len(t)),
                                                   "s": np.asarray(s, float)}))


def test_an_open_path_stops_counting_at_the_tapes_end():
    path = scurve()
    t = np.arange(0.0, 20.0, 0.02)
    s = np.minimum(0.5 * t, path.length)           # the ground truth clamps s at the end
    d = np.where(s < path.length, 0.01, 0.9)        # the coast past the end: far off
    d[s >= path.length] = np.nan                    # ... or NaN with the end flag
    # the controller loses the line only once past the end (t = 2 L / 0.5)
    t_end = path.length / 0.5
    errors = track_errors(run_of(t, d, s, [0.0, t_end + 1.0], [0.0, 1.0]), path)
    assert errors.cross_track_max_cm == pytest.approx(1.0)
    assert errors.cross_track_rms_cm == pytest.approx(1.0)
    assert errors.line_lost_events == 0 and errors.false_line_events == 0
    assert errors.end_time == pytest.approx(t_end, abs=0.03)
    # the same coast with the old ground truth (distance to the end point, s = L)
    d_old = np.where(s < path.length, 0.01, 0.9)
    errors = track_errors(run_of(t, d_old, s, [0.0, t_end + 1.0], [0.0, 1.0]), path)
    assert errors.cross_track_max_cm == pytest.approx(1.0) and errors.line_lost_events == 0


def test_a_line_lost_on_the_tape_and_a_false_line_are_events():
    path = scurve()
    t = np.arange(0.0, 6.0, 0.02)
    s = 0.5 * t
    d = np.full(t.size, 0.25)                       # the approach: off, no false line
    d[t > 1.0] = 0.01                               # on the tape
    d[(t > 3.0) & (t < 4.0)] = FALSE_LINE_BOUND + 0.1  # steered onto something else
    lost_t, lost = [0.0, 1.9, 2.0, 3.0], [0.0, 1.0, 0.0, 0.0]
    errors = track_errors(run_of(t, d, s, lost_t, lost), path)
    assert errors.line_lost_events == 1
    assert errors.false_line_events == 1
    # while the controller knows it lost the line, far off is no false line
    errors = track_errors(run_of(t, d, s, [0.0, 2.9], [0.0, 1.0]), path)
    assert errors.false_line_events == 0 and errors.line_lost_events == 1


def test_end_overshoot_is_signed_along_the_path_and_empty_on_closed_paths():
    path = scurve()                                  # ends at (2, 2) heading +y
    assert end_overshoot(path, 2.0, 2.3) == pytest.approx(0.3)
    assert end_overshoot(path, 2.0, 1.6) == pytest.approx(-0.4)
    oval = Path.from_waypoints([-2.5, -1, 2.5, -1, 2.5, 1, -2.5, 1], 1.0, closed=True)
    assert math.isnan(end_overshoot(oval, 0.0, -1.0))
    assert math.isnan(end_overshoot(None, 0.0, 0.0))


def test_new_columns_are_appended_and_empty_when_undefined():
    path = scurve()
    t = np.arange(0.0, 10.0, 0.02)
    s = np.minimum(0.5 * t, path.length)
    d = np.where(s < path.length, 0.02, np.nan)
    run = run_of(t, d, s, [0.0, 1.0, 2.0, 3.0], [0.0] * 4, [0.0, 1.0, 0.0, 0.0], 2.0, 2.25)
    m = compute_metrics(run, path=path, robot="robot1")
    assert m.saturated_ticks_pct == pytest.approx(25.0)
    assert m.end_overshoot_m == pytest.approx(0.25)
    header, row = csv_table([m]).splitlines()
    names = header.split(",")
    assert names[:13] == ["case", "duration_s", "settling_time_s", "iae_rho_s", "final_rho",
                          "final_theta_rad", "peak_torque_nm", "rms_torque_nm", "gamma", "q1",
                          "q2", "q3", "q4"]
    assert names[13:] == ["robot", "cross_track_rms_cm", "cross_track_max_cm",
                          "line_lost_events", "false_line_events", "end_overshoot_m",
                          "saturated_ticks_pct"]
    cells = dict(zip(names, row.split(",")))
    assert cells["robot"] == "robot1" and cells["line_lost_events"] == "0"
    assert float(cells["cross_track_max_cm"]) == pytest.approx(2.0)
    closed = compute_metrics(run_of(t, d, s), path=None)
    cells = dict(zip(names, csv_table([closed]).splitlines()[1].split(",")))
    assert cells["end_overshoot_m"] == "" and cells["saturated_ticks_pct"] == ""


def test_the_track_table_of_an_open_path_ends_at_the_tape():
    path = scurve()
    t = np.arange(0.0, 20.0, 0.02)
    s = np.minimum(0.5 * t, path.length)
    d = np.where(s < path.length, 0.01, 0.93)   # what the old ground truth said past the end
    m = track_metrics(TrackRun("open", t, d, s, np.zeros(1), np.zeros(1), 0), path)
    assert m.max_from_first_bend_cm == pytest.approx(1.0) and m.max_lap_cm == pytest.approx(1.0)
    assert m.complete_lap
    assert m.lap_time_s == pytest.approx((path.length - 1.0) / 0.5, abs=0.03)


def test_on_curves_the_heading_transients_of_the_bends_do_not_unsettle_a_run():
    oval = Path.from_waypoints([-2.5, -1, 2.5, -1, 2.5, 1, -2.5, 1], 1.0, closed=True)
    t = np.arange(0.0, 25.0, 0.1)
    rho = np.where(t < 3.0, 0.3, 0.02)              # on the tape within 2 cm from 3 s
    theta = np.where(np.sin(t) > 0.95, 0.1, 0.01)   # a bend's transient every 2 pi s
    run = RunSeries("bends", Series.empty(("x", "y", "yaw")),
                    Series(t, {"rho": rho, "theta": theta}), Series.empty(),
                    Series.empty(("tau_left", "tau_right")), Series.empty(("d", "heading", "s")))
    line = compute_metrics(run)                      # the paper's band: the last transient
    assert line.settling_time_s > 20.0
    curve = compute_metrics(run, path=oval)
    assert curve.settling_time_s == pytest.approx(3.0)
    # travelling the tape the other way is no convergence on curves either
    backwards = RunSeries("back", run.pose, Series(t, {"rho": rho, "theta": theta + np.pi}),
                          run.state, run.torques, run.path_error)
    assert math.isnan(compute_metrics(backwards, path=oval).settling_time_s)


def _recorded(params_file: FilePath):
    from visionpf_ros.experiment.bagdata import RunData

    t = np.linspace(0.0, 1.0, 5)
    pose = Series(t, {"x": -1.5 + 0.1 * t, "y": np.full(5, -1.25), "yaw": np.zeros(5)})
    return RunData(name="case", pose=pose, true_features=Series.empty(("rho", "theta")),
                   state=Series.empty(), torques=Series.empty(("tau_left", "tau_right")),
                   path_error=Series.empty(("d", "heading", "s")), bag=FilePath("bag"),
                   metadata={"parameters_yaml": params_file.read_text(encoding="utf-8")},
                   features=Series.empty(("rho", "theta", "confidence")), t0_ns=0)


@pytest.mark.parametrize("params, label", [("track.yaml", "tape (path)"),
                                           ("paper.yaml", "desired path y = x")])
def test_fig4_draws_the_tape_the_run_recorded(params, label, tmp_path, monkeypatch):
    from visionpf_ros.experiment import plots

    run = _recorded(REPO / "config" / params)
    (tape,) = plots.tapes([run, run])
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    plots.plot_paths([run], tmp_path / "fig4.png")
    labels = [text.get_text() for text in figures[0].axes[0].get_legend().get_texts()]
    assert label in labels and not (label != "desired path y = x"
                                    and "desired path y = x" in labels)
    if params == "track.yaml":
        assert tape.closed and tape.length == pytest.approx(6.0 + 2.0 * math.pi)
    else:
        assert tape == (1.0, 0.0)
