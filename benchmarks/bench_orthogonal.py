"""Per-tick time of the orthogonal-decomposition and the hierarchical controller on the same ticks.

A scenario (default: push_recovery, the seed's momentum-based balance with a 5 Ns push) is
simulated once with the hierarchy; the logged plant states (100 Hz) and references are then fed to
both controllers' `compute`, one after the other on the same inputs, and the wall time of each
tick is reported as median / p99 / max with the ratio of the medians. The orthogonal controller
uses the same motion tasks as the hierarchy's motion level (momentum PD and posture, weight 0.1).
"""

import argparse
import pathlib
import time

import numpy as np

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

ORTHOGONAL = ("{{controller: !Orthogonal {{distribution: {distribution}, "
              "tasks: [!Momentum {{}}, !Posture {{weight: 0.1}}], "
              "friction: {{coefficient: 0.8}}}}}}")

REPO = pathlib.Path(__file__).resolve().parents[1]


def time_ticks(controller, states, references, repeats):
    times = []
    for _ in range(repeats):
        for x, refs in zip(states, references):
            start = time.perf_counter()
            controller.compute(x, refs)
            times.append(time.perf_counter() - start)
    return 1e3 * np.array(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--file", default=str(REPO / "diagrams" / "scenarios.yaml"))
    parser.add_argument("--scenario_name", default="push_recovery")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    parser.add_argument("--repeats", type=int, default=2, help="passes over the logged ticks")
    args = parser.parse_args()

    scenario = load_scenario(args.file, args.scenario_name)
    run = run_scenario(scenario, duration_s=args.duration)
    states = run.logs["state"]
    references = [run.built.references.evaluate(t).copy() for t in run.logs["state_time"]]
    controllers = {"hierarchical": build_diagram(scenario).controller}
    for distribution in ("optimal", "min_torque"):
        variant = load_scenario(args.file, args.scenario_name,
                                ORTHOGONAL.format(distribution=distribution))
        controllers[f"orthogonal/{distribution}"] = build_diagram(variant).controller
    print(f"{args.scenario_name}: {len(states)} ticks x {args.repeats} passes, states from the "
          f"hierarchy's run (fell: {run.summary['fell']})")
    medians = {}
    for name, controller in controllers.items():
        controller.compute(states[0], references[0])  # warm-up
        ms = time_ticks(controller, states, references, args.repeats)
        medians[name] = float(np.median(ms))
        print(f"  {name:<22} median {np.median(ms):.3f} ms   p99 {np.percentile(ms, 99):.3f} ms"
              f"   max {np.max(ms):.3f} ms")
    for name, median in medians.items():
        if name != "hierarchical":
            print(f"  median ratio {name} / hierarchical: {median / medians['hierarchical']:.2f}")


if __name__ == "__main__":
    main()
