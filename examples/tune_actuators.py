"""Identifies K_vc schedules and tunes P/D of one leg's joints (mirrored to the other), with
`--upper-body` also the torso's and one arm's of the 25-DoF model (mirrored to the other arm);
writes the gains file."""

import argparse
import copy
import pathlib

import numpy as np

from drake_hid.actuators.hydraulic import sarcos_joint_config
from drake_hid.actuators.torque_bench import leg_joint_loads
from drake_hid.actuators.tuning import TunedActuatorGains, tune_joint

LEG = ("HAA", "HFE", "HFR", "KFE", "AR", "AFE", "AAA")
TORSO = ("B_TR", "B_TAA", "B_TFE")
ARM = ("SFE", "SAA", "HR", "EB")


def mirrored_entry(plant, tuned, name, other_side):
    """The same gains for the other leg's joint; a mirrored range mirrors the K_vc schedule."""
    other = copy.deepcopy(tuned)
    other.name = f"{other_side}_{name.split('_', 1)[1]}"
    a = plant.GetJointByName(name)
    b = plant.GetJointByName(other.name)
    lower_a, upper_a = a.position_lower_limits()[0], a.position_upper_limits()[0]
    lower_b, upper_b = b.position_lower_limits()[0], b.position_upper_limits()[0]
    if abs(lower_a - lower_b) > 1e-6 or abs(upper_a - upper_b) > 1e-6:
        other.velocity_compensation_positions = [-q for q in
                                                 reversed(tuned.velocity_compensation_positions)]
        other.velocity_compensation_gains = list(reversed(tuned.velocity_compensation_gains))
        other.k_u = list(reversed(tuned.k_u))
        other.k_x = list(reversed(tuned.k_x))
    return other


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--side", default="R", choices=["L", "R"],
                        help="leg to tune (the other is its mirror image)")
    parser.add_argument("--max_peak_db", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--upper-body", action="store_true",
                        help="also tune the torso and the arms (loads from the 25-DoF model, "
                             "the arm of --side mirrored to the other)")
    parser.add_argument("--output", default="tuned_actuator_gains.yaml")
    args = parser.parse_args()
    from pydrake.multibody.plant import MultibodyPlant
    from drake_hid.robot.model import add_robot
    variant = "25dof" if args.upper_body else "lower_body"
    plant = MultibodyPlant(0.0)
    add_robot(plant, variant=variant, weld_torso=False)
    plant.Finalize()
    other_side = "L" if args.side == "R" else "R"
    names = [f"{args.side}_{kind}" for kind in LEG]
    loads = leg_joint_loads(names)
    if args.upper_body:
        upper = list(TORSO) + [f"{args.side}_{kind}" for kind in ARM]
        loads.update(leg_joint_loads(upper, variant="25dof"))
        names += upper
    gains = TunedActuatorGains()
    print(f"{'joint':8s} {'load':>8s} {'hand Kp':>9s} {'hand BW':>8s} {'peak':>6s} "
          f"{'tuned Kp':>9s} {'Kd':>9s} {'BW':>7s} {'peak':>6s}  K_vc(q) [s/m]")
    for name in names:
        joint = plant.GetJointByName(name)
        config = sarcos_joint_config(name, joint.position_lower_limits()[0],
                                     joint.position_upper_limits()[0])
        tuned = tune_joint(config, loads[name], max_peak_db=args.max_peak_db, seed=args.seed)
        gains.joints.append(tuned)
        if not name.startswith("B_"):       # the torso's joints have no other side
            gains.joints.append(mirrored_entry(plant, tuned, name, other_side))
        print(f"{name:8s} {loads[name].inertia:8.3f} {config.proportional_gain:9.2e} "
              f"{tuned.hand_bandwidth_hz:8.1f} {tuned.hand_peak_db:6.2f} "
              f"{tuned.proportional_gain:9.2e} {tuned.derivative_gain:9.2e} "
              f"{tuned.bandwidth_hz:7.1f} {tuned.peak_db:6.2f}  "
              f"{np.round(tuned.velocity_compensation_gains, 3)}")
    output = pathlib.Path(args.output).resolve()
    gains.to_file(str(output))
    print(f"gains written to {output}")


if __name__ == "__main__":
    main()
