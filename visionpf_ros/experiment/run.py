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
The paper's experiment (Lapierre, Soetanto & Pascoal, ECC 2003, section 4), one command.

The whole ROS system runs each case; it is recorded to MCAP and plotted.

For each case, sim_node (lockstep sim time), line_detector, controller, visualizer and recorder
run in this process on one EventsExecutor, exchanging real messages; the recorder writes
``<output>/bags/<case>/`` (with images: also the detector's debug image). Afterwards the
figures 4-7 and the metrics table are built from
the bags alone. See docs/experiment.md.

    ./run.sh experiment [--duration 30] [--cases adaptive ...] [--output results/<run>]
    python -m visionpf_ros.experiment ...          (the same)
"""
from __future__ import annotations

import argparse
import datetime
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from visionpf_ros import plugins
from visionpf_ros.bringup import params as paramfile
from visionpf_ros.bringup.domains import claim_ros_domain
from visionpf_ros.bringup.robots import node_key, robot_bag_dir
from visionpf_ros.bringup.system import (LOG_LEVELS, InProcessSystem, NodeConfigurationError,
                                         config_file, default_params_file)
from visionpf_ros.core.control.laws import Estimates
from visionpf_ros.core.scenario import world_of
from visionpf_ros.experiment.bagdata import EXPERIMENT_METADATA_NAME
from visionpf_ros.experiment.output_folder import OutputFolderInUse, claim_output_folder
from visionpf_ros.experiment import parallel
from visionpf_ros.live import LIVE_DEFAULT
from visionpf_ros.nodes.runner import SignalStop


@dataclass(frozen=True)
class Case:
    name: str                       # folder name and metadata "case"
    label: str                      # legend text
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)  # node -> params

    @property
    def controller(self) -> Mapping[str, Any]:
        return self.overrides.get("controller", {})


DEFAULT_DURATION = 30.0  # [sim s] per case, unless the cases file says its own


def cases_duration(path: str | Path) -> float:
    """Return the cases file's ``duration:`` [sim s] (what its cases need), else 30."""
    path = Path(path)
    document = paramfile.read_yaml(path, "cases file")
    value = document.get("duration", DEFAULT_DURATION) if isinstance(document, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"{path}: duration must be a positive number of sim seconds, "
                         f"got {value!r}")
    return float(value)


def load_cases(path: str | Path) -> dict[str, Case]:
    """Cases from a YAML file: ``cases: {<name>: {label: ..., overrides: {<node>: {...}}}}``."""
    path = Path(path)
    document = paramfile.read_yaml(path, "cases file")
    entries = document.get("cases") if isinstance(document, dict) else None
    if not isinstance(entries, dict) or not entries:
        raise ValueError(f"{path}: expected a non-empty 'cases:' mapping")
    cases = {}
    for name, entry in entries.items():
        name = str(name)
        if not name or "/" in name or name.startswith("."):
            raise ValueError(f"{path}: case name {name!r} is not a folder name")
        entry = entry or {}
        overrides = entry.get("overrides", {}) or {}
        if not isinstance(overrides, dict) or not all(isinstance(v, dict)
                                                      for v in overrides.values()):
            raise ValueError(f"{path}: case {name}: overrides must map node names to "
                             "parameter mappings")
        for node, values in overrides.items():
            try:
                paramfile.to_parameters(values)
            except ValueError as exc:
                raise ValueError(f"{path}: case {name}: {node}: {exc}") from None
        cases[name] = Case(name, str(entry.get("label", name)), overrides)
    return cases


def default_cases_file(params_file: Path | None = None) -> Path:
    """
    Return the cases of a parameter file: ``<stem>_cases.yaml`` next to it if there is one.

    Else config/experiment.yaml (installed share folder first, else the source tree): the
    paper's cases for config/paper.yaml, config/track_cases.yaml for config/track.yaml.
    """
    if params_file is not None:
        sibling = params_file.with_name(f"{params_file.stem}_cases.yaml")
        if sibling.is_file():
            return sibling
    return config_file("experiment.yaml")


def _default_cases() -> dict[str, Case]:
    # Importing must not fail on a broken install; main() reports the missing file.
    try:
        return load_cases(default_cases_file())
    except (OSError, ValueError):
        return {}


# The paper's three cases (config/experiment.yaml).
CASES: dict[str, Case] = _default_cases()


@dataclass
class CaseResult:
    case: Case
    bag_dir: Path
    params_file: Path
    sim_time: float     # [s] simulated
    wall_time: float    # [s]
    completed: bool     # the simulator reached the duration
    robots: tuple[str, ...] = ()  # a world's fleet: one bag per robot, <bag_dir>/<robot>
    # wall clock (time.time()) when each phase ended: "ready" (nodes made, the spin starts),
    # "ran" (the simulator finished), "closed" (bag closed); parallel.py adds its child's
    phases: dict[str, float] = field(default_factory=dict)

    @property
    def bags(self) -> dict[str, Path]:
        """Return the bag of every robot ("" = the one robot, in the root namespace)."""
        if not self.robots:
            return {"": self.bag_dir}
        return {robot: Path(robot_bag_dir(str(self.bag_dir), robot)) for robot in self.robots}


def true_estimates(sim: Mapping[str, Any]) -> dict[str, float]:
    """
    Return gamma and q1..q4 of the simulated robot and camera (fig 6's reference).

    Built through the simulator's specs (core.scenario.WORLD_PARAMETERS): parameters the
    sim section leaves out take their defaults (the paper's). A tilted mount's features are
    the virtual camera's (docs/camera_mount.md).
    """
    world = world_of(sim)[1]
    return Estimates.from_model(world.scenario.robot, world.camera.features_mount.gamma).as_dict()


def case_tree(base: paramfile.ParameterTree, case: Case, bag_dir: Path, duration: float,
              seed: int, v_d: float | None) -> paramfile.ParameterTree:
    """
    Return the parameters of one case.

    The base file with lockstep timing, the case's overrides and the recorder's output.
    """
    tree = paramfile.merge_trees(base, case.overrides)
    fixed: dict[str, dict[str, Any]] = {
        "sim_node": {"timing_mode": "lockstep", "duration": float(duration), "seed": int(seed)},
        "recorder": {"bag_dir": str(bag_dir), "overwrite": True, "seed": int(seed)},
    }
    if v_d is not None:
        fixed["controller"] = {"v_d": float(v_d)}
    return paramfile.merge_trees(tree, fixed)


class Progress:
    """
    A tqdm bar over sim time on stderr; silent when disabled or tqdm is missing.

    Counted in integer centiseconds: no float drift past the total.
    """

    def __init__(self, total: float, enabled: bool) -> None:
        self._bar = None
        self._shown = 0
        self._total = int(round(total * 100))
        if enabled:
            try:
                from tqdm import tqdm
                self._bar = tqdm(total=self._total, unit="sim s", unit_scale=0.01, file=sys.stderr,
                                 dynamic_ncols=True,
                                 bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} "
                                            "sim s [{elapsed}<{remaining}]")
            except ImportError:
                pass

    def describe(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_description(text)

    def advance_to(self, done: float) -> None:
        """Show ``done`` sim seconds as completed."""
        done_cs = min(int(done * 100), self._total)
        if self._bar is not None and done_cs > self._shown:
            self._bar.update(done_cs - self._shown)
            self._shown = done_cs

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


# The bags' images as JPEG: the camera's sensor noise (noise_sigma 3 grey levels) is
# incompressible, so lossless png stays at ~165 MB a case; quality 35 keeps both image streams
# under 20 MB (mean error ~3.5 grey levels, the size of the noise). docs/recording.md.
EXPERIMENT_IMAGES = {"image_format": "jpeg", "jpeg_quality": 35}


class _SlotGate:
    """The simulator's last start gate: notes that it was reached, opens once ``free``."""

    def __init__(self) -> None:
        self.asked = False  # every gate before it has opened
        self.free = False

    def ready(self) -> bool:
        self.asked = True
        return self.free


def run_case(case: Case, base: paramfile.ParameterTree, output: Path, duration: float,
             seed: int, v_d: float | None, progress: Progress, progress_offset: float,
             wall_timeout: float, log_level: str = "warn",
             record_images: bool = True,
             stop_requested: Callable[[], bool] = lambda: False,
             domain_id: int | None = None, live: Any = None,
             wait_for_slot: Callable[[], bool] | None = None) -> CaseResult:
    """
    Run one case in this process and record its bag.

    ``wait_for_slot()``, when given, blocks until the case may run (a parallel case started
    ahead of its turn, ``experiment.parallel``) and returns False if it is to stop instead. It
    is called once the system is ready to start (nodes built, peers found, the recorder
    subscribed: the simulator's last start gate), with the executor not spinning.
    """
    bag_dir = output / "bags" / case.name
    tree = case_tree(base, case, bag_dir, duration, seed, v_d)
    params_dir = output / "params"
    params_dir.mkdir(parents=True, exist_ok=True)
    params_file = (params_dir / f"{case.name}.yaml").resolve()
    # The recorder stores this file, the one every node reads, in the bag's run metadata.
    recorder = {"run_metadata_yaml": str(params_file)}
    recorder.update(EXPERIMENT_IMAGES)
    extra: dict = {"recorder": recorder}
    if record_images:  # the detection drawn on the camera image (Foxglove's image panel)
        extra["line_detector"] = {"publish_debug_image": True}
    else:
        from visionpf_ros import topics  # the recorder's defaults, relative names

        recorder["topics"] = [t for t in topics.RECORDED
                              if t not in (topics.IMAGE, topics.DETECTOR_DEBUG_IMAGE)]
    tree = paramfile.merge_trees(tree, extra)
    paramfile.write_parameter_file(params_file, tree)

    progress.describe(case.name)
    started = time.monotonic()
    with InProcessSystem([params_file], log_level=log_level, domain_id=domain_id) as system:
        sim = system.nodes["sim_node"]
        if live is not None:  # a visionpf_ros.live.LiveBridge: Foxglove watches the run
            from visionpf_ros.nodes.live_view import LiveViewNode
            system.add_node(LiveViewNode(live, context=system.context))
        truth = true_estimates(paramfile.node_parameters(tree, "sim_node"))
        for robot in system.robots or ("",):  # every robot's recorder, its own bag
            system.nodes[node_key(robot, "recorder")].writer.add_metadata(
                EXPERIMENT_METADATA_NAME, {
                    "case": case.name, "case_label": case.label, "seed": str(seed),
                    "duration": repr(float(duration)), "robot": robot,
                    **{f"{node}.{k}": str(v) for node, values in case.overrides.items()
                       for k, v in values.items()},
                    **{f"true_{k}": repr(v) for k, v in truth.items()},
                })
        robots = system.robots
        phases = {"built": time.time()}
        stopped = False
        if wait_for_slot is not None:  # spin up to the start gates, wait there without spinning
            slot = _SlotGate()
            sim.hold_start_until(slot.ready, what="a free slot")
            stopped = not system.spin_until(lambda: slot.asked or sim.finished
                                            or stop_requested(), timeout=wall_timeout)
            phases["gated"] = time.time()
            stopped = stopped or not wait_for_slot()
            slot.free = True
        phases["ready"] = time.time()

        def on_spin() -> None:
            if "started" not in phases and sim.sim_time_ns > 0:  # lockstep began (in 0.05 s)
                phases["started"] = time.time()
            progress.advance_to(progress_offset + sim.sim_time_ns * 1e-9)

        completed = not stopped and system.spin_until(
            lambda: sim.finished or stop_requested(), timeout=wall_timeout, on_spin=on_spin,
            wake=sim.finished_future)  # the executor's own loop between checks
        # Let the last messages of the run reach the recorder before the bag is closed.
        phases["ran"] = time.time()
        system.spin_until(lambda: False, timeout=0.3)
        sim_time = sim.sim_time_ns * 1e-9
    phases["closed"] = time.time()
    progress.advance_to(progress_offset + duration)
    return CaseResult(case, bag_dir, params_file, sim_time, time.monotonic() - started, completed,
                      robots, phases)


def default_output() -> Path:
    return Path("results") / datetime.datetime.now().strftime("%Y%m%d_%H%M%S")


def build_arg_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="experiment", description="Run the paper's three cases with the whole ROS system in "
        "lockstep sim time, record each to an MCAP bag, and draw figures 4-7 and a metrics "
        "table from the bags.")
    parser.add_argument("--duration", type=float, default=None,
                        help="sim seconds per case (default: the cases file's duration, "
                             "else 30; config/track_cases.yaml: one lap)")
    parser.add_argument("--vd", type=float, default=None,
                        help="desired speed v_d [m/s] (default: the parameter file's, 0.5)")
    parser.add_argument("--cases", nargs="+", default=None, metavar="CASE",
                        help=f"which cases (default: all of the cases file: {' '.join(CASES)})")
    parser.add_argument("--cases-file", type=Path, default=None,
                        help="YAML with the cases (default: <params stem>_cases.yaml next to "
                             "the parameter file if it exists, else config/experiment.yaml)")
    parser.add_argument("--output", type=Path, default=None,
                        help="run folder (default: results/<date>_<time>)")
    parser.add_argument("--seed", type=int, default=0, help="simulator noise seed (default 0)")
    parser.add_argument("--params-file", type=Path, default=None,
                        help="base parameter YAML (default: the world's params_file, else "
                             "config/paper.yaml)")
    parser.add_argument("--world", type=Path, default=None, metavar="FILE",
                        help="world file (docs/worlds.md): floor, tapes, light, camera effects "
                             "and the robot's start; checked before anything starts")
    parser.add_argument("--wall-timeout", type=float, default=None,
                        help="give up on a case after this many wall seconds "
                             "(default 30 + 20 x duration)")
    parser.add_argument("--no-images", action="store_true",
                        help="do not record /camera/image_raw (bags about 140 times smaller)")
    parser.add_argument("--live", nargs="?", const=LIVE_DEFAULT, default=None,
                        metavar="[HOST:]PORT",
                        help="serve the run to Foxglove (Open connection > Foxglove WebSocket) "
                             f"while it runs; default {LIVE_DEFAULT}")
    parser.add_argument("--log-level", choices=LOG_LEVELS, default="warn",
                        help="log level of the nodes "
                             "(default warn, so the progress bar stays readable)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="cases run side by side, one process and private ROS domain "
                             "each (default: one per core, at most one per case; 1 with "
                             "--live or a given ROS_DOMAIN_ID); the same bags and metrics")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def case_workers(requested: int | None, cases: int, live: bool) -> int:
    """Return how many cases run at once: one per core by default, one when they must share."""
    if live or "ROS_DOMAIN_ID" in os.environ:   # one bridge / the user's domain: one system
        return 1
    if requested is not None:
        return max(1, min(requested, cases))
    return max(1, min(os.cpu_count() or 1, cases))


