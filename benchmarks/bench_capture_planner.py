"""The capture planner's replan in push runs, old and new solver settings (a benchmark, not a test).

1. Runs: diagrams/experiments.yaml `push_recovery` (its 9.5 Ns torso push, capture planner on)
   on the ideal loop and on the seed's loop (`{loop: seed}`), with the planner's own Clarabel
   settings (`new`) and with Clarabel's defaults (`old`, the settings before issue 16 item 4),
   alternated `--rounds` times so that a change of machine load hits both alike. Per run: the
   replans' solve time (median, p99, max: the summary's `capture_planner.solve_ms_*`), the
   planner's share of the run's wall time (the summed solve times; the replan events and the
   references output, timed around the system's methods), the run's `realtime_factor`, and the
   push's CoM excursion (a figure that depends on the plans).
2. Replay: the QPs of the last ideal run's replans (each replan's measured state and guess),
   each solved by `old`, `new` and a tight Clarabel (tolerances 1e-11, refinement on) in turn:
   old and new time distributions (the whole `PlanarSqp.solve`, relinearisation included), and
   each one's largest difference to the tight solve in the plan's CoM references (position and
   velocity, x and z, at every knot), statuses and relaxations compared. The replan period is
   20 ms: a replan slower than that would not keep up on a real robot.

    python benchmarks/bench_capture_planner.py [--rounds 2] [--loops ideal seed] [--duration 4]
"""

import argparse
import pathlib
import time

import numpy as np
from pydrake.solvers import ClarabelSolver, SolverOptions

from bench_controller import stats  # the benchmarks' one distribution line
from drake_hid.control.capture import CapturePlanner
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

EXPERIMENTS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "experiments.yaml"
LOOPS = {"ideal": "{}", "seed": "{loop: seed}"}


def clarabel_options(**values):
    options = SolverOptions()
    for name, value in values.items():
        options.SetOption(ClarabelSolver.id(), name, value)
    return options


TIGHT = dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=400)


class PlannerTimer:
    """Sums the wall time of the CapturePlanner's replan events and references output.

    Wraps the class's methods before a diagram is built (the system declares them as bound
    methods at construction); `restore` puts them back."""

    def __init__(self):
        self.replan_s = self.references_s = 0.0
        self.originals = (CapturePlanner._replan, CapturePlanner._calc_references)
        replan, references = self.originals
        timer = self

        def timed_replan(system, context, state):
            start = time.perf_counter()
            replan(system, context, state)
            timer.replan_s += time.perf_counter() - start

        def timed_references(system, context, output):
            start = time.perf_counter()
            references(system, context, output)
            timer.references_s += time.perf_counter() - start

        CapturePlanner._replan, CapturePlanner._calc_references = timed_replan, timed_references

    def restore(self):
        CapturePlanner._replan, CapturePlanner._calc_references = self.originals


def one_run(loop, variant, duration, record=None):
    """Runs push_recovery on `loop` with the `variant` settings; returns its figures."""
    scenario = load_scenario(EXPERIMENTS, "push_recovery", LOOPS[loop])
    timer = PlannerTimer()
    try:
        built = build_diagram(scenario)
    finally:
        timer.restore()
    sqp = built.extras["capture_planner"].sqp
    if variant == "old":
        sqp.options = SolverOptions()
    solve_s = []
    original = sqp.solve

    def timed(q0, v0, guess):
        if record is not None:
            record.append((q0.copy(), v0.copy(), guess.copy()))
        start = time.perf_counter()
        out = original(q0, v0, guess)
        solve_s.append(time.perf_counter() - start)
        return out

    sqp.solve = timed
    summary = run_scenario(scenario, built=built, duration_s=duration).summary
    wall = summary["wall_time_s"]
    planner = summary["capture_planner"]
    return {"solve_ms": (planner["solve_ms_median"], planner["solve_ms_p99"],
                         planner["solve_ms_max"]),
            "solve_share": sum(solve_s) / wall, "replan_share": timer.replan_s / wall,
            "references_share": timer.references_s / wall,
            "realtime_factor": summary["realtime_factor"], "wall_s": wall,
            "fell": summary["fell"], "replans": planner["replans"],
            "relaxed": planner["relaxed"], "failures": planner["failures"],
            "max_slack": planner["max_slack"],
            # a figure that depends on the plans
            "excursion_mm": 1e3 * summary["pushes"][0]["com_excursion_m"]}


