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
``sweep``: thousands of seeded closed-loop runs on Dask, a results table, summary, figures.

    ./run.sh sweep config/sweep.yaml [--workers 2 | --scheduler tcp://host:8786
                                      | --scheduler-file F] [--output DIR] [--runs N]
    ./run.sh sweep replay config/sweep.yaml --seed 17 --law adaptive [--output DIR]
    ./run.sh sweep replay results/sweep_paper --seed 17 --law adaptive   (the folder's spec)
    ./run.sh sweep report DIR

Re-running the same command resumes (finished runs are skipped); Ctrl-C stops cleanly and
keeps what is done. See docs/sweep.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from visionpf_ros import plugins
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.experiment.output_folder import OutputFolderInUse, claim_output_folder

from .engine import EngineError, EngineOptions, dask_client, describe, run_jobs
from .results import ResultsError, ResultStore, load_stored_spec, write_tables
from .spec import (FIDELITIES, LAWS, SpecError, SweepSpec, load_spec, node_values, parse_spec,
                   run_id)
from .worker import Job, warm_up

COMMANDS = ("run", "replay", "report")


def _paramfile():
    from visionpf_ros.bringup import params

    return params


def resolve_params_file(spec: SweepSpec, stored: Path | None = None) -> Path:
    """
    Find the spec's parameter file.

    A relative path is looked up beside the sweep file, then in the working folder;
    "" = config/paper.yaml. ``stored``: the one a results folder recorded (used if it exists).
    """
    if stored is not None and stored.is_file():
        return stored.resolve()
    if not spec.params_file:
        from visionpf_ros.bringup.system import default_params_file

        return default_params_file().resolve()
    path = Path(spec.params_file)
    if not path.is_absolute() and spec.source:
        beside = Path(spec.source).parent / path
        if beside.is_file():
            return beside.resolve()
    if not path.is_file():
        raise SpecError("params_file", f"parameter file not found: {path}")
    return path.resolve()


def build_jobs(spec: SweepSpec, closed_loop: plugins.ClosedLoop | None = None,
               stored_params: Path | None = None) -> tuple[Path, list[Job]]:
    """
    Every seed's job with the full parameter tree of each of its runs.

    Each tree is checked as the nodes would check it (SpecError naming the run and the
    parameter) before any run starts. ``closed_loop``: the core fidelity's harness
    (default: the installed plug-in).
    """
    pf = _paramfile()
    params_file = resolve_params_file(spec, stored_params)
    try:
        base = pf.load_parameter_file(params_file)
    except (OSError, ValueError) as exc:
        raise SpecError("params_file", str(exc)) from None
    sim = node_values(base, "sim_node")
    detector = node_values(base, "line_detector")
    try:
        validate = plugins.closed_loop().validate
    except plugins.PluginError as exc:
        raise SpecError("fidelity", str(exc)) from None
    jobs = []
    for seed in spec.seeds:
        task = spec.task(seed, sim, detector)
        trees = {law: pf.merge_trees(base, overrides) for law, overrides in task.overrides.items()}
        for law, tree in trees.items():
            try:
                validate(*(node_values(tree, node) for node in SYSTEM.closed_loop))
            except (ValueError, TypeError) as exc:
                raise SpecError("factors", f"run {run_id(seed, law)} ({task.factors}) gives "
                                f"invalid parameters: {exc}") from None
        jobs.append(Job(seed, task.factors, trees, spec.fidelity, spec.run_timeout, closed_loop))
    return params_file, jobs


def _override(spec: SweepSpec, **changes: Any) -> SweepSpec:
    changes = {k: v for k, v in changes.items() if v is not None}
    if not changes:
        return spec
    document = spec.as_yaml()
    document.update(changes)
    return parse_spec(document, spec.source)


def default_output(spec: SweepSpec) -> Path:
    return Path("results") / f"sweep_{spec.name}"


class Progress:
    """tqdm over runs on stderr (runs/s and ETA), silent when disabled."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="run", file=sys.stderr,
                            dynamic_ncols=True, smoothing=0.05)

    def update(self, rows: list[dict[str, Any]]) -> None:
        if self.bar is not None:
            failed = sum(r.get("verdict") == "failed" for r in rows)
            self.bar.update(len(rows))
            if failed:
                self.bar.set_postfix_str(f"last failure: {rows[-1]['run_id']}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def report(store: ResultStore, spec: SweepSpec, wall_time: float | None = None,
           engine: str = "") -> str:
    """Tables, figures and summary.md from the rows in the store."""
    from .figures import draw_all
    from .summary import write_summary

    rows = store.sorted_rows()
    if rows:
        write_tables(rows, store.folder)
    figures = draw_all(rows, spec, store.folder / "figures")
    return write_summary(rows, spec, store.folder, figures, wall_time, engine)


def cmd_run(opts: argparse.Namespace, closed_loop: plugins.ClosedLoop | None = None) -> int:
    try:
        spec = _override(load_spec(opts.spec), runs=opts.runs, fidelity=opts.fidelity)
        params_file, jobs = build_jobs(spec, closed_loop)
    except SpecError as exc:
        print(f"sweep: invalid sweep {opts.spec}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    output = (opts.output or default_output(spec)).resolve()
    store = ResultStore(output)
    try:
        output_lock = claim_output_folder(output, f"sweep {spec.name}")  # held until we return
        store.open(spec, params_file)
    except (OutputFolderInUse, OSError, ResultsError) as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    todo = []
    for job in jobs:
        laws = [law for law in job.trees
                if run_id(job.seed, law) not in store.rows
                or (opts.retry_failed
                    and store.rows[run_id(job.seed, law)]["verdict"] == "failed")]
        if laws:
            todo.append(dataclasses.replace(job, trees={law: job.trees[law] for law in laws}))
    total = spec.total_runs
    remaining = sum(len(j.trees) for j in todo)
    print(f"sweep: {spec.name}: {total} runs ({spec.runs} seeds x {len(spec.laws)} laws"
          f"{'' if spec.paired else ', unpaired'}), {spec.duration:g} sim s, {spec.fidelity} "
          f"fidelity; {total - remaining} already done in {output}", file=sys.stderr, flush=True)
    from visionpf_ros.nodes.runner import SignalStop

    started = time.monotonic()
    engine = ""
    completed = True
    progress = None
    try:
        with SignalStop() as stop:
            if todo:
                with dask_client(EngineOptions(opts.workers, opts.scheduler, opts.scheduler_file,
                                               opts.connect_timeout)) as client:
                    engine = describe(client)
                    client.run(warm_up, spec.fidelity)
                    print(f"sweep: Dask {engine}", file=sys.stderr, flush=True)
                    progress = Progress(total, total - remaining, not opts.no_progress)

                    def on_rows(rows: list[dict[str, Any]]) -> None:
                        store.add(rows)
                        progress.update(rows)

                    completed = run_jobs(client, todo, on_rows, lambda: stop.requested)
    except EngineError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        store.close()
        return 2
    except OSError as exc:  # a full disk, a folder gone: the rows written so far are kept
        print(f"sweep: cannot write the results in {output}: {exc.strerror or exc}; the rows "
              "written so far are kept: free the space and run the same command again to "
              "resume", file=sys.stderr)
        return 1
    finally:
        if progress is not None:
            progress.close()
        store.close()
    wall = time.monotonic() - started
    try:
        text = report(store, spec, wall if todo else None, engine)
    except OSError as exc:
        print(f"sweep: all {len(store.rows)} rows are in {store.jsonl}, but the tables and "
              f"figures could not be written: {exc.strerror or exc}; free the space and run "
              f"'sweep report {output}'", file=sys.stderr)
        return 1
    done = len(store.rows)
    if not completed:
        print(f"\nsweep: interrupted after {done} of {total} runs; results so far in {output}. "
              "Run the same command again to resume.", file=sys.stderr)
        return 130
    print(f"\nsweep: {done} runs in {output} (runs.csv, runs.parquet, summary.md, figures/); "
          f"{wall:.1f} s wall", file=sys.stderr)
    print(text.split("## Paired")[0].split("## Convergence by")[0])
    output_lock.close()  # everything is written
    return 0


def cmd_replay(opts: argparse.Namespace) -> int:
    from visionpf_ros.experiment.bagdata import load_run
    from visionpf_ros.experiment.plots import plot_all, write_metrics
    from visionpf_ros.experiment.run import Case, Progress as CaseProgress, run_case

    stored_params = None
    try:
        if opts.spec.is_dir():  # a results folder: the sweep as it was run
            spec, stored_params = load_stored_spec(opts.spec)
        else:
            spec = load_spec(opts.spec)
        if opts.law not in LAWS:
            raise SpecError("--law", f"unknown law {opts.law!r} (known: {', '.join(LAWS)})")
        if opts.seed < 0:
            raise SpecError("--seed", f"must be >= 0, got {opts.seed}")
        spec = dataclasses.replace(spec, laws=(opts.law,), paired=True, seed=opts.seed, runs=1)
        params_file, jobs = build_jobs(spec, stored_params=stored_params)
    except (SpecError, OSError, ResultsError) as exc:
        print(f"sweep replay: {exc}", file=sys.stderr)
        return 2
    job = jobs[0]
    name = run_id(opts.seed, opts.law)
    output = (opts.output or Path("results") / f"replay_{spec.name}_{name}").resolve()
    try:
        output_lock = claim_output_folder(output, f"sweep replay {name}")
    except (OutputFolderInUse, OSError) as exc:
        print(f"sweep replay: {exc}", file=sys.stderr)
        return 2
    pf = _paramfile()
    base = pf.load_parameter_file(params_file)
    overrides = spec.task(opts.seed, node_values(base, "sim_node")).overrides[opts.law]
    case = Case(name, f"{opts.law}, seed {opts.seed}", overrides)
    print(f"sweep replay: {name} ({job.factors}) with the ROS nodes, recording to {output}",
          file=sys.stderr, flush=True)
    progress = CaseProgress(spec.duration, enabled=not opts.no_progress)
    # Its own DDS domain, as every ros-fidelity run of a sweep: another system on this
    # machine would otherwise be heard.
    from .ros_loop import exclusive_domain

    with exclusive_domain() as domain:
        try:
            result = run_case(case, base, output, spec.duration, opts.seed, None, progress,
                              0.0, spec.run_timeout, record_images=not opts.no_images,
                              domain_id=domain)
        finally:
            progress.close()
    run = load_run(result.bag_dir)
    plot_all([run], output)
    md, _, _ = write_metrics([run], output)
    print(f"sweep replay: bag {result.bag_dir}; figures and metrics in {output}")
    print(md)
    from visionpf_ros.experiment.track import evaluate

    sim = pf.node_parameters(pf.merge_trees(base, overrides), "sim_node")
    track = evaluate({name: result.bag_dir}, sim, output)  # None on the straight line
    if track is not None:
        print(f"\nTrack (curved path): {', '.join(str(p) for p in track[1].values())}\n")
        print(track[0])
    output_lock.close()  # everything is written
    return 0 if result.completed else 1


def cmd_report(opts: argparse.Namespace) -> int:
    folder = Path(opts.folder).resolve()
    spec_file = folder / "spec.yaml"
    if not spec_file.is_file():
        print(f"sweep report: {folder} is no sweep results folder (no spec.yaml)", file=sys.stderr)
        return 2
    try:
        spec, _ = load_stored_spec(folder)
    except (SpecError, ResultsError, OSError) as exc:
        print(f"sweep report: {exc}", file=sys.stderr)
        return 2
    store = ResultStore(folder)
    store.load()
    print(report(store, spec))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sweep", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run (or resume) a sweep")
    run.add_argument("spec", type=Path, help="sweep YAML (config/sweep.yaml is an example)")
    run.add_argument("--output", type=Path, default=None,
                     help="results folder (default results/sweep_<name>; the same folder resumes)")
    run.add_argument("--workers", type=int, default=2,
                     help="processes of the local Dask cluster (default 2)")
    where = run.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="use an existing Dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--scheduler-file", default=None, metavar="FILE",
                       help="use the scheduler described by this dask scheduler file")
    run.add_argument("--connect-timeout", type=float, default=5.0,
                     help="give up reaching the scheduler after this many seconds (default 5)")
    run.add_argument("--runs", type=int, default=None, help="override the file's number of seeds")
    run.add_argument("--fidelity", choices=FIDELITIES, default=None,
                     help="override the file's fidelity (core: no DDS; ros: the nodes)")
    run.add_argument("--retry-failed", action="store_true", help="run failed runs again")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    replay = sub.add_parser("replay", help="replay one run with the ROS nodes and record a bag")
    replay.add_argument("spec", type=Path,
                        help="the sweep YAML, or a sweep's results folder (its spec.yaml)")
    replay.add_argument("--seed", type=int, required=True)
    replay.add_argument("--law", required=True, help=f"one of {', '.join(LAWS)}")
    replay.add_argument("--output", type=Path, default=None)
    replay.add_argument("--no-images", action="store_true", help="do not record camera images")
    replay.add_argument("--no-progress", action="store_true")
    rep = sub.add_parser("report", help="redraw the tables, figures and summary of a folder")
    rep.add_argument("folder", type=Path)
    return parser


def main(args: Sequence[str] | None = None,
         closed_loop: plugins.ClosedLoop | None = None) -> int:
    """Run the ``sweep`` command; ``closed_loop`` replaces the installed plug-in (tests)."""
    argv = list(sys.argv[1:] if args is None else args)
    if argv and argv[0] not in COMMANDS and not argv[0].startswith("-"):
        argv.insert(0, "run")  # `sweep FILE` = `sweep run FILE`
    parser = build_parser()
    opts = parser.parse_args(argv)
    if opts.command is None:
        parser.print_help()
        return 2
    if opts.command == "run":
        if opts.workers < 1:
            parser.error("--workers must be >= 1")
        if not (opts.connect_timeout > 0 and math.isfinite(opts.connect_timeout)):
            parser.error("--connect-timeout must be > 0")
        return cmd_run(opts, closed_loop)
    if opts.command == "replay":
        return cmd_replay(opts)
    return cmd_report(opts)


if __name__ == "__main__":
    sys.exit(main())
