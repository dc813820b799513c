"""Can the controller carry out a capture plan? Runs the torso-front push with the CoM reference
taken from a `capture.py` plan from its start time on.

    python docs/studies/push_capture/follow_plan.py --plan results/push_capture/plan.npz

The plan (OUT.npz and OUT.json of `capture.py --t-start T --out OUT`) starts from the logged
state at T, after the push. From T to T + horizon the `references` system's CoM position,
velocity and acceleration (x and z; y is left as it is) are the plan's, shifted by the
difference between the plant's CoM and the planar model's at T; before and after, the
scenario's own. Nothing else changes: the scenario is `push_recovery` of
diagrams/experiments.yaml with the push the plan was made for, its hierarchy with the momentum
task's angular rows weighted by --angular-weight. A study, not a controller: the plan is solved
offline (seconds), and it replaces `ReferenceSource` in the builder for this process only.
"""

import argparse
import json
import pathlib

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

import drake_hid.sim.builder as builder
from drake_hid.control.references import ReferenceSource
from drake_hid.robot import model as hid_model
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.tasks import Momentum, Posture

import initial_state


def plan_reference(plan_path):
    """Reads a plan: returns (t [s] (n,), CoM x, z in World [m] (n, 2), their rates (n, 2),
    their accelerations (n, 2)), the planar CoM shifted onto the plant's at the plan's start."""
    plan = np.load(plan_path)
    settings = json.loads(pathlib.Path(plan_path).with_suffix(".json").read_text())["settings"]
    t_start = settings["t_start"]
    t, unique = np.unique(plan["fine_t"] + t_start, return_index=True)
    centroidal = plan["fine_centroidal"][unique]
    com, rate = centroidal[:, :2], centroidal[:, 2:4]
    acceleration = np.stack([np.gradient(rate[:, j], t) for j in range(2)], axis=1)
    plant = MultibodyPlant(0.0)
    hid_model.add_robot(plant, weld_torso=True)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    state_time, state, _ = initial_state.load_log(settings["log"])
    initial_state.set_logged_state(plant, context, state_time, state, t_start)
    com_W = plant.CalcCenterOfMassPositionInWorld(context)
    return t, com + (com_W[[0, 2]] - com[0]), rate, acceleration, settings


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--plan", required=True, help="capture.py's OUT.npz (OUT.json beside)")
    parser.add_argument("--angular-weight", type=float, default=0.1,
                        help="the momentum task's angular_weight [%(default)s]")
    parser.add_argument("--duration", type=float, default=6.0, help="[s] [%(default)s]")
    args = parser.parse_args()
    t, com, rate, acceleration, settings = plan_reference(args.plan)

    class PlanReferences(ReferenceSource):
        def evaluate(self, time):
            out = super().evaluate(time)
            if t[0] <= time <= t[-1]:
                for j, axis in enumerate((0, 2)):
                    out[self.layout.com_position.start + axis] = np.interp(time, t, com[:, j])
                    out[self.layout.com_velocity.start + axis] = np.interp(time, t, rate[:, j])
                    out[self.layout.com_acceleration.start + axis] = np.interp(
                        time, t, acceleration[:, j])
            return out

    builder.ReferenceSource = PlanReferences
    _, _, pushes = initial_state.load_log(settings["log"])
    push = pushes[0]
    text = ("{duration_s: %g, capture_planner: {enabled: false}, pushes: [{body: %s, start_s: %g, duration_s: %g, force_W: [%s], "
            "p_BoBq_B: [%s]}]}" % (args.duration, push["body"], push["start_s"],
                                   push["duration_s"], ", ".join(map(str, push["force_W"])),
                                   ", ".join(map(str, settings["push_point"]))))
    scenario = load_scenario("diagrams/experiments.yaml", "push_recovery", text)
    for level in scenario.controller.levels:
        for task in level.tasks:
            if isinstance(task, Momentum):
                task.angular_weight = args.angular_weight
    result = run_scenario(scenario)
    summary = result.summary
    lay = result.built.controller.diagnostics_layout
    d, dt = result.logs["diagnostics"], result.logs["diagnostics_time"]
    inside = (dt >= t[0]) & (dt <= t[-1])
    error = np.linalg.norm(d[inside][:, lay.com] - d[inside][:, lay.com_reference], axis=1)
    print(json.dumps(dict(
        fell=summary["fell"], fall_time_s=summary.get("fall_time_s"),
        plan=f"{t[0]:.3f}-{t[-1]:.3f} s", com_error_from_plan_max_mm=1e3 * float(error.max()),
        com_error_final_mm=1e3 * summary["com_error_final_m"],
        posture_weight=[task.weight for level in scenario.controller.levels
                        for task in level.tasks if isinstance(task, Posture)])))


if __name__ == "__main__":
    main()
