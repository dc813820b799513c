"""What a simulation step costs outside the controller's tick (a benchmark, not a test).

Two parts (docs/performance.md, "Simulation step"):

1. The real-time factor (the run summary's `realtime_factor`: simulated time over the wall time
   of Initialize + AdvanceTo, headless) of the four loops of issue 16: momentum_balance with
   ideal actuators, and diagrams/experiments.yaml push_recovery (capture planner on) with ideal
   actuators, hydraulic actuators, and hydraulic actuators + sensors + estimator. The variants
   alternate, `--repeats` times, so that a change of machine load hits all alike; median and
   max over the repeats, and the controller tick's median for reference.
2. Per-call times of the parts of a step that are not the controller's `compute`, on a
   full-loop push_recovery state (hydraulic, sensors, estimator, planner) simulated to
   `--at` s: the hydraulic update, FootContactForces, ReferenceSource, the estimator's step,
   the IMU's and one F/T sensor's true readings, the capture planner's output and its
   relinearisation of all knots; and on the seed loop's state (`loop: seed`), the invariant
   EKF's step and its stance correction of the joint velocities. Each is called `--calls`
   times; median, p99, max.

3. With `--memory DURATION`: the process's RSS at every simulated second of full-loop
   push_recovery runs of DURATION s, its growth after the first second (issue 16: <= 10 MB over
   60 s) and the size of the logs the run returns: once with the logs kept in memory, once
   streamed to a temporary directory (`run_scenario(log_directory=...)`), each run in a
   process of its own.

    python benchmarks/bench_simulation_step.py [--repeats 2] [--duration 4] [--calls 2000]
        [--skip-runs] [--memory 60]
"""

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector

from bench_controller import stats  # the benchmarks' one distribution line
from drake_hid.sensors.ekf_estimator import stance_joint_velocities
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1]
FULL = "{actuator: !Hydraulic {}, sensors: {enabled: true}, estimator: {enabled: true}}"
LOOPS = {
    "momentum_balance ideal": ("scenarios.yaml", "momentum_balance", "{}"),
    "push_recovery ideal": ("experiments.yaml", "push_recovery", "{}"),
    "push_recovery hydraulic": ("experiments.yaml", "push_recovery", "{actuator: !Hydraulic {}}"),
    "push_recovery hydraulic+sensors+estimator": ("experiments.yaml", "push_recovery", FULL),
    # The seed's whole loop as one setting (tuned gains, the EKF, the one-tick delay).
    "momentum_balance loop: seed": ("scenarios.yaml", "momentum_balance", "{loop: seed}"),
    "push_recovery loop: seed": ("experiments.yaml", "push_recovery", "{loop: seed}"),
}


def realtime_factors(repeats, duration):
    results = {name: [] for name in LOOPS}
    ticks = {name: [] for name in LOOPS}
    for _ in range(repeats):
        for name, (file, scenario_name, text) in LOOPS.items():
            scenario = load_scenario(ROOT / "diagrams" / file, scenario_name, text)
            summary = run_scenario(scenario, duration_s=duration).summary
            results[name].append(summary["realtime_factor"])
            ticks[name].append(summary["tick_ms_median"])
    print(f"real-time factor, {duration:g} s runs, {repeats} repeats (median / max):")
    for name in LOOPS:
        print(f"  {name:<44} {np.median(results[name]):5.3f} / {np.max(results[name]):5.3f}"
              f"   (controller tick median {np.median(ticks[name]):.3f} ms)")


def timed(function, calls):
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        function()
        times.append(1e3 * (time.perf_counter() - start))
    return times


