"""What a worker runs: one run of a sweep, from data that travels with it.

A `RunTask` carries the scenario file's contents (as read when the sweep was loaded and
checked), so a worker on another machine needs drake_hid installed but not the sweep's files,
and an edit of the file during a sweep changes none of its runs.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import dataclass

import numpy as np

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import ScenarioFile
from drake_hid.sim.simulation import run_scenario


@dataclass(frozen=True)
class RunTask:
    """One run as a worker gets it (see `spec.SweepRun`)."""

    index: int
    key: str
    scenario_file: str
    scenario_file_text: str
    scenario_name: str
    scenario_text: str


def run_tasks(sweep, runs) -> list:
    """The RunTasks of `runs` (SweepRuns of `sweep`)."""
    return [RunTask(index=run.index, key=run.key, scenario_file=str(sweep.scenario_file),
                    scenario_file_text=sweep.scenario_file_text,
                    scenario_name=sweep.scenario_name, scenario_text=run.scenario_text)
            for run in runs]


def _plain(value):
    """The summary as JSON data: numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def run_one(task: RunTask, meshcat=None) -> dict:
    """Loads the run's scenario and simulates it (`drake_hid.sim.simulation.run_scenario`).

    Returns:
        The run's record: `run` (its index), `run_key`, `summary` (the run's summary, or None
        if it raised), `error` (None, or the exception's type and message), `traceback`,
        `wall_time_s` (loading, building and simulating [s]) and `worker` (host:pid). A run
        that raises is a record with its error, never an exception here.
    """
    start = time.perf_counter()
    record = {"run": task.index, "run_key": task.key, "summary": None, "error": None,
              "traceback": None}
    try:
        scenario = ScenarioFile(task.scenario_file, text=task.scenario_file_text).load(
            task.scenario_name, task.scenario_text)
        built = build_diagram(scenario, meshcat=meshcat, record=True) if meshcat else None
        result = run_scenario(scenario, meshcat=meshcat, built=built,
                              live_view=meshcat is not None)
        record["summary"] = _plain(result.summary)
    except (Exception, SystemExit) as error:  # Drake's own checks can raise SystemExit
        record["error"] = f"{type(error).__name__}: {error}"
        record["traceback"] = traceback.format_exc()
    record["wall_time_s"] = time.perf_counter() - start
    record["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return record
