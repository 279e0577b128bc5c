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
What a Dask worker runs: the runs of one seed, each turned into one row of the table.

A job carries everything a run needs (the full parameter tree per law), so a worker on any
machine needs only the installed package. A run that raises, times out or produces NaN is
a row with ``verdict = failed`` and its ``error``; it never stops the sweep.
"""
from __future__ import annotations

import ctypes
import math
import os
import socket
import time
import traceback
from dataclasses import asdict, dataclass, field
from typing import Any

from visionpf_ros import plugins
from visionpf_ros.bringup.system_spec import SYSTEM
from visionpf_ros.core.run_metrics import (RunTrace, reversed_settling_time, settling_band,
                                           trace_metrics)
from visionpf_ros.experiment.track import tape_path

from .spec import node_values, run_id

# converged: onto the line in its direction of travel; reversed: onto the line, travelling
# it the other way; not_converged: neither by the end; failed: exception, timeout or NaN
VERDICTS = ("converged", "reversed", "not_converged", "failed")
METRIC_COLUMNS = ("settling_time_s", "iae_rho_s", "final_rho", "final_theta_rad",
                  "peak_torque_nm", "rms_torque_nm")
# the track metrics of curved worlds (NaN on the paper's line; end_overshoot_m: open tapes)
TRACK_COLUMNS = ("cross_track_rms_cm", "cross_track_max_cm", "end_overshoot_m",
                 "saturated_ticks_pct")
ESTIMATE_COLUMNS = ("final_gamma", "final_q1", "final_q2", "final_q3", "final_q4")


@dataclass(frozen=True)
class Job:
    """The runs of one seed (one per law still to do)."""

    seed: int
    factors: dict[str, Any]
    trees: dict[str, dict[str, dict[str, Any]]]  # law -> node -> parameters
    fidelity: str
    run_timeout: float
    # the core fidelity's closed loop (picklable); None: the installed plug-in (the simulator's)
    closed_loop: plugins.ClosedLoop | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # copied into every row


_configured = False
# glibc mallopt parameters: a run allocates and frees image-sized arrays (0.3-16 MB) at
# every frame; below these sizes the heap keeps them instead of mapping fresh pages.
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD = 32 << 20  # [bytes] glibc's maximum on 64-bit
TRIM_THRESHOLD = 128 << 20  # [bytes]


def keep_freed_memory() -> bool:
    """
    Let glibc reuse freed large arrays (True when set; False where there is no glibc).

    A Dask nanny starts its worker with ``MALLOC_TRIM_THRESHOLD_`` set, which also fixes
    glibc's mmap threshold at 128 kB: every frame's arrays were then fresh mappings, with
    page faults worth more than half a run's CPU time (0.8 s of 2.4 s per 30 s run).
    The results do not depend on it.
    """
    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
                    and libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    except (OSError, AttributeError):
        return False


def _configure_process() -> None:
    """
    Set up a worker process once.

    One OpenCV thread (the sweep is parallel across runs; the results do not depend on it),
    freed memory kept for reuse (:func:`keep_freed_memory`) and localhost-only DDS discovery.
    """
    global _configured
    if _configured:
        return
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    keep_freed_memory()
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:
        pass
    _configured = True


def warm_up(fidelity: str = "core") -> None:
    """Import what a run needs (a fresh worker otherwise pays it in its first run)."""
    _configure_process()
    if fidelity == "core":
        plugins.closed_loop()
    else:
        from . import ros_loop  # noqa: F401
    import visionpf_ros.nodes.controller  # noqa: F401


def _run_trace(job: Job, tree: dict[str, dict[str, Any]]) -> tuple[RunTrace, dict[str, Any]]:
    if job.fidelity == "core":
        loop = job.closed_loop or plugins.closed_loop()
        trace = loop.run(*(node_values(tree, node) for node in SYSTEM.closed_loop),
                         wall_timeout=job.run_timeout)
        return trace, {}
    from . import ros_loop

    with ros_loop.exclusive_domain() as domain:
        return ros_loop.run(tree, wall_timeout=job.run_timeout, domain_id=domain), \
            {"ros_domain_id": domain}


def _row(job: Job, law: str, tree: dict[str, dict[str, Any]]) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": run_id(job.seed, law), "seed": job.seed, "law": law,
                           "fidelity": job.fidelity, **job.factors}
    started, cpu = time.time(), time.process_time()
    error = ""
    metrics: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    trace = RunTrace()
    path = None
    try:
        path = tape_path(node_values(tree, "sim_node"))  # the settling band follows the tape
        trace, extra = _run_trace(job, tree)
        values = asdict(trace_metrics(trace, row["run_id"], path))
        metrics = {k: values[k] for k in (*METRIC_COLUMNS, *TRACK_COLUMNS)}
        metrics.update({f"final_{k}": values[k] for k in ("gamma", "q1", "q2", "q3", "q4")})
        if not trace.completed:
            error = f"incomplete: stopped at sim t = {trace.sim_time:.2f} s"
        else:
            checked = ("iae_rho_s", "final_rho", "final_theta_rad", "peak_torque_nm",
                       "rms_torque_nm", *ESTIMATE_COLUMNS)
            bad = [k for k in checked if not math.isfinite(metrics[k])]
            if bad:
                error = f"NaN in {', '.join(bad)}"
    except Exception as exc:  # noqa: BLE001 - any failure of one run is recorded, not raised
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" ({tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
        error = f"{type(exc).__name__}: {exc}{where}"
    if error:
        verdict = "failed"
    elif math.isfinite(metrics["settling_time_s"]):
        verdict = "converged"
    elif math.isfinite(reversed_settling_time(trace, path)):
        verdict = "reversed"
        metrics["reversed_settling_s"] = reversed_settling_time(trace, path)
    else:
        verdict = "not_converged"
    row.update({"verdict": verdict, "error": error})
    columns = (*METRIC_COLUMNS, "reversed_settling_s", *ESTIMATE_COLUMNS, *TRACK_COLUMNS)
    row.update({k: metrics.get(k, math.nan) for k in columns})
    row.update({"line_frames": trace.frames_with_line, "frames": trace.frames,
                "sim_time_s": trace.sim_time, "wall_time_s": time.time() - started,
                "cpu_time_s": time.process_time() - cpu, "started_at": started,
                "finished_at": time.time(), "worker": f"{socket.gethostname()}:{os.getpid()}",
                "ros_domain_id": extra.get("ros_domain_id", -1), **job.extra})
    row["heading_band_rad"] = settling_band(path)  # the settling criterion's |theta| band
    return row


def execute(job: Job) -> list[dict[str, Any]]:
    """Run every law of ``job``; one row each (failures included)."""
    _configure_process()
    return [_row(job, law, tree) for law, tree in job.trees.items()]
