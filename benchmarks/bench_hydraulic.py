"""Wall-time cost of hydraulic actuators and sensors on momentum_balance (a benchmark, not a test).

In one process, simulates momentum_balance (3 s by default) with ideal actuators, hydraulic
actuators, and hydraulic actuators plus sensors, alternating the variants so that a change of
machine load hits all of them alike; each variant `--repeats` times (default 2). Only the
simulation (Initialize + AdvanceTo, the `wall_time_s` of the run summary) is timed, not the
diagram build. Prints per variant the median and max wall time and real-time factor, and the
ratios hydraulic/ideal and hydraulic+sensors/ideal of the median wall times (issue 3 target:
hydraulic/ideal <= 1.5). The process CPU time of the same runs (diagram prebuilt; includes the
summary) is printed too: on a shared, loaded machine it is the steadier of the two.
Optionally `--sensors-only` adds ideal actuators plus sensors.

    python benchmarks/bench_hydraulic.py [--repeats 2] [--duration 3] [--sensors-only]
"""

import argparse
import pathlib
import time

import numpy as np

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"
VARIANTS = {
    "ideal": "{}",
    "hydraulic": "{actuator: !Hydraulic {}}",
    "hydraulic+sensors": "{actuator: !Hydraulic {}, sensors: {enabled: true}}",
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--sensors-only", action="store_true",
                        help="also time ideal actuators with sensors")
    args = parser.parse_args()
    variants = dict(VARIANTS)
    if args.sensors_only:
        variants["ideal+sensors"] = "{sensors: {enabled: true}}"
    walls = {name: [] for name in variants}
    cpus = {name: [] for name in variants}
    for repeat in range(args.repeats):
        for name, text in variants.items():
            scenario = load_scenario(SCENARIOS, "momentum_balance", text)
            built = build_diagram(scenario)
            cpu_start = time.process_time()
            summary = run_scenario(scenario, duration_s=args.duration, built=built).summary
            cpus[name].append(time.process_time() - cpu_start)
            if summary["fell"]:
                print(f"  warning: {name} fell ({summary['fall_reason']})")
            walls[name].append(summary["wall_time_s"])
            print(f"  run {repeat + 1} {name:<18} wall {summary['wall_time_s']:6.2f} s  "
                  f"RTF {summary['realtime_factor']:.2f}  CPU {cpus[name][-1]:6.2f} s", flush=True)
    print(f"momentum_balance, {args.duration:g} s simulated, {args.repeats} repeats each")
    for name, values in walls.items():
        v, c = np.asarray(values), np.asarray(cpus[name])
        print(f"  {name:<18} wall median {np.median(v):6.2f} s  max {np.max(v):6.2f} s  "
              f"RTF (median) {args.duration / np.median(v):.2f}   CPU median {np.median(c):6.2f} s"
              f"  max {np.max(c):6.2f} s")
    ideal, ideal_cpu = np.median(walls["ideal"]), np.median(cpus["ideal"])
    for name in variants:
        if name != "ideal":
            print(f"  ratio {name}/ideal: wall {np.median(walls[name]) / ideal:.2f}, "
                  f"CPU {np.median(cpus[name]) / ideal_cpu:.2f}")


if __name__ == "__main__":
    main()
