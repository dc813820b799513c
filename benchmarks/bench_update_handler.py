"""The controller's whole periodic update handler: the next discrete state filled from the
Context's (as Drake does before an update), its state loaded from it, the tick (`compute`),
its state stored into it. `bench_controller.py` times
`compute` alone; this times what a simulation step pays for the controller.

    python benchmarks/bench_update_handler.py [--calls 3000] [--at 0.3]

On a momentum_balance state reached by simulating `--at` seconds; prints median, p99 and max.
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--at", type=float, default=0.3)
    args = parser.parse_args()
    built = build_diagram(load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                                        f"{{duration_s: {args.at}}}"))
    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(args.at)
    controller = built.controller
    context = controller.GetMyContextFromRoot(simulator.get_context())
    next_state = context.get_discrete_state().Clone()
    current = context.get_discrete_state()
    for _ in range(200):
        next_state.SetFrom(current)
        controller._update(context, next_state)
    times = np.empty(args.calls)
    for i in range(args.calls):
        start = time.perf_counter()
        # Drake copies the Context's discrete state into the update's before the handler, so
        # every call starts from the same held state (not the previous call's result).
        next_state.SetFrom(current)
        controller._update(context, next_state)
        times[i] = time.perf_counter() - start
    times *= 1e3
    print(f"update handler [ms]: median {np.median(times):.4f}, p99 "
          f"{np.percentile(times, 99):.4f}, max {times.max():.4f} ({args.calls} calls)")


if __name__ == "__main__":
    main()
