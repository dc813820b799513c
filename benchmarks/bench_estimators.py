"""The two state estimators side by side: errors against the true state and cost per tick.

For each case (a scenario, an actuator) and each estimator kind in the controller's loop
(`sensors: {enabled: true}, estimator: {enabled: true, kind: KIND}`; the sensors' noise seeded
by the scenario's `random_seed`, so both runs of a case draw the same noise for the same
motion), the run is simulated with a monitor that, at every 1 ms tick, reads the in-loop
estimator's inputs and feeds the same values to one standalone estimator of each kind (own
Context, `FixValue` inputs, one output evaluation and one periodic update per tick). So each
run gives both estimators' errors on identical sensor data, the in-loop one's figures in the
closed loop, and their costs measured tick by tick interleaved (order alternating) under the
same machine load. (The standalone copy of the in-loop kind reproduces the in-loop estimate:
its largest difference is printed.)

Errors against the plant's state at the same instant (so they include the sensors' one-tick
sampling delay, as the controller sees it), RMS over the run's ticks: the pelvis orientation
[rad] (angle of R_est R_true^T), the pelvis linear velocity [m/s] (norm), the CoM position [m]
(norm, the CoM of the estimated state against the true one; absolute position is unobservable
to both estimators, so it drifts). How well the loop balanced on the in-loop estimate: the RMS
of the true CoM's distance from its reference ("CoM tracking"). Costs [us]: one output evaluation (the estimation step)
plus the update event that stores it, every tick but the first (which loads compiled kernels).

    python benchmarks/bench_estimators.py [--cases push_recovery,squat_low,single_support]
        [--actuators ideal,hydraulic] [--duration S] [--ekf-foot-noise 0.01,0.001]

`--ekf-foot-noise` adds standalone EKFs with those values of `estimator.ekf.foot_velocity_noise`
(how far the filter lets a standing sole drift) beside the two kinds, fed the same inputs: the
noise model's choice measured on identical sensor data.
"""

import argparse
import copy
import math
import pathlib
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_hid.robot.model import SOLE_FRAMES
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.sensors.ekf_estimator import InvariantEkfEstimator
from drake_hid.sensors.estimator import ESTIMATOR_KINDS, StateEstimator
from drake_hid.sim.builder import build_diagram, make_controller_plant
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import FallMonitor

ROOT = pathlib.Path(__file__).resolve().parents[1]
# case -> (file, scenario name); push_recovery is scenarios.yaml's momentum_balance + 5 Ns push
CASES = {"push_recovery": ("diagrams/scenarios.yaml", "push_recovery"),
         "squat_low": ("diagrams/experiments.yaml", "squat_low"),
         "squat_high": ("diagrams/experiments.yaml", "squat_high"),
         "single_support": ("diagrams/experiments.yaml", "single_support"),
         "full_stack_25dof_reach": ("diagrams/experiments.yaml", "full_stack_25dof_reach")}
# --actuators names -> the scenario's actuator entry
ACTUATORS = {"ideal": "!Ideal {}", "hydraulic": "!Hydraulic {}"}
CLASSES = {"complementary": StateEstimator, "ekf": InvariantEkfEstimator}
INPUTS = ("joint_state", "imu_orientation", "imu_angular_velocity", "imu_linear_acceleration",
          "references", "foot_wrenches")


class Shadow:
    """A standalone estimator of one kind, stepped by hand on given inputs."""

    def __init__(self, kind, scenario, built, config=None):
        plant = make_controller_plant(scenario)
        self.system = CLASSES[kind](plant, RobotQuantities(plant, SOLE_FRAMES),
                                    config or scenario.estimator, built.initial_state,
                                    built.controller.reference_layout)
        self.context = self.system.CreateDefaultContext()
        self.ports = {name: self.system.GetInputPort(name) for name in INPUTS
                      if self.system.HasInputPort(name)}
        self.output = self.system.get_output_port()
        self.estimates, self.costs = [], []

    def tick(self, t, inputs):
        for name, port in self.ports.items():
            port.FixValue(self.context, inputs[name])
        self.context.SetTime(t)
        start = time.perf_counter()
        x = self.output.Eval(self.context)
        update = self.system.EvalUniquePeriodicDiscreteUpdate(self.context)
        self.context.SetDiscreteState(update)
        self.costs.append(time.perf_counter() - start)
        self.estimates.append(np.array(x))


def foot_noise_config(estimator_config, value):
    """The scenario's estimator configuration as an EKF with `foot_velocity_noise` = value."""
    config = copy.deepcopy(estimator_config)
    config.kind = "ekf"
    config.ekf.foot_velocity_noise = value
    config.validate()
    return config


