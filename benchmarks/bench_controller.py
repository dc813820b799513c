"""Per-tick time of the hierarchical controller on momentum_balance (a benchmark, not a test).

Simulates momentum_balance with the four 5 Ns pelvis pushes, records every tick's state and
references, then replays the ticks through a fresh controller in a tight loop and prints the
distribution (median, p99, max) of: robot quantities, task assembly, each level's solve, the
whole tick; split by ticks that needed no QP and ticks that did. The seed's maximum for this
hierarchy is 0.4 ms (C++, i7-2600 at 3.4 GHz); `--experiment NAME` replays one of
diagrams/experiments.yaml instead, against its maximum in the seed's table.

    python benchmarks/bench_controller.py [--repeats 3] [--experiment squat_high]
        [--override '{controller: !Hierarchical {solver: {active_set: false}}}']
"""

import argparse
import pathlib

import numpy as np

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.experiments import SOLVE_TIME_MAXIMA_MS
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

PUSHES = ("[{body: pelvis, start_s: 0.5, duration_s: 0.1, force_W: [50, 0, 0]},"
          " {body: pelvis, start_s: 2.0, duration_s: 0.1, force_W: [-50, 0, 0]},"
          " {body: pelvis, start_s: 3.5, duration_s: 0.1, force_W: [0, 50, 0]},"
          " {body: pelvis, start_s: 5.0, duration_s: 0.1, force_W: [0, -50, 0]}]")

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"
EXPERIMENTS = SCENARIOS.with_name("experiments.yaml")


def stats(name, values_ms):
    v = np.asarray(values_ms)
    print(f"  {name:<28} median {np.median(v):7.3f}  p99 {np.percentile(v, 99):7.3f}  "
          f"max {np.max(v):7.3f} ms   (n = {len(v)})")


def record_ticks(scenario):
    """Simulates the scenario; returns ([(x, refs)] every tick the controller saw, the run)."""
    built = build_diagram(scenario)
    recorded = []
    original = built.controller.compute

    def recording(x, refs):
        recorded.append((np.array(x), np.array(refs)))
        return original(x, refs)

    built.controller.compute = recording
    return recorded, run_scenario(scenario, built=built)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="replays of the recorded ticks")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated s (default 6.5 for momentum_balance, else the "
                             "experiment's own)")
    parser.add_argument("--experiment", default=None,
                        help="a scenario of diagrams/experiments.yaml instead of momentum_balance "
                             "with pushes (e.g. squat_high, single_support, full_stack_25dof)")
    parser.add_argument("--override", default="{}",
                        help="YAML keys over the scenario's (e.g. a solver option to compare)")
    args = parser.parse_args()
    override = args.override.strip()
    if not (override.startswith("{") and override.endswith("}")):
        parser.error(f"--override must be a YAML flow mapping {{...}}, got {args.override!r}")
    extra = override[1:-1].strip()
    extra = f", {extra}" if extra else ""
    if args.experiment is None:
        scenario = load_scenario(
            SCENARIOS, "momentum_balance",
            f"{{duration_s: {args.duration or 6.5}, pushes: {PUSHES}{extra}}}")
        seed_max_ms = 0.4
    else:
        duration = f"duration_s: {args.duration}" if args.duration else ""
        joined = ", ".join(part for part in (duration, extra.lstrip(", ")) if part)
        scenario = load_scenario(EXPERIMENTS, args.experiment, f"{{{joined}}}")
        seed_max_ms = SOLVE_TIME_MAXIMA_MS.get(args.experiment)
    print(f"{args.experiment or 'momentum_balance'}: {scenario.duration_s} s")
    recorded, result = record_ticks(scenario)
    print(f"simulated {result.summary['duration_s']:.1f} s, fell: {result.summary['fell']}, "
          f"{len(recorded)} ticks recorded")

    # Replay through a fresh controller, in a tight loop.
    controller = build_diagram(scenario).controller
    lay = controller.diagnostics_layout
    names = [level["name"] for level in result.summary["levels"]]
    rows = []
    for _ in range(args.repeats):
        for x, refs in recorded:
            _, d = controller.compute(x, refs)
            rows.append(d.copy())
    rows = np.array(rows)
    timing = 1e3 * rows[:, lay.timing]
    qp = np.zeros(len(rows), dtype=bool)
    for k in range(len(names)):
        qp |= rows[:, lay.level(k, "status")] == 1
    print(f"replayed {len(rows)} ticks; {100 * qp.mean():.1f} % needed a QP")
    print("all ticks:")
    stats("robot quantities", timing[:, 0])
    stats("task assembly", timing[:, 1])
    for k, name in enumerate(names):
        stats(f"level {k + 1} ({name})", 1e3 * rows[:, lay.level(k, "solve_time")])
    stats("cascade (all levels)", timing[:, 2])
    stats("whole tick", timing[:, 3])
    if qp.any() and (~qp).any():
        print("ticks without a QP:")
        stats("whole tick", timing[~qp, 3])
        print("ticks with a QP:")
        stats("whole tick", timing[qp, 3])
        print(f"ratio of medians, QP / no QP: "
              f"{np.median(timing[qp, 3]) / np.median(timing[~qp, 3]):.2f}")
    if seed_max_ms is not None:
        print(f"fraction of ticks under the seed's {seed_max_ms} ms: "
              f"{np.mean(timing[:, 3] < seed_max_ms):.3f}")


if __name__ == "__main__":
    main()
