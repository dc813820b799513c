"""Sweeps: many runs of one scenario (explicit overrides, a grid, seeded samples) on Dask, their
summaries streamed into `DIR/results.csv` and `DIR/results.json`; `drake-hid sweep`."""

from drake_hid.sweep.results import compare, read_csv, read_records
from drake_hid.sweep.runner import SweepOutcome, run_sweep
from drake_hid.sweep.spec import Sweep, SweepRun, load_sweep, sweep_from_data

__all__ = ["Sweep", "SweepOutcome", "SweepRun", "compare", "load_sweep", "read_csv",
           "read_records", "run_sweep", "sweep_from_data"]
