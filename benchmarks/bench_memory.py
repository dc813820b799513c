"""Resident memory of a long run on the paper's whole loop (a benchmark, not a test).

Simulates `momentum_balance` (or `--scenario`) with hydraulic actuators, the sensors and the
state estimator for `--duration` s (60 by default) and prints the resident set size after the
first simulated second and at the end, the peak, and how much of the growth the run's logs
account for (every logger's samples, 8 bytes a value; Drake's logs grow their buffers by
doubling, so up to twice that may be resident). What is left is memory the loop kept.

    python benchmarks/bench_memory.py [--duration 60] [--ideal]
"""

import argparse
import pathlib
import resource
import sys
import time

from pydrake.systems.analysis import Simulator

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_controller import SCENARIOS  # noqa: E402

from drake_hid.builder import build_diagram  # noqa: E402
from drake_hid.scenario import load_scenario  # noqa: E402

WHOLE_LOOP = "actuator: hydraulic, sensors: {enabled: true}, estimator: {enabled: true}"


def resident_mb():
    with open("/proc/self/statm") as statm:
        pages = int(statm.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--scenario", default="momentum_balance")
    parser.add_argument("--ideal", action="store_true", help="ideal actuators on the true state")
    args = parser.parse_args()
    loop = "" if args.ideal else WHOLE_LOOP
    scenario = load_scenario(SCENARIOS, args.scenario,
                             f"{{duration_s: {args.duration}, {loop}}}")
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(
        built.plant.GetMyMutableContextFromRoot(context), built.initial_state)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(1.0)
    after_first = resident_mb()
    simulator.AdvanceTo(args.duration)
    wall = time.perf_counter() - start
    end = resident_mb()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    loggers = [system for system in built.diagram.GetSystems()
               if type(system).__name__.startswith("VectorLogSink")]
    values = sum(logger.FindLog(context).data().size for logger in loggers)
    log_mb = 8 * values / 2**20
    # What the logs held after the first second, in proportion.
    log_growth = log_mb * (1.0 - 1.0 / args.duration)
    print(f"{args.scenario}, {'ideal loop' if args.ideal else 'whole loop'} "
          f"({loop or 'ideal actuators, true state'}), {args.duration:.0f} s simulated in "
          f"{wall:.0f} s (real-time factor {args.duration / wall:.2f})")
    print(f"resident after 1 s {after_first:.1f} MB, at the end {end:.1f} MB: grew "
          f"{end - after_first:.1f} MB; peak {peak:.1f} MB")
    print(f"{len(loggers)} loggers hold {log_mb:.1f} MB of samples ({log_growth:.1f} MB of them "
          f"logged after the first second; up to twice that resident)")
    print(f"growth beyond the logs: {end - after_first - log_growth:.1f} MB "
          f"(at most {end - after_first - log_growth:.1f}, at least "
          f"{end - after_first - 2 * log_growth:.1f} MB with doubling buffers; target <= 10 MB)")


if __name__ == "__main__":
    main()
