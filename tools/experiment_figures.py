"""A pytest plugin that records every figure the tests' runs produce: each `run_scenario` summary,
flattened, per test. Run a tier with it before and after a change, then compare the two files
(`compare_figures.py`): a refactor should leave every figure as it was.

    PYTHONPATH=CHECKOUT:tools FIGS_OUT=before.json \
        python -m pytest -m experiment -p experiment_figures
    python tools/compare_figures.py before.json after.json

Summaries are flattened as a sweep's results are (`drake_hid.sweep.results.flatten_summary`).
It finds `run_scenario` in drake_hid/sim/simulation.py (or drake_hid/simulation.py, the layout
before the layers became folders), so that the same plugin runs on older checkouts."""
import json
import os
import sys

import drake_hid
from drake_hid.sweep.results import flatten_summary  # (in both layouts)

_records = {}
_current = [None]
_orig = []


def _wrapped(*args, **kwargs):
    result = _orig[0](*args, **kwargs)
    _records.setdefault(_current[0], []).append(flatten_summary(result.summary))
    return result


def _patch_all():
    for name, module in list(sys.modules.items()):
        if name.startswith("drake_hid") and getattr(module, "run_scenario", None) is _orig[0]:
            module.run_scenario = _wrapped


if os.path.exists(os.path.join(drake_hid.__path__[0], "sim", "simulation.py")):
    import drake_hid.sim.simulation as _simulation
else:
    import drake_hid.simulation as _simulation
_orig.append(_simulation.run_scenario)
_patch_all()


def pytest_collection_finish(session):
    _patch_all()


def pytest_runtest_setup(item):
    _patch_all()
    _current[0] = item.nodeid


def pytest_sessionfinish(session, exitstatus):
    with open(os.environ["FIGS_OUT"], "w") as f:
        json.dump({"records": _records, "exitstatus": int(exitstatus)}, f, indent=1)
