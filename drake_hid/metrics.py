"""Figures computed from a run's logs for the summary: one function per experiment kind.

`experiment_metrics(scenario, built, logs, com, reference)` returns the keys an experiment adds to
the common summary (push recovery, squat tracking, ...). Each helper reads only logged signals.
"""

import numpy as np


def push_recovery_metrics(scenario, logs, com, reference, tolerance_m=0.01):
    """Per push: the largest CoM excursion and the time after the push ends until the CoM stays
    within `tolerance_m` of its reference (None if it never settles)."""
    times = logs["state_time"]
    error = np.linalg.norm(com - reference, axis=1)
    results = []
    for push in scenario.pushes:
        end = push.start_s + push.duration_s
        window = times >= push.start_s
        excursion = float(np.max(error[window])) if np.any(window) else 0.0
        after = times >= end
        outside = np.nonzero(after & (error > tolerance_m))[0]
        if not np.any(after):
            recovery = None
        elif len(outside) == 0:
            recovery = 0.0
        elif outside[-1] == len(times) - 1:
            recovery = None
        else:
            recovery = float(times[outside[-1] + 1] - end)
        results.append({"body": push.body, "start_s": push.start_s,
                        "impulse_ns": float(np.linalg.norm(push.force_W) * push.duration_s),
                        "com_excursion_m": excursion, "recovery_time_s": recovery})
    return results


def experiment_metrics(scenario, built, logs, com, reference) -> dict:
    """The summary keys this scenario's experiment adds."""
    out = {}
    if scenario.pushes:
        out["pushes"] = push_recovery_metrics(scenario, logs, com, reference)
    return out