def main(args: Sequence[str] | None = None) -> int:
    parser = build_arg_parser()
    opts = parser.parse_args(args)
    if opts.duration is not None and not (opts.duration > 0.0 and math.isfinite(opts.duration)):
        parser.error("--duration must be a positive number of sim seconds")
    if opts.vd is not None and not (opts.vd > 0.0 and math.isfinite(opts.vd)):
        parser.error("--vd must be a positive speed [m/s]")
    if opts.seed < 0:
        parser.error("--seed must be >= 0")
    if opts.jobs is not None and opts.jobs < 1:
        parser.error("--jobs must be >= 1")
    world = None
    if opts.world is not None:
        try:
            world = plugins.world_files().load_world(opts.world.resolve())
        except plugins.PluginError as exc:
            print(f"experiment: {exc}", file=sys.stderr)
            return 2
        except ValueError as exc:  # the world module's WorldError: one line naming the key
            print(f"experiment: invalid world: {exc}", file=sys.stderr)
            return 2
    world_params = Path(world.params_file) if world is not None and world.params_file else None
    params_file = (opts.params_file or world_params or default_params_file()).resolve()
    if not params_file.is_file():
        parser.error(f"parameter file not found: {params_file}")
    output = (opts.output or default_output()).resolve()
    base = paramfile.load_parameter_file(params_file)
    if world is not None:  # the simulator reads it again through its world_file parameter
        base = paramfile.merge_trees(base, {"sim_node": {"world_file": world.source}})
    cases_file = opts.cases_file or default_cases_file(params_file)
    try:
        known = load_cases(cases_file)
        if opts.duration is None:
            opts.duration = cases_duration(cases_file)
    except (OSError, ValueError) as exc:
        parser.error(f"{exc} (give one with --cases-file)")
    unknown = [c for c in (opts.cases or []) if c not in known]
    if unknown:
        parser.error(f"unknown case(s) {unknown}; known: {list(known)}")
    cases = [known[name] for name in dict.fromkeys(opts.cases or known)]
    try:  # only once the options are valid; held until main() returns
        output_lock = claim_output_folder(output, "experiment")
    except (OutputFolderInUse, OSError) as exc:
        parser.error(str(exc))
    wall_timeout = opts.wall_timeout or 30.0 + 20.0 * opts.duration

    # A private ROS domain unless one is given: experiments and test sessions running at the
    # same time on this machine must not hear each other (the nodes are all in this process).
    workers = case_workers(opts.jobs, len(cases), opts.live is not None)
    domain_id, domain_lock = None, None  # the lock is held until main() returns
    if "ROS_DOMAIN_ID" not in os.environ and workers == 1:
        domain_id, domain_lock = claim_ros_domain()
    if workers > 1:
        domain = f"{workers} cases at a time, a private ROS domain each"
    elif domain_id is None:
        domain = f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} (given)"
    elif domain_lock is None:
        domain = (f"ROS domain {domain_id} (WARNING: every domain 1..100 is held by another "
                  "run; sharing this one)")
    else:
        domain = f"private ROS domain {domain_id}"
    world_text = f", world {world.source}" if world is not None else ""
    print(f"experiment: {len(cases)} case(s) x {opts.duration:g} sim s, parameters {params_file}"
          f"{world_text}, output {output}, {domain}", file=sys.stderr, flush=True)
    live = None
    if opts.live is not None:
        try:
            from visionpf_ros.live import LiveBridge, parse_address  # foxglove: optional
            live = LiveBridge(*parse_address(opts.live))
        except (ImportError, ValueError, OSError) as exc:
            parser.error(f"--live: {exc}")
        print(f"experiment: live view on {live.address} (Foxglove: Open connection > "
              "Foxglove WebSocket; layout config/foxglove_layout.json)", file=sys.stderr,
              flush=True)
    progress = Progress(opts.duration * len(cases), enabled=not opts.no_progress)
    results: list[CaseResult] = []
    runs: list[Any] | None = None   # read back by the children when they ran the cases
    # Ctrl-C / SIGTERM only set a flag that ends the spin (see SignalStop).
    with SignalStop() as stop:
        try:
            if workers > 1:
                jobs = [parallel.CaseJob(case, base, output, opts.duration, opts.seed, opts.vd,
                                         wall_timeout, opts.log_level, not opts.no_images)
                        for case in cases]
                from visionpf_ros.experiment.plots import warm_up  # matplotlib: on a thread

                ended = parallel.run_cases(jobs, workers, progress.advance_to,
                                           lambda: stop.requested, warm_up)
                results = [result for result, _ in ended]
                runs = [run for _, case_runs in ended for run in case_runs]
            for i, case in enumerate(cases if workers == 1 else ()):
                results.append(run_case(case, base, output, opts.duration, opts.seed, opts.vd,
                                        progress, i * opts.duration, wall_timeout,
                                        opts.log_level, not opts.no_images,
                                        lambda: stop.requested, domain_id, live))
                if stop.requested:
                    break
        except NodeConfigurationError as exc:
            print(f"\nexperiment: invalid parameters ({params_file}): {exc}", file=sys.stderr)
            return 2
        except plugins.PluginError as exc:
            print(f"\nexperiment: {exc}", file=sys.stderr)
            return 2
        except parallel.CaseFailed as exc:   # a parallel case: the child's one line
            where = f"invalid parameters ({params_file}): " if exc.kind == "parameters" else ""
            print(f"\nexperiment: {where}{exc}", file=sys.stderr)
            return 2 if exc.kind in ("parameters", "plugin") else 1
        finally:
            progress.close()
            if live is not None:
                live.close()
    if stop.requested:
        # The nodes were destroyed on the way out, so the recorder finished its bag.
        print(f"\nexperiment: interrupted; bags so far in {output / 'bags'} "
              f"(draw them with: plot {output / 'bags'}/*)", file=sys.stderr)
        return 130
    for r in results:
        state = "" if r.completed else "  (INCOMPLETE: wall timeout)"
        print(f"experiment: {r.case.name}: {r.sim_time:.2f} sim s in {r.wall_time:.1f} wall s "
              f"({r.sim_time / max(r.wall_time, 1e-9):.1f}x real time) -> {r.bag_dir}{state}",
              file=sys.stderr, flush=True)

    # Everything below reads the bags only.
    from visionpf_ros.experiment.bagdata import load_run
    from visionpf_ros.experiment.plots import plot_all, write_metrics

    if runs is None:
        runs = [load_run(bag, namespace=robot or "/") for r in results
                for robot, bag in r.bags.items()]
    figures = plot_all(runs, output)
    md, md_path, csv_path = write_metrics(runs, output)
    print(f"\nResults in {output}")
    print(f"  bags:    {output / 'bags'}/<case>/  (open the .mcap in Foxglove)")
    for n, path in figures.items():
        print(f"  fig {n}:   {path}")
    print(f"  metrics: {md_path}, {csv_path}\n")
    print(md)
    track = _track_evaluation(results, base, output)
    if track is not None:
        track_md, track_files = track
        print(f"\nTrack (curved path): {', '.join(str(p) for p in track_files.values())}\n")
        print(track_md)
    output_lock.close()  # everything is written
    return 0 if all(r.completed for r in results) else 1


def _track_evaluation(results: Sequence[CaseResult], base: paramfile.ParameterTree,
                      output: Path):
    """Cross-track metrics and figures when the simulator follows a curved path, else None."""
    from visionpf_ros.experiment.track import evaluate

    sim = paramfile.node_parameters(base, "sim_node")  # path_* missing: geometry.path's defaults
    return evaluate({node_key(robot, r.case.name): (bag, robot) for r in results
                     for robot, bag in r.bags.items()}, sim, output)


if __name__ == "__main__":
    sys.exit(main())
