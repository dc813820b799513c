"""Running a sweep: on Dask (an embedded LocalCluster, or a cluster's scheduler) or serially in
this process; the results written as runs finish; a run already in the results not run again.

On Dask every run is one task (`worker.run_one`). The embedded LocalCluster has one worker
process per core with one thread each (the Python LeafSystems hold the GIL, so threads would
not run two simulations at once), listening on 127.0.0.1 only. A worker that dies mid-run has
its run started again on another by Dask's scheduler (up to its `allowed-failures`, 3 by
default; after that the run is a row with a KilledWorker error).
"""

from __future__ import annotations

import importlib.util
import logging
import os
import shutil
import sys
import time
import uuid
from dataclasses import dataclass

import dask
from distributed import Client, KilledWorker, LocalCluster, as_completed

from drake_hid.errors import SweepError
from drake_hid.sweep.results import RESULTS_CSV, ResultStore
from drake_hid.sweep.worker import run_one, run_tasks


# Dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_=65536, so that glibc hands freed
# memory back to the system at once (for large dataframes). A run frees and allocates small
# arrays every tick, and with that threshold their pages go back and are faulted in again: a
# 3 s push run takes 36,500-41,300 page faults instead of 2,300 and 0.13-0.19 s of system time
# instead of 0.00-0.05 s. The LocalCluster's workers keep glibc's own threshold (None unsets a
# variable of the nanny's list); its one-thread settings for OpenMP and BLAS stay.
LOCAL_WORKER_ENVIRON = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


@dataclass
class SweepOutcome:
    """What one call of `run_sweep` did.

    Attributes:
        total: The sweep's runs. skipped: those already in the results. ran: those run now.
        errors: Runs of the whole results with an error. wall_time_s: this call's [s].
    """

    out_dir: str
    total: int
    skipped: int
    ran: int
    errors: int
    wall_time_s: float
    records: list


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    if seconds >= 60:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds}s"


class ProgressLine:
    """Runs done of those to run, rate and time left: one line redrawn on a terminal, a line
    per finished run otherwise (a log). A run's error is always printed on a line of its own."""

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total = total
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = enabled and self.stream.isatty()
        self.done = 0
        self.errors = 0
        self.start = time.monotonic()
        if self.tty:
            self._draw()

    def _text(self) -> str:
        elapsed = time.monotonic() - self.start
        width = 24
        filled = width * self.done // max(self.total, 1)
        text = f"{self.done}/{self.total} runs [{'#' * filled}{'.' * (width - filled)}]"
        if self.done:
            rate = self.done / max(elapsed, 1e-9)
            text += (f" {60 * rate:.2f} runs/min, {_duration(elapsed)} so far, "
                     f"~{_duration((self.total - self.done) / rate)} left")
        if self.errors:
            text += f", {self.errors} with an error"
        return text

    def _draw(self) -> None:
        columns = shutil.get_terminal_size((100, 20)).columns
        self.stream.write("\r" + self._text()[:columns - 1].ljust(columns - 1))
        self.stream.flush()

    def update(self, record: dict) -> None:
        self.done += 1
        error = record.get("error")
        self.errors += bool(error)
        if not self.enabled:
            return
        if self.tty:
            if error:
                self.stream.write("\r" + f"run {record['run']}: {error}"[:2000] + "\n")
            self._draw()
            if self.done == self.total:
                self.stream.write("\n")
        else:
            finished = f"run {record['run']} " + (f"failed: {error}"[:2000] if error else "done")
            self.stream.write(f"{self._text()} ({finished})\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.done < self.total:
            self.stream.write("\n")
            self.stream.flush()


def _dashboard_line(client, cluster) -> str:
    if cluster is not None:
        if importlib.util.find_spec("bokeh") is None:
            return ("Dask dashboard: disabled (bokeh is not installed; `pip install bokeh` "
                    "serves it on 127.0.0.1)")
        return f"Dask dashboard: {cluster.dashboard_link} (localhost only)"
    info = client.scheduler_info()
    port = info.get("services", {}).get("dashboard")
    if port is None:
        return "Dask dashboard: the scheduler serves none"
    host = info["address"].split("://")[-1].rsplit(":", 1)[0]
    return f"Dask dashboard: http://{host}:{port}/status (the scheduler's)"


def start_client(scheduler: str | None, workers: int):
    """(client, cluster): a Client of the scheduler at `scheduler`, or of a LocalCluster of
    `workers` single-threaded worker processes on 127.0.0.1 (cluster None with a scheduler)."""
    if scheduler:
        try:
            return Client(scheduler, timeout="30s"), None
        except (OSError, ValueError, TypeError) as error:
            raise SweepError(f"--scheduler {scheduler!r}: no Dask scheduler answered there "
                             f"({error}); start one with `dask scheduler --host 127.0.0.1` and "
                             f"give its address, e.g. tcp://127.0.0.1:8786") from None
    dashboard = "127.0.0.1:0" if importlib.util.find_spec("bokeh") is not None else None
    with dask.config.set(LOCAL_WORKER_ENVIRON):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=dashboard,
                               silence_logs=logging.WARNING)
    return Client(cluster), cluster


