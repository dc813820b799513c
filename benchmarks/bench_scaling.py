"""How the control tick grows with the robot and with the hierarchy (a benchmark, not a test).

DoF: `momentum_balance` on the 14-joint lower body and on the 25-DoF variant (arms and torso),
the same hierarchy, each replaying the ticks of its own simulated run with four 5 Ns pushes.
Levels: the 14-DoF run's ticks replayed through the same tasks cut into 2 to 5 strict levels
(constraints | motion as in the scenario, then momentum, posture and forces apart, then the
constraints' equalities above their inequalities).

    python benchmarks/bench_scaling.py [--duration 3] [--repeats 2]

Prints median, p99 and max of the whole tick per case and the ratios of medians.
"""

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from bench_controller import PUSHES, SCENARIOS, record_ticks  # noqa: E402

from drake_hid.sim.builder import build_diagram  # noqa: E402
from drake_hid.sim.scenario import load_scenario  # noqa: E402

EQUALITIES = "[!NewtonEuler {}, !Contact {}]"
INEQUALITIES = ("[!TorqueLimits {}, !CenterOfPressure {}, !Friction { coefficient: 0.8 }, "
                "!JointAccelerationLimits {}]")
CONSTRAINTS = ("[!NewtonEuler {}, !TorqueLimits {}, !Contact {}, !CenterOfPressure {}, "
               "!Friction { coefficient: 0.8 }, !JointAccelerationLimits {}]")
MOMENTUM = "!Momentum { position_integral_gain: [10, 10, 40] }"
POSTURE = "!Posture { weight: 0.1 }"
FORCES = "!ForceRegularizer { weight: 0.01 }"
LEVELS = {
    2: [CONSTRAINTS, f"[{MOMENTUM}, {POSTURE}, {FORCES}]"],
    3: [CONSTRAINTS, f"[{MOMENTUM}]", f"[{POSTURE}, {FORCES}]"],
    4: [CONSTRAINTS, f"[{MOMENTUM}]", f"[{POSTURE}]", f"[{FORCES}]"],
    5: [EQUALITIES, INEQUALITIES, f"[{MOMENTUM}]", f"[{POSTURE}]", f"[{FORCES}]"],
}


def hierarchy(levels):
    entries = ", ".join(f"{{name: level{k + 1}, tasks: {tasks}}}" for k, tasks in enumerate(levels))
    return f"controller: !Hierarchical {{levels: [{entries}]}}"


def scenario(duration, variant="lower_body", levels=2):
    robot = "{variant: 25dof, weld_torso: false}" if variant == "25dof" else "{}"
    text = (f"{{duration_s: {duration}, pushes: {PUSHES}, robot: {robot}, "
            f"{hierarchy(LEVELS[levels])}}}")
    return load_scenario(SCENARIOS, "momentum_balance", text)


def record(chosen):
    recorded, result = record_ticks(chosen)
    return recorded, result.summary["fell"]


def replay(chosen, recorded, repeats):
    controller = build_diagram(chosen).controller
    timing = controller.diagnostics_layout.timing
    ticks = []
    for _ in range(repeats):
        for x, refs in recorded:
            _, d = controller.compute(x, refs)
            ticks.append(d[timing][3])
    ticks = 1e3 * np.array(ticks)
    return np.median(ticks), np.percentile(ticks, 99), ticks.max(), controller


def line(label, stats):
    print(f"  {label:<34} median {stats[0]:6.3f}  p99 {stats[1]:6.3f}  max {stats[2]:6.3f} ms")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()

    print("DoF (momentum_balance, the same hierarchy):")
    medians = {}
    recorded_14 = None
    for variant in ("lower_body", "25dof"):
        chosen = scenario(args.duration, variant)
        recorded, fell = record(chosen)
        if variant == "lower_body":
            recorded_14 = recorded
        *stats, controller = replay(chosen, recorded, args.repeats)
        medians[variant] = stats[0]
        line(f"{variant} (nv {controller.robot.nv}{', fell' if fell else ''})", stats)
    print(f"  ratio of medians 25 DoF / 14 DoF: {medians['25dof'] / medians['lower_body']:.2f}"
          f" (target <= 2.5)")

    print("Levels (14 DoF, the same tasks and ticks):")
    by_levels = {}
    for count in LEVELS:
        chosen = scenario(args.duration, levels=count)
        *stats, controller = replay(chosen, recorded_14, args.repeats)
        by_levels[count] = stats[0]
        line(f"{count} levels ({len(controller.hierarchy.cascade_levels)} in the cascade)", stats)
    print(f"  ratio of medians 5 levels / 2 levels: {by_levels[5] / by_levels[2]:.2f} "
          f"(target <= 2.0)")


if __name__ == "__main__":
    main()
