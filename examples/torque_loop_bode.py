"""Bode plot of the knee's torque loop from Drake's Linearize, beside simulated bench points."""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_hid.actuators.torque_bench import (  # noqa: E402
    BenchRun, TorqueBench, linearize_torque_loop, run_torque_bench)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--joint", default="L_KFE")
    parser.add_argument("--initial-position", type=float, default=0.7)
    parser.add_argument("--amplitudes", type=float, nargs="+", default=[5.0, 0.1],
                        help="sine amplitudes of the simulated points [N m]")
    parser.add_argument("--frequencies", type=float, nargs="+",
                        default=[2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0],
                        help="frequencies of the simulated points [Hz]")
    parser.add_argument("--output", default="torque_loop_bode.png")
    args = parser.parse_args()
    config = TorqueBench(joint=args.joint, initial_position=args.initial_position)
    linear = linearize_torque_loop(config)
    gain, lag = linear.gain_and_lag(15.0)
    print(f"Linearize, 15 Hz: gain {gain:.3f}, phase lag {lag:.1f} deg (operating point: "
          f"{linear.command:.2f} N m held at {args.initial_position} rad; equilibrium "
          f"residual {linear.equilibrium_residual:.1e}; spectral radius "
          f"{max(abs(np.linalg.eigvals(linear.A))):.6f})")
    nyquist = 0.5 / linear.period
    frequencies = np.logspace(-1, np.log10(0.98 * nyquist), 400)
    response = linear.frequency_response(frequencies)
    figure, (magnitude, phase) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    magnitude.semilogx(frequencies, 20 * np.log10(np.abs(response)), "k",
                       label="Linearize (hold torque, no sine)")
    phase.semilogx(frequencies, -np.degrees(np.unwrap(np.angle(response))), "k")
    for amplitude, style in zip(args.amplitudes, "os^v"):
        points = []
        for f in args.frequencies:
            settle = max(0.3, 3.0 / f)
            bench = TorqueBench(joint=args.joint, initial_position=args.initial_position,
                                      frequency_hz=f, amplitude_nm=amplitude, settle_s=settle)
            result = run_torque_bench(bench, BenchRun(duration_s=settle + max(0.7, 10.0 / f)))
            points.append((f, result.amplitude_ratio, result.phase_lag_deg))
            if f == 15.0:
                print(f"simulated bench, 15 Hz / {amplitude:g} N m: ratio "
                      f"{result.amplitude_ratio:.3f}, lag {result.phase_lag_deg:.1f} deg")
        f, ratio, simulated_lag = np.array(points).T
        label = f"simulated bench, {amplitude:g} N m"
        magnitude.semilogx(f, 20 * np.log10(ratio), style, mfc="none", label=label)
        phase.semilogx(f, simulated_lag, style, mfc="none")
    magnitude.axvline(15.0, color="0.7", lw=0.8)
    phase.axvline(15.0, color="0.7", lw=0.8)
    magnitude.set_ylabel("|delivered / commanded| [dB]")
    magnitude.set_title(f"{args.joint} torque loop: Linearize at 15 Hz gain {gain:.3f}, "
                        f"lag {lag:.1f} deg", fontsize=9)
    magnitude.legend(fontsize=8)
    phase.set_ylabel("phase lag [deg]")
    phase.set_xlabel("frequency [Hz]")
    for axis in (magnitude, phase):
        axis.grid(True, which="both", lw=0.3)
    figure.tight_layout()
    output = pathlib.Path(args.output).resolve()
    figure.savefig(output, dpi=120)
    print(f"plot written to {output}")


if __name__ == "__main__":
    main()
