#!/usr/bin/env python3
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
Where the milliseconds of one sim second go in ``./run.sh experiment`` (one case, in-process).

    ./run.sh python bench/bench_profile.py [--duration 10] [--case adaptive] [--no-images]

Runs one experiment case with ``experiment.run_case``. Start-up is the wall time from the
case's start to the first spin of the system. From there to the end of the case (closing the
bag included) the executor's thread, where every node's callback runs, is under cProfile; each
function's own time goes to the part of the system its file belongs to (``PARTS``). The
recorder's writer thread (compression, zstd, disk) is measured by its CPU clock. Then the bag
is read back into figures as ``experiment.main`` does. Rows are per sim second, so they add up
to what one sim second costs; start-up and the figures are per case. cProfile slows
Python-heavy parts (each call costs ~0.1-1 us more): compare rows and runs with each other.

Where the wall time of the whole experiment goes (all cases, processes as ``experiment``
runs them, figures and metrics), phase by phase per case and for the parent:

    ./run.sh python bench/bench_profile.py --timeline [--duration 30] [--no-images] [--jobs N]

prints, per case, the wall seconds from the experiment's start at which its process ran its
first line, its nodes were ready, its simulator finished, its bag was closed and read back;
then the parent's figures and metrics, the CPU seconds of the parent and of the children, and
how many core-seconds this run did not use (cores x wall - its CPU; other jobs may have).

The simulator's and the recorder's parts without a profiler (their functions wrapped in the
calling thread's CPU clock, inclusive of what they call; the writer thread's image compression
and its whole CPU), per sim second of one case:

    ./run.sh python bench/bench_profile.py --parts [--duration 10] [--no-images]

The visualizer's own cost over a run (its callbacks and MarkerArrays, built and published, no
executor; odometry and ground truth at 50 Hz along y = x - 2 at 0.5 m/s, arrays at its
``publish_period``), per sim second, from whichever tree is on PYTHONPATH:

    ./run.sh python bench/bench_profile.py --visualizer [--duration 30]

The recorder's cost to the executor thread, before/after, alone (no ROS, little noise):

    ./run.sh python bench/bench_profile.py --handoff BASE_DIR . [--repeat 5]

