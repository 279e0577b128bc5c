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
Calibrate the tape finder's confidence on the dev seeds: one command, re-run after any change.

    .venv/bin/python bench/calibrate_confidence.py [--rounds 2] [--dumps DIR]
        [--cache DIR | --cache SET=DIR ...] [--check-only] [--drop FEATURE,...] [--fit-only]
        [--reported-only] [--terms MOUNT=TERM+...]

Dumps the evidence of every dev set's best line with ``min_confidence`` 0 (the floors bench's
realistic, downward, unknown and told, and straight sets, 300 frames each; the node bench in
process, 200 frames), then fits ``visionpf_ros/core/vision/tape/confidence.json`` on them
(``fit_confidence.py``: held-out check on the odd frames first, the expected calibration error
per set and camera mode). A second round dumps again with the new model, whose best lines may
be other candidates, and fits on both rounds' dumps. ``--cache`` names the folders keeping the
generated frames (one for all, or per set: realistic, downward, straight, node).
``--check-only`` dumps once and reports the model in use, fitting nothing. ``--drop`` holds
the named features at weight 0 (``fit_confidence.py --drop``). ``--fit-only`` dumps nothing:
it fits on the dumps of all rounds already in ``--dumps`` (to compare variants of the fit).
``--reported-only`` dumps once and refits only the reported line's calibration (per mount, on
the finder's score: ``fit_confidence.py --reported-only``), keeping the evidence weights: the
step to re-run after a change to the centreline's features or their covariance (~5 minutes).
"""

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIT = ROOT / "visionpf_ros" / "core" / "vision" / "tape" / "fit_confidence.py"
FLOOR_SETS = {"realistic": "unknown", "downward": "unknown,told", "straight": "unknown"}


def dump(name: str, cache: str, out: Path) -> None:
    """Dump one dev set's best lines (min_confidence 0) into ``out``."""
    extra = ["--cache", cache] if cache else []
    if name == "node":
        cmd = ["bench/bench_detector_node.py", "--in-process", "--frames", "200",
               "--detectors", "fit=tree", "--set", "min_confidence=0.0"]
    else:
        cmd = ["bench/bench_detector_floors.py", "--set", name, "--frames", "300",
               "--baselines", "", "--modes", FLOOR_SETS[name],
               "--detectors", "fit=tree:min_confidence=0.0"]
    print(f"calibrate_confidence: dumping {name} into {out}", flush=True)
    subprocess.run([sys.executable, *cmd, *extra, "--dump-evidence", str(out)], cwd=ROOT,
                   check=True, stdout=subprocess.DEVNULL)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--dumps", default="/tmp/calibrate_confidence",
                        help="folder for the dumps (kept, for inspection)")
    parser.add_argument("--cache", action="append", default=[], metavar="[SET=]DIR")
    parser.add_argument("--check-only", action="store_true")
    parser.add_argument("--drop", default="", metavar="FEATURE,...",
                        help="features held at weight 0")
    parser.add_argument("--fit-only", action="store_true",
                        help="fit on the dumps already in --dumps; dump nothing")
    parser.add_argument("--reported-only", action="store_true",
                        help="one dump; keep the evidence weights, fit the reported line's "
                        "calibration only (re-run after a change to the centreline features)")
    parser.add_argument("--terms", action="append", default=[], metavar="MOUNT=TERM+...",
                        help="the reported line's terms per mount (fit_confidence.py --terms)")
    args = parser.parse_args()
    caches = {"": ""}
    for entry in args.cache:
        name, _, folder = entry.rpartition("=")
        caches[name] = folder
    folder = Path(args.dumps)
    folder.mkdir(parents=True, exist_ok=True)
    drop = ["--drop", args.drop] if args.drop else []
    drop += ["--reported-only"] if args.reported_only else []
    drop += [f"--terms={t}" for t in args.terms]
    if args.fit_only:
        files = sorted(folder.glob("round*_*.csv"))
        if not files:
            print(f"calibrate_confidence: --fit-only: no round*_*.csv dumps in {folder}",
                  file=sys.stderr)
            return 2
        return subprocess.run([sys.executable, str(FIT), *map(str, files), *drop], cwd=ROOT,
                              check=False).returncode
    files: list[Path] = []
    rounds = 1 if args.check_only or args.reported_only else max(args.rounds, 1)
    for round_ in range(1, 1 + rounds):
        for name in [*FLOOR_SETS, "node"]:
            out = folder / f"round{round_}_{name}.csv"
            dump(name, caches.get(name, caches[""]), out)
            files.append(out)
        fit = [sys.executable, str(FIT), *map(str, files), *drop]
        last = round_ == rounds
        result = subprocess.run(fit + (["--check-only"] if args.check_only else []), cwd=ROOT,
                                check=False, stdout=None if last else subprocess.DEVNULL)
        if result.returncode:
            return result.returncode
    return 0


if __name__ == "__main__":
    sys.exit(main())