def runs(loops, rounds, duration):
    """Part 1; returns the last ideal run's recorded replans."""
    recorded = []
    results = {(loop, variant): [] for loop in loops for variant in ("old", "new")}
    for round_index in range(rounds):
        order = ("old", "new") if round_index % 2 == 0 else ("new", "old")
        for loop in loops:
            for variant in order:
                record = [] if loop == "ideal" else None
                figures = one_run(loop, variant, duration, record)
                if record is not None:
                    recorded = record
                results[loop, variant].append(figures)
                m, p, x = figures["solve_ms"]
                print(f"  round {round_index} {loop:<5} {variant}: replan median {m:6.2f} p99 "
                      f"{p:6.2f} max {x:6.2f} ms; share of wall: solve "
                      f"{figures['solve_share']:.3f}, replan events "
                      f"{figures['replan_share']:.3f}, references output "
                      f"{figures['references_share']:.3f}; realtime_factor "
                      f"{figures['realtime_factor']:.3f} (wall {figures['wall_s']:.1f} s; "
                      f"fell {figures['fell']}, {figures['replans']} replans, "
                      f"{figures['relaxed']} relaxed, {figures['failures']} failed, "
                      f"max slack {figures['max_slack']:.1e}; CoM excursion "
                      f"{figures['excursion_mm']:.2f} mm)", flush=True)
    print(f"push_recovery, {duration:g} s, {rounds} rounds: medians over the rounds")
    for (loop, variant), values in results.items():
        solve = np.median([v["solve_ms"] for v in values], axis=0)
        print(f"  {loop:<5} {variant}: replan median {solve[0]:6.2f} p99 {solve[1]:6.2f} max "
              f"{solve[2]:6.2f} ms; solve share "
              f"{np.median([v['solve_share'] for v in values]):.3f}, replan events + "
              f"references share "
              f"{np.median([v['replan_share'] + v['references_share'] for v in values]):.3f}; "
              f"realtime_factor {np.median([v['realtime_factor'] for v in values]):.3f}")
    return recorded


def centroidal_references(model, plan):
    """CoM position and velocity (x, z) of the plan's knots, (n, 4)."""
    return np.array([model.centroidal(knot[:3], knot[3:6])[:4] for knot in plan])


def replay(recorded, sqp, model):
    """Part 2: every recorded QP by old, new and tight Clarabel in turn."""
    variants = {"tight": clarabel_options(**TIGHT), "old": SolverOptions(),
                "new": sqp.options}
    times = {name: [] for name in variants}
    plans = {name: [] for name in variants}
    for q0, v0, guess in recorded:
        for name, options in variants.items():
            sqp.options = options
            start = time.perf_counter()
            plan, slack = sqp.solve(q0, v0, guess)
            times[name].append(1e3 * (time.perf_counter() - start))
            plans[name].append((plan, slack, sqp.relaxed, sqp.last_status))
    sqp.options = variants["new"]
    print(f"replay of {len(recorded)} replans of the last ideal run, old / new / tight "
          "alternated QP by QP:")
    for name in ("old", "new"):
        stats(f"{name}: whole replan", times[name])
    for name in ("old", "new"):
        same, position, velocity, slack = 0, 0.0, 0.0, 0.0
        for (plan, s, relaxed, status), (tight, s_tight, relaxed_tight, status_tight) in zip(
                plans[name], plans["tight"]):
            same += relaxed == relaxed_tight and status == status_tight
            if plan is not None and tight is not None:
                difference = np.abs(centroidal_references(model, plan)
                                    - centroidal_references(model, tight))
                position = max(position, difference[:, :2].max())
                velocity = max(velocity, difference[:, 2:].max())
                slack = max(slack, abs(s - s_tight))
        print(f"  {name} against tight: status and relaxation the same in {same} of "
              f"{len(recorded)}; largest CoM reference difference {position:.1e} m, "
              f"{velocity:.1e} m/s; largest slack difference {slack:.1e}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2, help="alternations of old and new")
    parser.add_argument("--loops", nargs="+", choices=list(LOOPS), default=list(LOOPS))
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds a run")
    args = parser.parse_args()
    recorded = runs(args.loops, args.rounds, args.duration)
    if recorded:
        scenario = load_scenario(EXPERIMENTS, "push_recovery")
        planner = build_diagram(scenario).extras["capture_planner"]
        replay(recorded, planner.sqp, planner.model)


if __name__ == "__main__":
    main()
