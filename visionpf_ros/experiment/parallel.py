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
The experiment's cases side by side, one process per case (``experiment --jobs N``).

The cases are independent lockstep runs, so each one gives the same bag and the same metrics
in its own process as one after another in this one. Each child claims its own private ROS
domain (the cases must not hear each other), records its bag and reads it back
(``load_run``), so the parent only draws the figures. Children are spawned, not forked: the
parent may already hold rclpy or Dask threads. Ctrl-C reaches every child of the terminal's
process group; a SIGTERM to the parent is passed on. Either way each child closes its bag.

One case more than run at once is started ahead (``AHEAD``): while the others run, its
process imports, builds its nodes and spins them up to the simulator's last start gate
(peers found, the recorder subscribed), then waits there without spinning until a slot frees
(lockstep: its sim time stays 0), so its start-up is off the wall clock's path.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

POLL_S = 0.05   # how often the parent looks at its children
AHEAD = 1       # cases started ahead of their turn (built, waiting for a slot)
# One case per core: numpy's OpenBLAS would start a thread per core in every child, and after
# each call those threads spin (sched_yield) on the cores the other cases need (about 7 % of a
# case's CPU, docs/benchmarks.md section 10.4). A user's own setting wins.
CHILD_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1"}


@dataclass(frozen=True)
class CaseJob:
    """What a child needs to run one case (picklable)."""

    case: Any
    base: Any
    output: Path
    duration: float
    seed: int
    v_d: float | None
    wall_timeout: float
    log_level: str
    record_images: bool


class CaseFailed(Exception):
    """A child could not run its case: ``kind`` is 'parameters', 'plugin' or 'crash'."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


class _SharedProgress:
    """The ``Progress`` interface of ``run_case``, written into a shared double."""

    def __init__(self, value: Any) -> None:
        self._value = value

    def describe(self, text: str) -> None:
        pass

    def advance_to(self, done: float) -> None:
        self._value.value = done


def _wait_for(go: Any, stop: list[int]) -> bool:
    """Block until ``go`` is set (True) or a stop signal came (False)."""
    while not stop:
        if go.wait(POLL_S):
            return True
    return False


def _child(job: CaseJob, conn: Any, done: Any, go: Any) -> None:
    started = time.time()
    # first of all: a stop that comes while this process still imports ends the case cleanly
    stop: list[int] = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda number, _frame: stop.append(number))
    from visionpf_ros import plugins
    from visionpf_ros.bringup.domains import claim_ros_domain
    from visionpf_ros.bringup.system import NodeConfigurationError
    from visionpf_ros.experiment.bagdata import load_run
    from visionpf_ros.experiment.run import run_case

    try:
        domain, lock = claim_ros_domain()   # held until this process ends
        if lock is None:
            conn.send(("crash", "no free private ROS domain for a parallel case: every "
                       "domain 1..100 is held (run with --jobs 1)"))
            return
        result = run_case(job.case, job.base, job.output, job.duration, job.seed, job.v_d,
                          _SharedProgress(done), 0.0, job.wall_timeout, job.log_level,
                          job.record_images, lambda: bool(stop), domain,
                          wait_for_slot=lambda: _wait_for(go, stop))
        runs = [load_run(bag, namespace=robot or "/") for robot, bag in result.bags.items()]
        result.phases = {"spawned": started, **result.phases, "read": time.time()}
        conn.send(("ok", (result, runs)))
    except NodeConfigurationError as exc:
        conn.send(("parameters", str(exc)))
    except plugins.PluginError as exc:
        conn.send(("plugin", str(exc)))
    except Exception as exc:  # noqa: BLE001 - reported by the parent in one line
        conn.send(("crash", f"{type(exc).__name__}: {exc}"))


@contextlib.contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """Set the variables of ``values`` that are not set, for the block's duration."""
    added = [name for name in values if name not in os.environ]
    os.environ.update({name: values[name] for name in added})
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


def run_cases(jobs: Sequence[CaseJob], workers: int, advance_to: Callable[[float], None],
              stop_requested: Callable[[], bool],
              warm_up: Callable[[list[Any]], None] | None = None
              ) -> list[tuple[Any, list[Any]]]:
    """
    Run every job, at most ``workers`` at once; return (CaseResult, [RunData]) in job order.

    Up to ``AHEAD`` more cases are started and built, each let run when a slot frees (in job
    order). When a stop is requested no case starts any more and the started ones are told to
    stop (their bags are closed); the cases that ended are returned. Raises CaseFailed for the
    first case (in order) whose child failed, once every child has answered or ended. A child
    that answered may still be exiting on return (multiprocessing joins it at this process's
    exit).

    ``warm_up(runs)`` (the figures' warm-up, say) runs on a thread of this process with the
    first case's runs once fewer cases run than ``workers`` (a core is free), and has ended on
    return.
    """
    context = multiprocessing.get_context("spawn")
    waiting = list(range(len(jobs)))
    running: dict[int, tuple[Any, Any]] = {}   # started, not answered (held ones too)
    done = [context.Value("d", 0.0, lock=False) for _ in jobs]
    go = [context.Event() for _ in jobs]   # set: the case may run
    answers: dict[int, tuple[str, Any]] = {}
    exiting: list[Any] = []   # answered; their interpreter and DDS still shut down (~0.3-1 s)
    told_to_stop = False
    warming: threading.Thread | None = None
    while waiting or running:
        while waiting and len(running) < workers + AHEAD and not stop_requested():
            index = waiting.pop(0)
            receive, send = context.Pipe(duplex=False)
            process = context.Process(target=_child,
                                      args=(jobs[index], send, done[index], go[index]),
                                      name=f"experiment-case-{index}", daemon=False)
            with _environment(CHILD_ENVIRONMENT):   # read by the child as it starts
                process.start()
            send.close()
            running[index] = (process, receive)
        if not stop_requested():
            for index in sorted(running)[:workers]:   # the first started run, the rest wait
                go[index].set()
        if stop_requested():
            waiting.clear()
            if not told_to_stop:
                for process, _ in running.values():
                    if process.pid is not None:
                        os.kill(process.pid, signal.SIGINT)
                told_to_stop = True
        for index, (process, receive) in list(running.items()):
            alive = process.is_alive()   # before the poll: an answer sent before exit stays
            answer = None
            if receive.poll():
                try:
                    answer = receive.recv()
                except EOFError:
                    answer = None
            if answer is None and alive:
                continue
            if answer is None:
                process.join()
            else:  # its bag is closed and read: the next case need not wait for its exit
                exiting.append(process)
            receive.close()
            answers[index] = answer or ("crash", f"its process ended with code {process.exitcode}")
            del running[index]
        ok = [payload for kind, payload in answers.values() if kind == "ok"]
        if warm_up is not None and warming is None and ok and not waiting \
                and len(running) < workers and not stop_requested():
            warming = threading.Thread(target=warm_up, args=(ok[0][1],), name="warm-up",
                                       daemon=True)
            warming.start()
        advance_to(sum(d.value for d in done))
        exiting = [process for process in exiting if process.is_alive()]   # reaps the ended
        if running:
            time.sleep(POLL_S)
    if warming is not None:
        warming.join()
    for index in sorted(answers):
        kind, payload = answers[index]
        if kind != "ok":
            raise CaseFailed(kind, f"case {jobs[index].case.name}: {payload}")
    return [answers[i][1] for i in sorted(answers)]
