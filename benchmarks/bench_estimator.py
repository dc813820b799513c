"""Per-tick cost of the state estimator, with and without the F/T stance check (a benchmark).

Builds momentum_balance with sensors and the estimator, simulates 1 s so that every input holds
a real sample, then times the estimator's output evaluation (one estimation step: filter, leg
kinematics, pelvis velocity) `--ticks` times, advancing the context's time by 1 ms each call so
that the step's memo never answers. The two settings of `stance_force_threshold_n` (0: the
contact flags alone, as before the check; the default, 100 N: the flags and the feet's F/T
readings) are interleaved tick by tick in one process, so that machine load hits both alike.
Prints the median, p99 and max per setting [us] and the ratio of the medians.

    python benchmarks/bench_estimator.py [--ticks 5000]
"""

import argparse
import pathlib
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_hid.sensors.estimator import EstimatorConfig
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=5000)
    args = parser.parse_args()
    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{sensors: {enabled: true}, estimator: {enabled: true}}")
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(built.plant.GetMyMutableContextFromRoot(root),
                                          built.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)
    estimator = built.extras["estimator"]
    context = estimator.GetMyMutableContextFromRoot(root)
    port = estimator.get_output_port()
    default = EstimatorConfig().stance_force_threshold_n
    settings = {"flags only (0 N)": 0.0, f"flags + F/T ({default:g} N)": default}
    times = {name: [] for name in settings}
    t0 = context.get_time()
    for k in range(args.ticks):
        for name, threshold in settings.items():
            estimator.config.stance_force_threshold_n = threshold
            root.SetTime(t0 + 1e-3 * (2 * k + (threshold > 0)))
            start = time.perf_counter()
            port.Eval(context)
            times[name].append(time.perf_counter() - start)
    print(f"state estimator output, {args.ticks} evaluations per setting (momentum_balance, "
          f"standing)")
    medians = {}
    for name, values in times.items():
        v = 1e6 * np.asarray(values)
        medians[name] = np.median(v)
        print(f"  {name:<20} median {np.median(v):7.1f} us  p99 {np.percentile(v, 99):7.1f} us  "
              f"max {np.max(v):8.1f} us")
    names = list(settings)
    print(f"  ratio {names[1]} / {names[0]} (medians): {medians[names[1]] / medians[names[0]]:.3f}")


if __name__ == "__main__":
    main()
