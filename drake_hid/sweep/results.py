"""A sweep's results: `DIR/results.json` (every run's record) and `DIR/results.csv` (a row per
run), both rewritten whole, in run order, each time a run finishes.

A CSV row is the run's index and key, its columns (`SweepRun.columns`), its seed, every scalar
of its summary under its dotted name (`pushes.0.com_excursion_m`), its `error`; then what
differs between two executions of the same run: `wall_time_s`, `worker` and the summary's
timings as `timing.<name>` (`timing.tick_ms_median`). So everything up to `error` is the
physics, which the same sweep reproduces figure for figure on any number of workers
(`physics_columns`, `compare`).

`results.json` is what a resumed sweep reads: a run whose record is there (with the run's key)
is not run again.
"""

from __future__ import annotations

import csv
import json
import math
import os
import pathlib
import re

from drake_hid.errors import SweepError

RESULTS_JSON = "results.json"
RESULTS_CSV = "results.csv"
# Summary entries measured on the clock, not computed from the simulation.
_TIMING_NAME = re.compile(r"(^|_)ms(_|$)")
_TIMING_KEYS = {"realtime_factor", "wall_time_s"}
# Columns after `error`: the execution's, not the run's.
EXECUTION_COLUMNS = ("wall_time_s", "worker")


def is_timing(name: str) -> bool:
    """Whether the summary entry at dotted `name` is a clock measurement (tick and solve times
    [ms], real-time factor, wall time)."""
    return any(_TIMING_NAME.search(part) or part in _TIMING_KEYS for part in name.split("."))


def flatten_summary(summary) -> dict:
    """Every scalar of a summary under its dotted name (list items by index)."""
    out = {}

    def walk(value, name):
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, f"{name}.{key}" if name else str(key))
        elif isinstance(value, (list, tuple)):
            for k, item in enumerate(value):
                walk(item, f"{name}.{k}")
        else:
            out[name] = value

    walk(summary or {}, "")
    return out


def csv_row(record: dict) -> tuple:
    """(physics, execution): a record's CSV cells as two ordered mappings."""
    physics = {"run": record["run"], "run_key": record["run_key"]}
    physics.update(record.get("columns", {}))
    physics["seed"] = record.get("seed")
    timing = {"wall_time_s": record.get("wall_time_s"), "worker": record.get("worker")}
    for name, value in flatten_summary(record.get("summary")).items():
        if is_timing(name):
            timing[f"timing.{name}"] = value
        else:
            clash = name in physics or name == "error"
            physics[f"summary.{name}" if clash else name] = value
    physics["error"] = record.get("error")
    return physics, timing


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # every digit: a float reads back the same
    return str(value)


def _union(rows) -> list:
    names, seen = [], set()
    for row in rows:
        for name in row:
            if name not in seen:
                seen.add(name)
                names.append(name)
    return names


def write_csv(records, path) -> None:
    """The records (in run order) as a CSV file, written atomically."""
    rows = [csv_row(record) for record in records]
    # `error` ends the physics, after the summary entries only some runs have.
    physics = [name for name in _union(p for p, _ in rows) if name != "error"] + ["error"]
    execution = _union(t for _, t in rows)
    columns = physics + [name for name in execution if name not in physics]
    _write_atomically(path, lambda file: _csv_lines(file, columns, rows))


def _csv_lines(file, columns, rows):
    writer = csv.writer(file, lineterminator="\n")
    writer.writerow(columns)
    for physics, timing in rows:
        cells = {**timing, **physics}
        writer.writerow([_cell(cells.get(name)) for name in columns])


def _write_atomically(path, write) -> None:
    path = pathlib.Path(path)
    temporary = path.with_name(f".{path.name}.tmp")
    with open(temporary, "w", newline="") as file:
        write(file)
        file.flush()
        os.fsync(file.fileno())
    os.replace(temporary, path)


