"""Replan time of the capture planner on push_recovery (a benchmark, not a test).

Simulates push_recovery with the torso-front 9.5 Ns push (the one the controller alone falls
from), records the planner's input state at every replan, then replays the replans through the
planner's QP in a tight loop (each from the previous replay's plan, as in the loop) and prints
the distribution (median, p99, max) of: the relinearisation, the QP, the whole replan; split into
replans while the robot stands and after the push. The replan period is 20 ms: a replan
slower than that would not keep up on a real robot.

    python benchmarks/bench_capture_planner.py [--repeats 3]
"""

import argparse
import pathlib
import time

import numpy as np

from bench_controller import stats  # the benchmarks' one distribution line
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

EXPERIMENTS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "experiments.yaml"
PUSH = ("{pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-287.88, 0, 0], "
        "p_BoBq_B: [0.12, 0, 0.1]}]}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="replays of the recorded replans")
    args = parser.parse_args()
    scenario = load_scenario(EXPERIMENTS, "push_recovery", PUSH)
    built = build_diagram(scenario)
    planner = built.extras["capture_planner"]
    sqp = planner.sqp
    recorded = []
    original = sqp.solve

    def recording(q0, v0, guess):
        recorded.append((q0.copy(), v0.copy()))
        return original(q0, v0, guess)

    sqp.solve = recording
    summary = run_scenario(scenario, built=built).summary
    sqp.solve = original
    print(f"push_recovery, torso front 9.5 Ns: fell={summary['fell']}, "
          f"{len(recorded)} replans, in the run: {summary['capture_planner']}")
    period = scenario.capture_planner.period_s
    times = period * np.arange(len(recorded))
    linearise, qp, whole = [], [], []
    n = sqp.n
    knot_rows = sqp._knot_rows
    for _ in range(args.repeats):
        plan = np.tile(np.r_[sqp.q_stance, np.zeros(6)], (n, 1))
        for q0, v0 in recorded:
            guess = sqp.shifted(plan, period)
            start = time.perf_counter()
            knot_rows(guess)
            middle = time.perf_counter()
            new, _ = sqp.solve(q0, v0, guess)
            end = time.perf_counter()
            linearise.append(1e3 * (middle - start))
            whole.append(1e3 * (end - middle))
            qp.append(whole[-1] - linearise[-1])
            if new is not None:
                plan = new
    after = np.tile(times >= 1.0, args.repeats)
    print(f"replan (period {1e3 * period:.0f} ms), {args.repeats} replays:")
    stats("relinearisation (31 knots)", linearise)
    stats("QP (Clarabel), build + solve", qp)
    stats("whole replan", whole)
    stats("whole replan, standing", np.asarray(whole)[~after])
    stats("whole replan, after the push", np.asarray(whole)[after])
    print(f"  whole replan / period: median {np.median(whole) / (1e3 * period):.2f}, "
          f"max {np.max(whole) / (1e3 * period):.2f}")


if __name__ == "__main__":
    main()
