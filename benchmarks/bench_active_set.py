"""The QP ticks with and without the active-set solve (a benchmark, not a test).

Simulates a scenario once, records every tick's state and references, then replays them through
two fresh controllers, one with `solver.active_set` on and one with it off (OSQP alone),
alternated `--rounds` times in one run. Prints per side the tick's distribution (median, p99,
max) over all ticks and over the ticks that needed a QP, the fraction under the paper's maximum,
how many level QPs the active set solved, the ratio of the medians, and the largest torque
difference between the two sides. `--reference` also replays the ticks through OSQP alone at
eps 1e-10 with polishing (40000 iterations) and gives each side's largest torque difference
from it: which side is the more accurate.

    python benchmarks/bench_active_set.py [--experiment single_support] [--duration 4]
"""

import argparse
import time

import numpy as np

from bench_controller import EXPERIMENTS, PUSHES, SCENARIOS, record_ticks
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.experiments import SOLVE_TIME_MAXIMA_MS
from drake_hid.sim.scenario import load_scenario


TIGHT = "eps_abs: 1e-10, eps_rel: 1e-10, max_iter: 40000, polishing: true"


def scenario_for(experiment, duration, active_set, tight=False):
    settings = f"active_set: {str(active_set).lower()}" + (f", {TIGHT}" if tight else "")
    solver = f"controller: !Hierarchical {{solver: {{{settings}}}}}"
    if experiment == "momentum_balance":
        return load_scenario(SCENARIOS, experiment,
                             f"{{duration_s: {duration}, pushes: {PUSHES}, {solver}}}"), 0.4
    return (load_scenario(EXPERIMENTS, experiment, f"{{duration_s: {duration}, {solver}}}"),
            SOLVE_TIME_MAXIMA_MS.get(experiment))


def replay(controller, recorded):
    """(tick times [ms], torques, which ticks needed a QP) of the recorded ticks."""
    layout = controller.diagnostics_layout
    levels = layout.num_levels
    times, torques, qp = [], [], []
    for x, refs in recorded:
        start = time.perf_counter()
        tau, diagnostics = controller.compute(x, refs)
        times.append(1e3 * (time.perf_counter() - start))
        torques.append(np.array(tau))
        qp.append(any(diagnostics[layout.level(k, "status")] == 1 for k in range(levels)))
    return np.array(times), np.array(torques), np.array(qp)


def line(name, values):
    if not len(values):
        return f"  {name:<22} (none)"
    return (f"  {name:<22} median {np.median(values):7.3f}  p99 {np.percentile(values, 99):7.3f}"
            f"  max {np.max(values):7.3f} ms  (n = {len(values)})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="single_support",
                        help="momentum_balance (with four pushes) or a scenario of "
                             "diagrams/experiments.yaml")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated s")
    parser.add_argument("--rounds", type=int, default=2, help="alternations of the two sides")
    parser.add_argument("--reference", action="store_true",
                        help="compare both sides' torques with OSQP's at eps 1e-10")
    args = parser.parse_args()
    scenario, seed_max_ms = scenario_for(args.experiment, args.duration, True)
    recorded, result = record_ticks(scenario)
    print(f"{args.experiment}: {len(recorded)} ticks recorded, fell: {result.summary['fell']}")
    medians = {False: [], True: []}
    torques = {}
    for round_index in range(args.rounds):
        for active_set in (False, True):
            controller = build_diagram(scenario_for(args.experiment, args.duration,
                                                    active_set)[0]).controller
            times, tau, qp = replay(controller, recorded)
            torques[active_set] = tau
            medians[active_set].append(np.median(times))
            name = "active set first" if active_set else "OSQP alone"
            print(f"round {round_index + 1}, {name}: "
                  f"{controller.solver.num_active_set_solves} level QPs on their active set")
            print(line("all ticks", times))
            print(line("ticks with a QP", times[qp]))
            if seed_max_ms is not None:
                print(f"  fraction under the paper's {seed_max_ms} ms: "
                      f"{np.mean(times < seed_max_ms):.3f}")
    ratios = [new / old for old, new in zip(medians[False], medians[True])]
    print("ratio of tick medians, active set / OSQP alone, per round: "
          + ", ".join(f"{ratio:.2f}" for ratio in ratios))
    difference = np.abs(torques[True] - torques[False])
    print(f"torques, active set against OSQP alone: max difference {difference.max():.2e} N m, "
          f"median tick's {np.median(difference.max(axis=1)):.2e} N m")
    if args.reference:
        controller = build_diagram(scenario_for(args.experiment, args.duration, False,
                                                tight=True)[0]).controller
        reference = replay(controller, recorded)[1]
        for active_set, name in ((True, "active set first"), (False, "OSQP alone")):
            error = np.abs(torques[active_set] - reference).max(axis=1)
            print(f"torques, {name} against OSQP at eps 1e-10: max {error.max():.2e} N m, "
                  f"p99 {np.percentile(error, 99):.2e} N m")


if __name__ == "__main__":
    main()