def _parse(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def read_csv(path) -> list:
    """A results CSV's rows as mappings column -> value (numbers and booleans parsed, an empty
    cell None)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise SweepError(f"results file {str(path)!r} does not exist")
    with open(path, newline="") as file:
        reader = csv.DictReader(file)
        return [{name: _parse(value) for name, value in row.items()} for row in reader]


def read_records(path) -> list:
    """The run records (in run order) of a sweep's results: a results directory or its
    results.json."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / RESULTS_JSON
    if not path.is_file():
        raise SweepError(f"no sweep results at {str(path)!r} (a sweep's --out holds "
                         f"{RESULTS_JSON})")
    try:
        return json.loads(path.read_text())["runs"]
    except (ValueError, KeyError, TypeError) as error:
        raise SweepError(f"{path} is not a sweep's results ({error})") from None


def physics_columns(columns) -> list:
    """The columns that two executions of a sweep must agree on (all but the execution's)."""
    return [name for name in columns if name not in EXECUTION_COLUMNS
            and not name.startswith("timing.")]


def compare(rows_a, rows_b) -> list:
    """The differences between two results' physics (empty when they agree figure for figure):
    one message per row missing from one side or per cell that differs."""
    by_run_a = {row["run"]: row for row in rows_a}
    by_run_b = {row["run"]: row for row in rows_b}
    problems = [f"run {run}: only in the first" for run in sorted(set(by_run_a) - set(by_run_b))]
    problems += [f"run {run}: only in the second" for run in sorted(set(by_run_b) - set(by_run_a))]
    for run in sorted(set(by_run_a) & set(by_run_b)):
        a, b = by_run_a[run], by_run_b[run]
        for name in physics_columns(_union([a, b])):
            x, y = a.get(name), b.get(name)
            if x != y and not (isinstance(x, float) and isinstance(y, float)
                               and math.isnan(x) and math.isnan(y)):
                problems.append(f"run {run}: {name} {x!r} != {y!r}")
    return problems


class ResultStore:
    """The records of a sweep's finished runs in `out_dir`, written as they come.

    Opening a directory that already holds results reads them (a resumed sweep); a record whose
    run is in the sweep but whose key is not that run's (another sweep, or the scenario or its
    file changed since) is an error, before anything runs.
    """

    def __init__(self, out_dir, sweep):
        self.out_dir = pathlib.Path(out_dir)
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise SweepError(f"--out {str(self.out_dir)!r} is a file; give a directory")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.sweep = sweep
        self._runs = {run.index: run for run in sweep.runs}
        self.records = {}
        path = self.out_dir / RESULTS_JSON
        if path.is_file():
            self._read(path)
        elif (self.out_dir / RESULTS_CSV).is_file():
            raise SweepError(f"{self.out_dir} has {RESULTS_CSV} but no {RESULTS_JSON}, which a "
                             f"resumed sweep reads; move the CSV away or give another --out")

    def _read(self, path) -> None:
        try:
            data = json.loads(path.read_text())
            records = data["runs"]
        except (ValueError, KeyError, TypeError) as error:
            raise SweepError(f"{path} is not a sweep's results ({error}); give another --out") \
                from None
        keys = {run.index: run.key for run in self.sweep.runs}
        for record in records:
            run = record.get("run")
            if run in keys and record.get("run_key") != keys[run]:
                raise SweepError(
                    f"{path} holds a run {run} that is not this sweep's run {run} (its scenario, "
                    f"its overrides, the scenario file's entry or a default of the code "
                    f"differ: key "
                    f"{record.get('run_key')} != {keys[run]}); give another --out, or delete "
                    f"{self.out_dir} to start again")
            self.records[run] = record

    def done(self, retry_errors: bool = False) -> set:
        """The indices of the sweep's runs that have a record (with `retry_errors`, only
        those without an error)."""
        indices = {run.index for run in self.sweep.runs}
        return {run for run, record in self.records.items() if run in indices
                and not (retry_errors and record.get("error"))}

    def add(self, record: dict) -> None:
        """Stores a finished run's record (from `worker.run_one`), with its run's columns,
        seed and override text, and rewrites both files."""
        run = self._runs[record["run"]]
        self.records[run.index] = {
            "run": run.index, "run_key": run.key, "columns": run.columns, "seed": run.seed,
            "scenario_text": run.scenario_text, "error": record["error"],
            "summary": record["summary"], "wall_time_s": record["wall_time_s"],
            "worker": record["worker"], "traceback": record["traceback"]}
        self.write()

    def ordered(self) -> list:
        return [self.records[run] for run in sorted(self.records)]

    def write(self) -> None:
        sweep = self.sweep
        data = {"sweep": {"source": sweep.source, "description": sweep.description,
                          "scenario": {"file": str(sweep.scenario_file),
                                       "name": sweep.scenario_name,
                                       "scenario_text": sweep.scenario_text}},
                "runs": self.ordered()}
        _write_atomically(self.out_dir / RESULTS_JSON,
                          lambda file: json.dump(data, file, indent=1))
        write_csv(self.ordered(), self.out_dir / RESULTS_CSV)
