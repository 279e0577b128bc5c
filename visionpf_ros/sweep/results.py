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
The results folder of a sweep.

One JSON line per finished run (append-only, so a sweep that is interrupted or killed keeps
what it did), the runs table as CSV and Parquet, the spec.

    <output>/spec.yaml          the sweep as run (checked against on resume), with the
                                absolute paths of its file and its parameter file (so
                                ``sweep replay <output>`` and ``sweep report`` find them)
    <output>/runs.jsonl         one row per run, written as each run finishes
    <output>/runs.csv, runs.parquet   the same rows as a table (rewritten at the end)
    <output>/summary.md, figures/*.png
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, Iterable

import yaml

from .spec import SweepSpec

FIRST_COLUMNS = ("run_id", "seed", "law", "fidelity")
# columns that differ between two runs of the same sweep (timing and placement)
VOLATILE_COLUMNS = ("wall_time_s", "cpu_time_s", "started_at", "finished_at", "worker",
                    "ros_domain_id")


class ResultsError(ValueError):
    """The results folder belongs to another sweep."""


class ResultStore:
    """Rows of one sweep's results folder, keyed by run id."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.rows: dict[str, dict[str, Any]] = {}
        self._handle = None

    @property
    def jsonl(self) -> Path:
        return self.folder / "runs.jsonl"

    def open(self, spec: SweepSpec, params_file: str | Path = "") -> "ResultStore":
        """
        Create the folder or resume it; ResultsError if it holds a different sweep.

        ``params_file``: the parameter file the runs use, stored absolute in spec.yaml.
        """
        spec_file = self.folder / "spec.yaml"
        if spec_file.is_file():
            stored = yaml.safe_load(spec_file.read_text(encoding="utf-8")) or {}
            stored_identity = stored.get("identity", {})
            mine = json.loads(json.dumps(spec.identity()))
            diff = sorted(k for k in set(mine) | set(stored_identity)
                          if mine.get(k) != stored_identity.get(k))
            if diff:
                raise ResultsError(
                    f"{self.folder} holds a different sweep ({', '.join(diff)} differ); "
                    "give another --output to start a new one")
        self.folder.mkdir(parents=True, exist_ok=True)
        source = Path(spec.source)
        spec_file.write_text(yaml.safe_dump({
            "sweep": spec.as_yaml(),
            "identity": json.loads(json.dumps(spec.identity())),
            "source": str(source.resolve()) if source.is_file() else "",
            "params_file": str(Path(params_file).resolve()) if params_file else ""},
            sort_keys=False), encoding="utf-8")
        self.load()
        self._handle = self.jsonl.open("a", encoding="utf-8")
        return self

    def load(self) -> dict[str, dict[str, Any]]:
        """Read runs.jsonl (a half-written last line of a killed sweep is ignored)."""
        self.rows = {}
        if self.jsonl.is_file():
            for line in self.jsonl.read_text(encoding="utf-8").splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue
                self.rows[row["run_id"]] = row
        return self.rows

    def add(self, rows: Iterable[dict[str, Any]]) -> None:
        assert self._handle is not None, "open() first"
        try:
            for row in rows:
                self.rows[row["run_id"]] = row
                self._handle.write(json.dumps(row, allow_nan=True) + "\n")
            self._handle.flush()
        except OSError:
            # A full disk: what is in the file stays; the buffer that could not be written
            # goes (closing would try it again), and the error goes to the caller once.
            handle, self._handle = self._handle, None
            try:
                handle.close()
            except OSError:
                pass
            raise

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def sorted_rows(self) -> list[dict[str, Any]]:
        return sorted(self.rows.values(), key=lambda r: (r["seed"], r["law"]))

    def write_tables(self) -> tuple[Path, Path]:
        """runs.csv and runs.parquet of every row (seed, law order)."""
        return write_tables(self.sorted_rows(), self.folder)


def columns(rows: list[dict[str, Any]]) -> list[str]:
    names = list(FIRST_COLUMNS)
    for row in rows:
        names += [k for k in row if k not in names]
    return names


def write_tables(rows: list[dict[str, Any]], folder: Path) -> tuple[Path, Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = columns(rows)
    csv_path, parquet_path = folder / "runs.csv", folder / "runs.parquet"
    with csv_path.open("w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(names)
        for row in rows:
            writer.writerow([_cell(row.get(n)) for n in names])
    table = {}
    for n in names:
        values = [row.get(n) for row in rows]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) or v is None
               for v in values) and any(isinstance(v, float) for v in values):
            values = [math.nan if v is None else float(v) for v in values]
        elif any(isinstance(v, str) for v in values):
            values = [None if v is None else str(v) for v in values]
        table[n] = values
    pq.write_table(pa.table(table), parquet_path)
    return csv_path, parquet_path


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value)
    return "" if value is None else value


def load_stored_spec(folder: str | Path) -> tuple[SweepSpec, Path | None]:
    """
    Return the sweep a results folder holds and its parameter file (None: not recorded).

    OSError when there is no spec.yaml, ResultsError when it is no sweep's.
    """
    from .spec import parse_spec

    spec_file = Path(folder) / "spec.yaml"
    stored = yaml.safe_load(spec_file.read_text(encoding="utf-8"))
    if not isinstance(stored, dict) or not isinstance(stored.get("sweep"), dict):
        raise ResultsError(f"{spec_file} holds no sweep")
    source = stored.get("source") or str(spec_file)
    spec = parse_spec(stored["sweep"], source)
    params = stored.get("params_file") or ""
    return spec, (Path(params) if params else None)
