"""Times CascadeSolver.solve on a controller-shaped two-level problem, per level and per path."""

import argparse
import dataclasses
import time
from collections import defaultdict

import numpy as np

from drake_hid.control.controller import default_solver_options
from drake_hid.hqp import CascadeSolver, Level

NUM_VARIABLES = 32


def make_problems(num_calls, seed):
    """A smoothly drifting sequence: level 1 has 18 equalities and 72 inequalities (mostly inactive
    at the least-squares point), level 2 has 38 equalities (posture-like, pulling against them)."""
    rng = np.random.default_rng(seed)
    n = NUM_VARIABLES
    B1 = rng.normal(size=(18, n))
    b1 = rng.normal(size=18)
    A1 = rng.normal(size=(72, n))
    B2 = rng.normal(size=(38, n))
    b2 = rng.normal(size=38)
    # Margins: most rows far from active, about a tenth of them close.
    margin = np.where(rng.random(72) < 0.1, rng.uniform(0.0, 0.5, 72), rng.uniform(5.0, 20.0, 72))
    problems = []
    for tick in range(num_calls):
        phase = 2.0 * np.pi * tick / 500.0
        drift = 0.3 * np.sin(phase + np.arange(n))
        b2_tick = b2 + 2.0 * np.sin(phase) * np.ones(38)
        y_nominal = drift
        a1 = -A1 @ y_nominal - margin
        problems.append([
            Level(A=A1, a=a1, B=B1 + 0.01 * np.sin(phase), b=b1, name="dynamics_and_limits"),
            Level(B=B2, b=b2_tick, name="tasks"),
        ])
    return problems


def run(options, problems):
    solver = CascadeSolver(NUM_VARIABLES, options)
    totals = []
    per_path = defaultdict(list)
    for levels in problems:
        start = time.perf_counter()
        solution = solver.solve(levels)
        totals.append(time.perf_counter() - start)
        for index, level in enumerate(solution.levels):
            per_path[(index + 1, level.status)].append(level.solve_time_s)
    return np.array(totals), per_path, solver


def describe(samples):
    samples = np.asarray(samples) * 1e6
    return (f"median {np.median(samples):8.1f} us  p99 {np.percentile(samples, 99):8.1f} us  "
            f"max {samples.max():8.1f} us")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    problems = make_problems(args.calls, args.seed)
    # The controller's settings (default_solver_options: polishing off, so OSQP does not print
    # "Polishing not needed" for every QP without an active set, and the times are the loop's).
    config = default_solver_options()
    modes = {
        "default (defer + closed form)": config,
        "no deferral (closed form)": dataclasses.replace(config, defer_inequalities=False),
        "forced QPs": dataclasses.replace(config, defer_inequalities=False,
                                          use_closed_form=False),
    }
    medians = {}
    for name, options in modes.items():
        totals, per_path, solver = run(options, problems)
        medians[name] = np.median(totals)
        print(f"\n== {name}: {len(totals)} calls, programs built {solver.num_programs_built}, "
              f"Clarabel fallbacks {solver.num_fallbacks}")
        print(f"  total               {describe(totals)}")
        for (level, status), samples in sorted(per_path.items()):
            print(f"  level {level} {status:12s} n={len(samples):5d} {describe(samples)}")
    reference = medians["default (defer + closed form)"]
    print("\nmedian total relative to the default:")
    for name, median in medians.items():
        print(f"  {name:32s} {median / reference:6.2f}x")


if __name__ == "__main__":
    main()
