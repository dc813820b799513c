"""Logs streamed to disk (`run_scenario(log_directory=...)`, `drake_hid.sim.log_stream`): the
same run's logs sample for sample, as .npy files, with at most one flush period in memory."""

import math

import numpy as np
import pytest

from drake_hid.errors import DrakeHidError
from drake_hid.sim.experiments import EXPERIMENTS_FILE
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.sweep.results import flatten_summary, is_timing

DURATION_S = 0.6
FLUSH_PERIOD_S = 0.1


def timing_columns(built):
    """Per log key, the columns that are wall-clock times (they differ from run to run)."""
    lay = built.controller.diagnostics_layout
    diagnostics = list(range(lay.timing.start, lay.timing.stop))
    diagnostics += [lay.level(k, "solve_time") for k in range(lay.num_levels)]
    return {"diagnostics": diagnostics, "capture_planner": [0]}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The seed loop's push (capture planner, sensors, estimator: every logger) run twice, its
    logs kept in memory and streamed."""
    scenario = load_scenario(EXPERIMENTS_FILE, "push_recovery",
                             f"{{loop: seed, duration_s: {DURATION_S}}}")
    directory = tmp_path_factory.mktemp("logs")
    kept = run_scenario(scenario)
    streamed = run_scenario(scenario, log_directory=directory,
                            log_flush_period_s=FLUSH_PERIOD_S)
    return kept, streamed, directory


def test_streamed_logs_equal_the_kept_ones(runs):
    """Every log, key for key and sample for sample, bitwise, but the wall-clock columns."""
    kept, streamed, _ = runs
    assert list(streamed.logs) == list(kept.logs)
    skip = timing_columns(kept.built)
    assert len(kept.logs["diagnostics"]) == round(DURATION_S / 1e-3) + 1
    for key, array in kept.logs.items():
        other = streamed.logs[key]
        assert other.shape == array.shape, key
        columns = np.ones(array.shape[1:], dtype=bool) if array.ndim == 2 else True
        if key in skip:
            columns[skip[key]] = False
        np.testing.assert_array_equal(other[:, columns] if array.ndim == 2 else other,
                                      array[:, columns] if array.ndim == 2 else array,
                                      err_msg=key)


def test_streamed_summary_equals_the_kept_one(runs):
    """The summary the streamed logs give: every figure but the timings equal (NaN as NaN)."""
    kept, streamed, _ = runs
    first, second = flatten_summary(kept.summary), flatten_summary(streamed.summary)
    assert first.keys() == second.keys()
    figures = [name for name in first if not is_timing(name)]
    assert len(figures) > 50
    for name in figures:
        a, b = first[name], second[name]
        same = a == b or (isinstance(a, float) and isinstance(b, float)
                          and math.isnan(a) and math.isnan(b))
        assert same, (name, a, b)


def test_the_files_are_npy_arrays_of_the_logs(runs):
    """Each log key is a file np.load reads (no pickle) to the run's array; memory held at
    most one flush period of 1 kHz samples (and the few a 10 ms monitor check adds)."""
    _, streamed, directory = runs
    for key, array in streamed.logs.items():
        np.testing.assert_array_equal(np.load(directory / f"{key}.npy", allow_pickle=False),
                                      array, err_msg=key)
        assert not array.flags.writeable
    assert np.all(np.diff(streamed.logs["diagnostics_time"]) > 0)
    stream = streamed.log_stream
    assert stream.directory == directory
    # the monitor's at 0.1, ..., 0.6 s, and the one at the end
    assert stream.flushes == round(DURATION_S / FLUSH_PERIOD_S) + 1
    assert stream.most_held <= round((FLUSH_PERIOD_S + 0.01) / 1e-3) + 1


def test_a_log_directory_that_is_a_file_is_refused_before_the_run(tmp_path):
    path = tmp_path / "taken"
    path.write_text("")
    scenario = load_scenario(EXPERIMENTS_FILE, "squat_low", "{duration_s: 0.01}")
    with pytest.raises(DrakeHidError, match="log directory .*taken"):
        run_scenario(scenario, log_directory=path)


def test_a_flush_period_must_be_positive(tmp_path):
    scenario = load_scenario(EXPERIMENTS_FILE, "squat_low", "{duration_s: 0.01}")
    for period in (0.0, -1.0, float("nan")):
        with pytest.raises(DrakeHidError, match=f"period_s must be > 0 .*got {period}"):
            run_scenario(scenario, log_directory=tmp_path, log_flush_period_s=period)