def _error_record(task, error: str) -> dict:
    return {"run": task.index, "run_key": task.key, "summary": None, "error": error,
            "traceback": None, "wall_time_s": None, "worker": None}


def _run_on_dask(tasks, store, progress, scheduler, workers):
    client, cluster = start_client(scheduler, workers)
    futures = {}
    try:
        print(f"Dask: {'scheduler ' + scheduler if scheduler else 'LocalCluster'}, "
              f"{len(client.scheduler_info()['workers'])} workers"
              + ("" if scheduler else " (one process per core, one thread each)"), flush=True)
        print(_dashboard_line(client, cluster), flush=True)
        if scheduler and not client.scheduler_info()["workers"]:
            print("waiting for the scheduler's first worker (start one with `dask worker "
                  f"{scheduler} --nthreads 1`)", flush=True)
        token = uuid.uuid4().hex[:8]
        for task in tasks:
            future = client.submit(run_one, task, key=f"drake-hid-run-{task.index}-{token}",
                                   pure=False)
            futures[future] = task
        for future in as_completed(list(futures)):
            task = futures[future]
            try:
                record = future.result()
            except KilledWorker as error:
                record = _error_record(task, f"KilledWorker: the workers running it died, as "
                                             f"many times as Dask allows ({error})")
            except Exception as error:  # the task did not run on its worker
                record = _error_record(task, f"{type(error).__name__} on the worker: {error}")
            store.add(record)
            progress.update(record)
    finally:
        if futures:
            client.cancel(list(futures))
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(sweep, out_dir, *, scheduler: str | None = None, workers: int | None = None,
              serial: bool = False, retry_errors: bool = False, progress: bool = True,
              meshcat=None) -> SweepOutcome:
    """Runs the sweep's runs that `out_dir` does not hold yet and writes their results there
    (`results.csv`, `results.json`) as they finish.

    Args:
        sweep: A `Sweep` (`load_sweep`).
        out_dir: The results' directory (created).
        scheduler: A Dask scheduler's address (`tcp://host:8786`); None starts a LocalCluster.
        workers: The LocalCluster's worker processes (default: one per core, at most one per
            run to do).
        serial: Run in this process, one run after another (no Dask).
        retry_errors: Run again the runs whose record has an error.
        progress: The progress line on stderr.
        meshcat: With `serial`, draw and record each run in this Meshcat.

    Raises:
        SweepError: `out_dir` holds another sweep's runs.
        KeyboardInterrupt: after the runs finished so far are written (run again to resume).
    """
    start = time.monotonic()
    store = ResultStore(out_dir, sweep)
    done = store.done(retry_errors)
    pending = [run for run in sweep.runs if run.index not in done]
    skipped = len(sweep.runs) - len(pending)
    print(f"sweep {sweep.source}: {len(sweep.runs)} runs"
          + (f", {skipped} already in {store.out_dir}" if skipped else "")
          + f"; running {len(pending)}" + (" in this process" if serial and pending else ""),
          flush=True)
    line = ProgressLine(len(pending), enabled=progress and bool(pending))
    tasks = run_tasks(sweep, pending)
    try:
        if not pending:
            store.write()
        elif serial:
            for task in tasks:
                record = run_one(task, meshcat=meshcat)
                store.add(record)
                line.update(record)
        else:
            _run_on_dask(tasks, store, line, scheduler,
                         max(1, min(workers or cores(), len(pending))))
    except KeyboardInterrupt:
        line.close()
        print(f"interrupted: {len(store.done())} of {len(sweep.runs)} runs are in "
              f"{store.out_dir / RESULTS_CSV}; the same command again runs the others",
              flush=True)
        raise
    records = store.ordered()
    wall = time.monotonic() - start
    errors = sum(bool(record.get("error")) for record in records)
    print(f"results: {store.out_dir / RESULTS_CSV} ({len(records)} runs, {errors} with an "
          f"error); ran {line.done} in {wall:.1f} s wall time", flush=True)
    return SweepOutcome(out_dir=str(store.out_dir), total=len(sweep.runs), skipped=skipped,
                        ran=line.done, errors=errors, wall_time_s=wall, records=records)
