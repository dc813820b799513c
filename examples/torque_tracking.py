"""Runs the seed's 15 Hz / 5 N m knee torque-tracking bench with and without velocity compensation."""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from drake_hid.actuators.hydraulic import (  # noqa: E402
    HydraulicActuatorConfig, Hydraulic, sarcos_joint_config)
from drake_hid.actuators.torque_bench import (  # noqa: E402
    BenchRun, TorqueBench, run_torque_bench)
from drake_hid.actuators.tuning import TunedActuatorGains  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--joint", default="L_KFE")
    parser.add_argument("--frequency", type=float, default=15.0)
    parser.add_argument("--amplitude", type=float, default=5.0)
    parser.add_argument("--gains", default="", help="tuned gains file (tune_actuators.py)")
    parser.add_argument("--output", default="torque_tracking.png")
    args = parser.parse_args()
    actuator = None
    if args.gains:
        from pydrake.multibody.plant import MultibodyPlant
        from drake_hid.robot.model import add_robot
        plant = MultibodyPlant(0.0)
        add_robot(plant)
        plant.Finalize()
        joint = plant.GetJointByName(args.joint)
        actuator = TunedActuatorGains.from_file(args.gains).apply(HydraulicActuatorConfig(
            joints=[sarcos_joint_config(args.joint, joint.position_lower_limits()[0],
                                        joint.position_upper_limits()[0])]))
    figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for axis, compensation in zip(axes, [True, False]):
        config = TorqueBench(joint=args.joint, frequency_hz=args.frequency,
                                   amplitude_nm=args.amplitude)
        result = run_torque_bench(config, BenchRun(
            actuator=actuator, hydraulic=Hydraulic(velocity_compensation=compensation)))
        label = "with" if compensation else "without"
        print(f"{label} velocity compensation: torque_amplitude_ratio "
              f"{result.amplitude_ratio:.3f}, torque_phase_lag_deg {result.phase_lag_deg:.1f}, "
              f"torque_rms_error_nm {result.rms_error_nm:.2f}")
        keep = result.t >= config.settle_s
        axis.plot(result.t[keep], result.command[keep], "k--", label="command")
        axis.plot(result.t[keep], result.measured[keep], "C0" if compensation else "C3",
                  label="load cell")
        axis.set_title(f"{args.joint}, {args.frequency:g} Hz / {args.amplitude:g} N m, {label} "
                       f"velocity compensation: ratio {result.amplitude_ratio:.2f}, lag "
                       f"{result.phase_lag_deg:.0f} deg, RMS {result.rms_error_nm:.2f} N m",
                       fontsize=9)
        axis.set_ylabel("torque [N m]")
        axis.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    figure.tight_layout()
    output = pathlib.Path(args.output).resolve()
    figure.savefig(output, dpi=120)
    print(f"plot written to {output}")


if __name__ == "__main__":
    main()