def component_times(at, calls):
    scenario = load_scenario(ROOT / "diagrams" / "experiments.yaml", "push_recovery", FULL)
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(built.plant.GetMyMutableContextFromRoot(root),
                                          built.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(at)
    diagram = built.diagram

    def system(name):
        sub = diagram.GetSubsystemByName(name)
        return sub, sub.GetMyContextFromRoot(root)

    print(f"per call, on the full-loop push_recovery state at t = {at:g} s ({calls} calls):")
    actuator, actuator_context = system("hydraulic_actuators")
    state = actuator_context.get_discrete_state(0).value().copy()
    tau, xq = actuator._inputs(actuator_context)
    n = actuator.num_joints
    u = np.zeros(n)
    stats("hydraulic update (core.step)",
          timed(lambda: actuator.core.step(state, tau, xq[:n], xq[n:], u), calls))
    feet, feet_context = system("foot_contact_forces")
    out = BasicVector(feet.get_output_port().size())
    stats("FootContactForces", timed(lambda: feet._calc(feet_context, out), calls))
    references = built.references
    stats("ReferenceSource.evaluate", timed(lambda: references.evaluate(root.get_time()), calls))
    estimator, estimator_context = system("state_estimator")
    inputs = [np.array(value) for value in estimator._inputs(estimator_context)]
    memory = estimator_context.get_discrete_state(estimator._memory_index).value().copy()
    t = root.get_time()
    stats("StateEstimator.step", timed(lambda: estimator.step(t, *inputs, memory), calls))
    imu, imu_context = system("imu")
    stats("Imu true readings", timed(lambda: imu._true_readings(imu_context), calls))
    force_torque, force_torque_context = system("l_ft_sensor_sensor")
    stats("ForceTorqueSensor true wrench",
          timed(lambda: force_torque._true(force_torque_context), calls))
    planner, planner_context = system("capture_planner")
    out = BasicVector(planner.GetOutputPort("references").size())
    stats("CapturePlanner references",
          timed(lambda: planner._calc_references(planner_context, out), calls))
    sqp = planner.sqp
    xd = planner_context.get_discrete_state(planner.state_index).get_value()
    plan = xd[planner.HEADER:].reshape(sqp.n, 9).copy()
    stats("planner relinearisation", timed(lambda: sqp._knot_rows(plan), max(calls // 10, 10)))
    seed_estimator_times(at, calls)


def seed_estimator_times(at, calls):
    """The seed loop's estimator (the invariant EKF with its stance correction of the joint
    velocities) on push_recovery's `loop: seed` state at `at` s: its whole step, and the
    correction alone (on a copy of the step's output, standing)."""
    scenario = load_scenario(ROOT / "diagrams" / "experiments.yaml", "push_recovery",
                             "{loop: seed}")
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(at)
    estimator = built.extras["estimator"]
    context = estimator.GetMyContextFromRoot(simulator.get_context())
    print(f"per call, on the seed loop's push_recovery state at t = {at:g} s ({calls} calls):")
    stats("InvariantEkfEstimator.step", timed(lambda: estimator._step_of(context), calls))
    x = estimator._step_of(context)[0].copy()
    stance = np.ones(len(estimator.soles))

    def correct():
        stance_joint_velocities(estimator.plant, estimator.context, estimator.soles,
                                estimator._chains, stance, x.copy(), estimator.nq)

    stats("  of which stance correction", timed(correct, calls))


def memory_growth(duration, streamed):
    """One run's RSS growth (the process is a fresh one: `memory_runs`)."""
    from drake_hid.sim import simulation

    page = os.sysconf("SC_PAGE_SIZE")

    def rss_mb():
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * page / 2**20

    samples = {}

    def record(progress, t, root_context=None):   # the fall monitor calls it every 10 ms
        samples.setdefault(int(t + 1e-9), rss_mb())

    scenario = load_scenario(ROOT / "diagrams" / "experiments.yaml", "push_recovery", FULL)
    simulation.Progress.__call__ = record
    with tempfile.TemporaryDirectory() as directory:
        result = run_scenario(scenario, duration_s=duration,
                              log_directory=directory if streamed else None)
        last = max(samples)
        logs = sum(value.nbytes for value in result.logs.values()) / 2**20
        label = "logs streamed to disk" if streamed else "logs in memory"
        print(f"memory, full-loop push_recovery {duration:g} s, {label} (realtime_factor "
              f"{result.summary['realtime_factor']:.3f}): RSS {samples[1]:.1f} MB at 1 s, "
              f"{samples[last]:.1f} MB at {last} s: growth {samples[last] - samples[1]:.1f} MB; "
              f"the run's logs {logs:.1f} MB", flush=True)
        print("  RSS every 10 s: " + ", ".join(f"{t} s {mb:.1f}" for t, mb in samples.items()
                                               if t % 10 == 0 or t < 10), flush=True)


def memory_runs(duration):
    """`memory_growth` with the logs in memory, then streamed, each in a process of its own
    (so that neither reuses memory the other freed)."""
    for mode in ("memory", "streamed"):
        subprocess.run([sys.executable, __file__, "--memory-run", mode, str(duration)],
                       check=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--at", type=float, default=0.5, help="state of the per-call timings [s]")
    parser.add_argument("--skip-runs", action="store_true", help="only the per-call timings")
    parser.add_argument("--memory", type=float, default=0.0, metavar="DURATION",
                        help="also the RSS growth of a full-loop run this long [s]")
    parser.add_argument("--memory-run", nargs=2, metavar=("MODE", "DURATION"),
                        help=argparse.SUPPRESS)   # one run of --memory: memory or streamed
    args = parser.parse_args()
    if args.memory_run:
        memory_growth(float(args.memory_run[1]), args.memory_run[0] == "streamed")
        return
    component_times(args.at, args.calls)
    if not args.skip_runs:
        realtime_factors(args.repeats, args.duration)
    if args.memory > 0:
        memory_runs(args.memory)


if __name__ == "__main__":
    main()