runs, from each source tree in turn (alternated, in child processes), a thread that does the
executor's kind of work (pure Python, ``WORK_PER_MESSAGE``) between messages, releases the GIL
once per message (as the executor's wait does) and hands the
experiment's message mix (``HANDOFF_MIX`` per sim second) to that tree's ``BagWriter``; it
prints the wall time per sim second with the writer and without it (the difference is what
recording costs that thread: the hand-off and the GIL the writer thread holds).
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from visionpf_ros.bringup import params as paramfile  # noqa: E402
from visionpf_ros.bringup.system import default_params_file  # noqa: E402
from visionpf_ros.experiment import run as experiment  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from thread_cpu import from_first_spin, ThreadCpu  # noqa: E402

# (part, what a function's file or name must contain), first match wins
PARTS = (
    ("executor: wait, take, deserialise (C), dispatch", ("spin_once", "rclpy/executors",
                                                         "rclpy/experimental")),
    ("recording: queue hand-off to the writer thread", ("SimpleQueue",)),
    ("render (sim camera)", ("sim_node/render", "sim_node/floors", "<remap>",
                             "<addWeighted>")),
    ("physics", ("sim_node/physics", "pymunk", "sim_node/odometry")),
    ("simulator host, lockstep", ("sim_node/",)),
    ("detection", ("core/vision", "nodes/line_detector", "cv2.", "<connectedComponents",
                   "<pyrDown>", "<threshold>", "<morphologyEx>", "<cvtColor>",
                   "<line>", "<putText>", "<GaussianBlur>", "<HoughLines")),
    ("control", ("core/control", "nodes/controller", "nodes/lifecycle")),
    ("visualizer", ("core/viz", "nodes/visualizer")),
    ("recording (callbacks)", ("recording/", "nodes/recorder")),
    ("diagnostics", ("core/monitoring", "nodes/diagnostics")),
    ("messages: publish, take, (de)serialise", ("rclpy/publisher", "rclpy/subscription",
                                                "publish", "take", "serialize",
                                                "_rclpy_pybind11", "nodes/messages",
                                                "msg/_")),
    ("executor: dispatch and waiting (idle)", ("rclpy/", "nodes/runner", "nodes/realtime",
                                               "bringup/", "wait")),
)
OTHER = "other (numpy, Python, progress)"


def part_of(key: tuple[str, int, str]) -> str:
    """Return the part a pstats key (file, line, function) belongs to."""
    text = f"{key[0]}:{key[2]}"
    for part, needles in PARTS:
        if any(n in text for n in needles):
            return part
    return OTHER


class ProfiledProgress(experiment.Progress):
    """The experiment's progress hook: times the start-up, then turns the profiler on."""

    def __init__(self, total: float, profile: cProfile.Profile) -> None:
        super().__init__(total, enabled=False)
        self.profile = profile
        self.started = self.spinning = None

    def describe(self, text: str) -> None:  # run_case: just before the system is built
        self.started = time.perf_counter()

    def advance_to(self, done: float) -> None:  # run_case: on every spin
        if self.spinning is None:
            self.spinning = time.perf_counter()
            self.profile.enable()


class WriterClock:
    """CPU seconds of the recorder's writer threads (they are not under cProfile)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._seen: dict[int, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)

    def _watch(self) -> None:
        while not self._stop.wait(0.05):
            self.sample()

    def sample(self) -> None:
        for t in threading.enumerate():
            if "writer" in t.name.lower() or "bag" in t.name.lower():
                try:
                    cpu = time.clock_gettime(time.pthread_getcpuclockid(t.ident))
                except (OSError, TypeError):
                    continue
                self._seen[t.ident] = cpu
        self.seconds = sum(self._seen.values())

    def __enter__(self) -> "WriterClock":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


# the experiment's recorded messages per sim second (images: jpeg q35 as stored), bytes each
HANDOFF_MIX = ((490, 250), (20, 2000), (10, 30000), (10, 30000))
HANDOFF_SIM_SECONDS = 20
WORK_PER_MESSAGE = 200  # loop iterations (~10-20 us of Python) the executor does per message
HANDOFF_CHILD = r"""
import sys, tempfile, time
sys.path.insert(0, sys.argv[1])
from visionpf_ros.recording.bag_writer import BagWriter
mix, seconds, work, record = eval(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
plan = []
for kind, (count, size) in enumerate(mix):
    plan += [(f"/t{kind}", bytes(size))] * count
plan.sort(key=lambda m: hash(m[0]) % 7)  # interleave the topics
with tempfile.TemporaryDirectory() as tmp:
    writer = BagWriter(tmp + "/bag") if record == "1" else None
    for kind in range(len(mix)):
        if writer: writer.add_topic(f"/t{kind}", "std_msgs/msg/String")
    start, stamp = time.perf_counter(), 0
    for _ in range(seconds):
        for topic, data in plan:
            x = 0
            for i in range(work):
                x += i * i
            time.sleep(0)  # releases the GIL, as the executor's wait for the next event does
            stamp += 1000
            if writer: writer.write(topic, data, stamp)
    wall = time.perf_counter() - start
    if writer: writer.close()
print(wall / seconds)
"""


def handoff(trees: list[Path], repeat: int) -> int:
    """Print the executor-like thread's wall per sim second, with/without each tree's writer."""
    per_s = sum(n for n, _ in HANDOFF_MIX)
    print(f"recording hand-off: {per_s} messages per sim s, {HANDOFF_SIM_SECONDS} sim s per run, "
          f"trees alternated {repeat} times; load average {os.getloadavg()[0]:.1f} at start")
    results: dict[tuple[str, str], list[float]] = {}
    for _ in range(repeat):
        for tree in trees:
            for record in ("0", "1"):
                out = subprocess.run(
                    [sys.executable, "-c", HANDOFF_CHILD, str(tree), repr(HANDOFF_MIX),
                     str(HANDOFF_SIM_SECONDS), str(WORK_PER_MESSAGE), record],
                    check=True, capture_output=True, text=True).stdout
                results.setdefault((str(tree), record), []).append(float(out))
    print(f"{'tree':<28}{'no writer':>12}{'writer':>12}{'recording cost':>16}  "
          "(ms per sim s, medians)")
    for tree in trees:
        bare = 1e3 * statistics.median(results[str(tree), "0"])
        recorded = 1e3 * statistics.median(results[str(tree), "1"])
        print(f"{str(tree)[-28:]:<28}{bare:>12.1f}{recorded:>12.1f}{recorded - bare:>16.1f}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    return 0


def timeline(duration: float, images: bool, jobs: int | None) -> int:
    """Run every case as ``experiment`` does; print each phase's wall time and the CPU."""
    import resource

    from visionpf_ros.experiment import parallel
    from visionpf_ros.experiment.plots import plot_all, write_metrics

    def cpu(who: int) -> float:
        usage = resource.getrusage(who)
        return usage.ru_utime + usage.ru_stime

    cases = list(experiment.CASES.values())
    workers = experiment.case_workers(jobs, len(cases), live=False)
    load = os.getloadavg()[0]
    base = paramfile.load_parameter_file(default_params_file())
    with tempfile.TemporaryDirectory() as tmp:
        start, parent0, children0 = time.time(), cpu(resource.RUSAGE_SELF), \
            cpu(resource.RUSAGE_CHILDREN)
        jobs_ = [parallel.CaseJob(case, base, Path(tmp), duration, 0, None, 30 + 20 * duration,
                                  "warn", images) for case in cases]
        ended = parallel.run_cases(jobs_, workers, lambda done: None, lambda: False)
        received = time.time()
        runs = [run for _, case_runs in ended for run in case_runs]
        plot_all(runs, Path(tmp))
        write_metrics(runs, Path(tmp))
        finished = time.time()
    parent = cpu(resource.RUSAGE_SELF) - parent0
    children = cpu(resource.RUSAGE_CHILDREN) - children0
    wall = finished - start
    cores = os.cpu_count() or 1
    print(f"{len(cases)} cases x {duration:g} sim s, images {'on' if images else 'off'}, "
          f"{workers} at a time on {cores} cores; load average {load:.1f} at start, "
          f"{os.getloadavg()[0]:.1f} at the end")
    print("wall seconds from the start (spawned: the case's code begins, after its imports)")
    print("(built: its nodes are made; ready: they spin, once a slot is free; started: its sim "
          "time moves, +-0.05 s; start-up: spawned to built, then ready to started)")
    print(f"{'case':<14}{'spawned':>9}{'built':>8}{'ready':>8}{'started':>9}{'ran':>8}"
          f"{'closed':>8}{'read':>8}{'start-up':>12}{'run':>7}{'real time':>11}")
    for result, _ in ended:
        ph = {k: v - start for k, v in result.phases.items()}
        built, began = ph.get("built", ph["ready"]), ph.get("started", ph["ready"])
        run_s = ph["ran"] - began
        print(f"{result.case.name:<14}{ph['spawned']:9.2f}{built:8.2f}{ph['ready']:8.2f}"
              f"{began:9.2f}{ph['ran']:8.2f}{ph['closed']:8.2f}{ph['read']:8.2f}"
              f"{built - ph['spawned']:7.2f}+{began - ph['ready']:4.2f}"
              f"{run_s:7.2f}{result.sim_time / run_s:10.1f}x")
    print(f"parent: every case back at {received - start:.2f} s, figures 4-7 and metrics "
          f"{finished - received:.2f} s, done at {wall:.2f} s")
    print(f"CPU: parent {parent:.1f} s, children {children:.1f} s; not used by this run "
          f"{cores * wall - parent - children:.1f} of {cores * wall:.1f} core-seconds")
    return 0


def visualizer_cost(duration: float) -> int:
    """Print the visualizer's CPU per sim s over ``duration`` s of straight-line driving."""
    import math

    import rclpy
    from geometry_msgs.msg import PointStamped, PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.time import Time

    from visionpf_ros.nodes.visualizer import VisualizerNode
    from visionpf_ros.recording import cdr_fields

    context = Context()
    rclpy.init(context=context)
    node = VisualizerNode(context=context,
                          parameter_overrides=[Parameter("use_sim_time", value=True)])
    clock = node.get_clock()
    clock._set_ros_time_is_active(True)  # sim time set here, as the simulator's /clock would
    odom, pose, features = Odometry(), PoseStamped(), PointStamped()
    features.point.z = 1.0  # a line found (rho = theta = 0)
    period_ticks = round(node._params.config.publish_period / 0.01)
    cpu = 0.0
    for tick in range(int(round(duration / 0.01)) + 1):   # 100 Hz of sim time
        stamp = Time(nanoseconds=tick * 10_000_000)
        clock.set_ros_time_override(stamp)
        travelled = 0.005 * tick
        start = time.thread_time()
        if tick % 2 == 0:   # odometry and the true pose at 50 Hz
            for msg, p in ((odom, odom.pose.pose), (pose, pose.pose)):
                msg.header.stamp = stamp.to_msg()
                p.position.x = travelled / math.sqrt(2.0)
                p.position.y = -2.0 + travelled / math.sqrt(2.0)
                p.orientation.z, p.orientation.w = math.sin(math.pi / 8), math.cos(math.pi / 8)
            node._on_odom(cdr_fields.odometry_generic(odom))  # as its subscriptions read them
            node._on_true_pose(cdr_fields.pose_stamped_generic(pose))
        if tick and tick % period_ticks == 0:   # a frame's features, then the arrays
            features.header.stamp = stamp.to_msg()
            node._on_features(features)
            node._on_true_features(features)
            node._publish()
        cpu += time.thread_time() - start
    trace = len(node._views["world"].trace.points)
    node.destroy_node()
    rclpy.shutdown(context=context)
    print(f"visualizer: {1e3 * cpu / duration:.1f} ms CPU per sim s over {duration:g} sim s "
          f"(trace of {trace} points at the end); load average {os.getloadavg()[0]:.1f}")
    return 0


def private_domain():
    """
    Return (ROS domain, its lock) for a case run here: the given ROS_DOMAIN_ID, else a free one.

    Other sessions on this machine run the same system: in a shared domain they would hear
    each other's /clock and torques.
    """
    from visionpf_ros.bringup.domains import claim_ros_domain

    if "ROS_DOMAIN_ID" in os.environ:
        return None, None
    return claim_ros_domain()


def parts(duration: float, images: bool, case_name: str) -> int:
    """Run one case with ``TIMED_PARTS`` under the thread CPU clock; print ms per sim s."""
    from sim_node import messages, node, render, simulation
    from visionpf_ros.nodes import recorder
    from visionpf_ros.recording import image_compression

    timed_parts = (  # (label, owner, function), each timed inclusive of what it calls
        ("sim: wheel_torques callback (all below, lockstep)", node.SimNode, "_on_torque"),
        ("sim:   sensors due (truth, odometry, render)", simulation.Simulation, "sensors"),
        ("sim:     render", render.FloorRenderer, "render"),
        ("sim:     ground truth (nearest tape point)", simulation.Simulation, "track"),
        ("sim:   sensors published (fill + publish)", messages.SensorOutputs, "sensors"),
        ("sim:   /clock published", messages.SensorOutputs, "clock"),
        ("sim:   integration (physics)", simulation.Simulation, "step"),
        ("recorder: message callbacks", recorder.RecorderNode, "_on_message"),
        ("writer thread: image compression", image_compression, "compress_image_cdr"),
    )
    tally = ThreadCpu()
    spent, calls = tally.spent, tally.calls
    for label, owner, name in timed_parts:
        setattr(owner, name, tally.timed(label, getattr(owner, name)))

    base = paramfile.load_parameter_file(default_params_file())
    domain, _lock = private_domain()
    with tempfile.TemporaryDirectory() as tmp:
        start = from_first_spin(duration, tally, time.thread_time)
        with WriterClock() as writer:
            result = experiment.run_case(experiment.CASES[case_name], base, Path(tmp), duration,
                                         0, None, start, 0.0, 30 + 20 * duration,
                                         record_images=images, domain_id=domain)
            writer.sample()
        wall = time.perf_counter() - start.at[0]
        cpu = time.thread_time() - start.at[1]
    sim = result.sim_time
    per = 1e3 / sim
    print(f"case {case_name}, {sim:g} sim s, images {'on' if images else 'off'}, load average "
          f"{os.getloadavg()[0]:.1f}: executor thread {cpu * per:.0f} ms CPU per sim s "
          f"(wall {wall * per:.0f})")
    print(f"{'ms CPU per sim s':>17}{'calls/sim s':>12}{'us each':>9}  part (inclusive)")
    for label, *_ in timed_parts:
        print(f"{spent[label] * per:17.1f}{calls[label] / sim:12.1f}"
              f"{1e6 * spent[label] / max(calls[label], 1):9.1f}  {label}")
    print(f"{writer.seconds * per:17.1f}{'':12}{'':9}  writer thread: all its CPU")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=10.0, help="sim seconds")
    parser.add_argument("--case", choices=list(experiment.CASES), default="adaptive")
    parser.add_argument("--no-images", action="store_true")
    parser.add_argument("--top", type=int, default=0, help="also print the N costliest functions")
    parser.add_argument("--messages", action="store_true",
                        help="also print each topic's messages and each callback's calls "
                             "per sim second")
    parser.add_argument("--handoff", type=Path, nargs="+", default=None, metavar="DIR",
                        help="measure the recorder's cost to the executor thread per tree")
    parser.add_argument("--repeat", type=int, default=5, help="alternations with --handoff")
    parser.add_argument("--timeline", action="store_true",
                        help="the whole experiment's phases per case (processes as it runs)")
    parser.add_argument("--jobs", type=int, default=None, help="with --timeline: cases at once")
    parser.add_argument("--visualizer", action="store_true",
                        help="the visualizer's own CPU per sim s over --duration s")
    parser.add_argument("--parts", action="store_true",
                        help="the simulator's and the recorder's parts, thread CPU per sim s")
    opts = parser.parse_args()
    if opts.parts:
        return parts(opts.duration, not opts.no_images, opts.case)
    if opts.visualizer:
        return visualizer_cost(opts.duration)
    if opts.timeline:
        return timeline(opts.duration, not opts.no_images, opts.jobs)
    if opts.handoff:
        return handoff([t.resolve() for t in opts.handoff], opts.repeat)
    from visionpf_ros.recording.bag_reader import scan_bag

    base = paramfile.load_parameter_file(default_params_file())
    case = experiment.CASES[opts.case]
    from visionpf_ros.experiment.bagdata import load_run
    from visionpf_ros.experiment.plots import plot_all

    domain, _lock = private_domain()
    with tempfile.TemporaryDirectory() as tmp:
        profile = cProfile.Profile()
        progress = ProfiledProgress(opts.duration, profile)
        with WriterClock() as writer:
            result = experiment.run_case(case, base, Path(tmp), opts.duration, 0, None, progress,
                                         0.0, 30 + 20 * opts.duration,
                                         record_images=not opts.no_images, domain_id=domain)
            profile.disable()
            wall = time.perf_counter() - progress.spinning
            startup = progress.spinning - progress.started
            writer.sample()
        t = time.perf_counter()
        plot_all([load_run(result.bag_dir)], Path(tmp))
        plotting = time.perf_counter() - t
        bag_mb = sum(p.stat().st_size for p in result.bag_dir.iterdir()) / 1e6
        recorded = scan_bag(result.bag_dir).counts

    stats = pstats.Stats(profile)
    own: dict[str, float] = {}
    for key, (_, _, tottime, _, _) in stats.stats.items():
        own[part_of(key)] = own.get(part_of(key), 0.0) + tottime
    sim = result.sim_time
    print(f"case {case.name}, {sim:g} sim s, images {'off' if opts.no_images else 'on'}, "
          f"bag {bag_mb:.1f} MB; profiled wall {wall:.2f} s ({sim / wall:.1f}x real time)")
    print(f"{'part':48} {'ms per sim s':>12} {'share':>6}")
    rows = sorted(own.items(), key=lambda kv: -kv[1])
    rows.append(("recording: writer thread (compress, zstd, disk)", writer.seconds))
    total = sum(v for _, v in rows)
    for part, seconds in rows:
        print(f"{part:48} {1e3 * seconds / sim:12.1f} {100 * seconds / total:5.1f}%")
    print(f"{'sum (executor thread + writer thread)':48} {1e3 * total / sim:12.1f}")
    print(f"{'start-up: nodes, discovery, start gate (wall)':48} {1e3 * startup:9.0f} ms per case")
    print(f"{'figures 4-7 + metrics from the bag':48} {1e3 * plotting:9.0f} ms per case")
    if opts.top:  # the costliest functions of each part
        by_part: dict[str, list] = {}
        for key, (_, calls, tottime, _, _) in stats.stats.items():
            by_part.setdefault(part_of(key), []).append((tottime, calls, key))
        for part, entries in by_part.items():
            print(f"-- {part}")
            for tottime, calls, key in sorted(entries, reverse=True)[:opts.top]:
                print(f"   {1e3 * tottime / sim:8.1f} ms/sim s {calls:8d} calls  "
                      f"{Path(key[0]).name}:{key[1]}({key[2]})")
    if opts.messages:
        print_messages(stats, recorded, sim)
    return 0


def print_messages(stats: pstats.Stats, recorded: dict[str, int], sim: float) -> None:
    """Print each recorded topic's messages and the package's busiest functions per sim s."""
    print(f"-- messages per sim s, by topic (the bag's counts: what is published), "
          f"{sum(recorded.values()) / sim:.0f} in all")
    for topic, count in sorted(recorded.items(), key=lambda kv: -kv[1]):
        print(f"   {count / sim:8.1f}  {topic}")
    print("-- calls per sim s of the package's and rclpy's busiest functions "
          "(callbacks, publish, timers)")
    calls = [(n, key) for key, (_, n, _, _, _) in stats.stats.items()
             if any(part in key[0] for part in ("visionpf_ros/nodes", "sim_node/",
                                                "rclpy/publisher", "rclpy/timer",
                                                "rclpy/experimental", "recording/"))]
    for n, key in sorted(calls, reverse=True)[:25]:
        print(f"   {n / sim:8.1f}  {Path(key[0]).name}:{key[1]}({key[2]})")


if __name__ == "__main__":
    sys.exit(main())