def simulate(case, actuator, kind, duration, foot_noises=()):
    filename, name = CASES[case]
    text = (f"{{actuator: {ACTUATORS[actuator]}, sensors: {{enabled: true}}, "
            f"estimator: {{enabled: true, kind: {kind}}}}}")
    scenario = load_scenario(ROOT / filename, name, text)
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    plant = built.plant
    plant_context = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositionsAndVelocities(plant_context, built.initial_state)
    estimator = built.extras["estimator"]
    estimator_context = estimator.GetMyContextFromRoot(root)
    in_loop_ports = {name: estimator.GetInputPort(name) for name in INPUTS
                     if name != "imu_linear_acceleration"}
    imu = built.diagram.GetSubsystemByName("imu")
    imu_context = imu.GetMyContextFromRoot(root)
    shadows = {k: Shadow(k, scenario, built) for k in ESTIMATOR_KINDS}
    for value in foot_noises:
        shadows[f"ekf, foot_velocity_noise {value:g}"] = Shadow(
            "ekf", scenario, built, foot_noise_config(scenario.estimator, value))
    order = list(shadows.values())
    true_states, in_loop, times = [], [], []
    fall = FallMonitor(built, None, scenario.monitor)
    t_last = [-1.0]

    def monitor(context):
        t = context.get_time()
        # (called after Initialize and after each step: the inputs the update at t sees)
        if not true_states or t > t_last[0]:
            t_last[0] = t
            inputs = {name: port.Eval(estimator_context) for name, port in in_loop_ports.items()}
            inputs["imu_linear_acceleration"] = imu.GetOutputPort(
                "linear_acceleration").Eval(imu_context)
            order.reverse()
            for shadow in order:
                shadow.tick(t, inputs)
            in_loop.append(np.array(estimator.get_output_port().Eval(estimator_context)))
            true_states.append(plant.GetPositionsAndVelocities(plant_context).copy())
            times.append(t)
        return fall(context)

    simulator.set_monitor(monitor)
    simulator.Initialize()
    simulator.AdvanceTo(min(duration, scenario.duration_s) if duration else scenario.duration_s)
    fall.check_final(root)
    return built, np.array(times), np.array(true_states), np.array(in_loop), shadows, fall


def com_tracking(built, times, true_states):
    """RMS [m] of the true CoM's distance from the references' CoM: how well the loop balanced."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    distances = []
    for t, x in zip(times, true_states):
        plant.SetPositionsAndVelocities(context, x)
        com = plant.CalcCenterOfMassPositionInWorld(context, [built.robot_instance])
        distances.append(np.linalg.norm(com - built.references.evaluate(t)[0:3]))
    return float(np.sqrt(np.mean(np.square(distances))))


def errors(built, true_states, estimates):
    """RMS errors (orientation [rad], pelvis velocity [m/s], CoM [m]) of estimates (N, nx)."""
    plant = built.plant
    nq = plant.num_positions()
    context = plant.CreateDefaultContext()
    instance = [built.robot_instance]
    angle, velocity, com = [], [], []
    for x_true, x_est in zip(true_states, estimates):
        q_t, q_e = x_true[:4], x_est[:4] / np.linalg.norm(x_est[:4])
        angle.append(2.0 * math.acos(min(1.0, abs(float(q_t @ q_e)))))
        velocity.append(np.linalg.norm(x_true[nq + 3:nq + 6] - x_est[nq + 3:nq + 6]))
        plant.SetPositionsAndVelocities(context, x_true)
        com_true = plant.CalcCenterOfMassPositionInWorld(context, instance)
        plant.SetPositionsAndVelocities(context, x_est)
        com.append(np.linalg.norm(plant.CalcCenterOfMassPositionInWorld(context, instance)
                                  - com_true))
    rms = lambda values: float(np.sqrt(np.mean(np.square(values))))  # noqa: E731
    return rms(angle), rms(velocity), rms(com)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="push_recovery,squat_low,single_support")
    parser.add_argument("--actuators", default="ideal")
    parser.add_argument("--duration", type=float, default=None,
                        help="cap each run's simulated time [s] (default: the scenario's)")
    parser.add_argument("--ekf-foot-noise", default="",
                        help="comma-separated foot_velocity_noise values [m/s/sqrt(Hz)] of "
                             "extra standalone EKFs")
    args = parser.parse_args()
    for actuator in args.actuators.split(","):
        if actuator not in ACTUATORS:
            parser.error(f"--actuators: {actuator!r} is not one of {list(ACTUATORS)}")
    for case in args.cases.split(","):
        if case not in CASES:
            parser.error(f"--cases: {case!r} is not one of {list(CASES)}")
    foot_noises = []
    for text in (v.strip() for v in args.ekf_foot_noise.split(",")):
        if not text:
            continue
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not value > 0 or not math.isfinite(value):
            parser.error(f"--ekf-foot-noise: {text!r} is not a positive number")
        if any(f"{value:g}" == f"{v:g}" for v in foot_noises):
            parser.error(f"--ekf-foot-noise: {text!r} is given twice")
        foot_noises.append(value)
    rows = []
    for case in args.cases.split(","):
        for actuator in args.actuators.split(","):
            for kind in ESTIMATOR_KINDS:
                wall = time.perf_counter()
                built, times, true_states, in_loop, shadows, fall = simulate(
                    case, actuator, kind, args.duration, foot_noises)
                tracking = com_tracking(built, times, true_states)
                wall = time.perf_counter() - wall
                replay = np.max(np.abs(shadows[kind].estimates - in_loop)) if len(in_loop) else 0
                status = f"fell at {fall.fall_time:.2f} s" if fall.fell else "stood"
                status += f", CoM tracking RMS {1e3 * tracking:.2f} mm"
                print(f"{case}, {actuator}, {kind} in the loop: {len(in_loop)} ticks, {status}, "
                      f"wall {wall:.0f} s; standalone {kind} reproduces the in-loop estimate to "
                      f"{replay:.1e}", flush=True)
                for evaluated, shadow in shadows.items():
                    angle, velocity, com = errors(built, true_states, shadow.estimates)
                    # (the first tick, which loads the compiled kernels, left out)
                    cost = 1e6 * np.asarray(shadow.costs[1:])
                    rows.append((case, actuator, kind, status, evaluated, angle, velocity, com,
                                 np.median(cost), np.percentile(cost, 99), np.max(cost)))
    print()
    print("| run | actuator | in the loop | outcome | estimator | orientation RMS [rad] | "
          "base velocity RMS [m/s] | CoM RMS [m] | cost median [us] | p99 [us] | max [us] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print("| {} | {} | {} | {} | {} | {:.2e} | {:.2e} | {:.2e} | {:.0f} | {:.0f} | {:.0f} |"
              .format(*row))


if __name__ == "__main__":
    main()
