"""Compares two files of `experiment_figures.py`: every figure of every test's runs, exactly,
leaving out the timings (`drake_hid.sweep.results.is_timing`: tick and solve times, wall time,
real-time factor).

    python tools/compare_figures.py before.json after.json
"""
import json
import math
import sys

from drake_hid.sweep.results import is_timing


def load(path):
    return json.load(open(path))["records"]


def norm(nodeid):
    return nodeid.split("::", 1)[1] if "::" in nodeid else nodeid


old, new = load(sys.argv[1]), load(sys.argv[2])
old_by = {norm(k): (k, v) for k, v in old.items()}
new_by = {norm(k): (k, v) for k, v in new.items()}
print(f"tests with run_scenario calls: old {len(old)}, new {len(new)}")
only_old = sorted(set(old_by) - set(new_by))
only_new = sorted(set(new_by) - set(old_by))
print("only in old:", only_old)
print("only in new:", only_new)
compared = equal = 0
differ = []
keys_only = set()
for test in sorted(set(old_by) & set(new_by)):
    runs_old, runs_new = old_by[test][1], new_by[test][1]
    if len(runs_old) != len(runs_new):
        print(f"{test}: {len(runs_old)} runs vs {len(runs_new)}")
    for index, (a, b) in enumerate(zip(runs_old, runs_new)):
        for key in sorted(set(a) | set(b)):
            if is_timing(key):
                continue
            if key not in a or key not in b:
                keys_only.add((key, key in a))
                continue
            compared += 1
            if a[key] == b[key] or (isinstance(a[key], float) and isinstance(b[key], float)
                                    and math.isnan(a[key]) and math.isnan(b[key])):
                equal += 1
            else:
                differ.append((test, index, key, a[key], b[key]))
print(f"figures compared (timings left out): {compared}; exactly equal: {equal}; differ: {len(differ)}")
for row in differ[:200]:
    print("DIFF", *row)
print("keys in one side only (key, in old):", sorted(keys_only)[:80])
