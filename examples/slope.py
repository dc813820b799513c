"""The 0.25 rad slope with mu 0.4: optimal vs minimum-torque force distribution vs the hierarchy."""

import argparse
import json
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_hid.robot.model import SOLE_FRAMES  # noqa: E402
from drake_hid.sim import experiments  # noqa: E402
from drake_hid.sim.builder import build_diagram  # noqa: E402
from drake_hid.sim.metrics import ground_normal  # noqa: E402
from drake_hid.sim.scenario import load_scenario  # noqa: E402
from drake_hid.sim.simulation import run_scenario  # noqa: E402

SCENARIOS = ("slope_optimal", "slope_min_torque", "slope_hierarchical")


def slip_and_ratio(result, slope_rad):
    """Per-foot slip along the ground plane (100 Hz) and force ratio (1 kHz) time series."""
    built, logs = result.built, result.logs
    normal = ground_normal(slope_rad)
    plant = built.plant
    context = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(name, built.robot_instance) for name in SOLE_FRAMES]
    positions = []
    for x in logs["state"]:
        plant.SetPositionsAndVelocities(context, x)
        positions.append([f.CalcPoseInWorld(context).translation() for f in frames])
    d = np.array(positions) - positions[0]
    slip = np.linalg.norm(d - (d @ normal)[..., None] * normal, axis=2)
    forces = logs["foot_forces"].reshape(len(logs["foot_forces"]), -1, 3)
    fn = forces @ normal
    ft = np.linalg.norm(forces - fn[..., None] * normal, axis=2)
    # Ticks with a barely loaded foot (< 5 N) count as 0, as in the summary's max_force_ratio.
    ratio = np.where(fn >= 5.0, ft / np.maximum(fn, 1e-9), 0.0)
    return logs["state_time"], slip, logs["foot_force_time"], ratio


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--file", default=str(pathlib.Path(__file__).resolve().parents[1] /
                                              "diagrams" / "slope.yaml"))
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    parser.add_argument("--out", default="results",
                        help="directory for plots and JSON (docs/results holds the committed ones)")
    experiments.add_meshcat_arguments(parser)
    experiments.add_variant_argument(parser)
    args = parser.parse_args()
    meshcat = experiments.start_meshcat(args.no_meshcat, args.meshcat_host)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, (ax_slip, ax_ratio) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    rows = []
    print(f"{'scenario':<20} {'slip L [mm]':>11} {'slip R [mm]':>11} {'ratio L':>8} "
          f"{'ratio R':>8} {'mu':>5} {'fell':>6} {'tick med/max [ms]':>18}")
    for name in args.scenarios:
        scenario = load_scenario(args.file, name, experiments.with_variant("{}", args.variant))
        built = None if meshcat is None else build_diagram(scenario, meshcat=meshcat, record=True)
        result = run_scenario(scenario, meshcat=meshcat, built=built, live_view=True)
        s = result.summary
        slip_l, slip_r = s["foot_slip_m"]
        ratio_l, ratio_r = s["force_ratio_max"]
        mu = scenario.ground.friction_coefficient
        print(f"{name:<20} {1e3 * slip_l:11.2f} {1e3 * slip_r:11.2f} {ratio_l:8.3f} "
              f"{ratio_r:8.3f} {mu:5.2f} {str(s['fell']):>6} "
              f"{s['tick_ms_median']:8.3f}/{s['tick_ms_max']:.3f}", flush=True)
        rows.append({"scenario": name, "variant": args.variant, "fell": s["fell"], "fall_time_s": s["fall_time_s"],
                     "foot_slip_m": s["foot_slip_m"], "max_foot_slip_m": s["max_foot_slip_m"],
                     "force_ratio_max": s["force_ratio_max"],
                     "max_force_ratio": s["max_force_ratio"], "friction_coefficient": mu,
                     "failed_ticks": s["failed_ticks"], "com_error_max_m": s["com_error_max_m"],
                     "tick_ms_median": s["tick_ms_median"], "tick_ms_p99": s["tick_ms_p99"],
                     "tick_ms_max": s["tick_ms_max"]})
        t, slip, tf, ratio = slip_and_ratio(result, scenario.ground.slope_rad)
        line = ax_slip.plot(t, 1e3 * slip[:, 0], label=f"{name} left (uphill)")[0]
        ax_slip.plot(t, 1e3 * slip[:, 1], "--", color=line.get_color(),
                     label=f"{name} right (downhill)")
        ax_ratio.plot(tf, ratio.max(axis=1), color=line.get_color(), lw=0.8,
                      label=f"{name} (worse foot)")
    ax_slip.axhline(10.0, color="k", lw=0.8, ls=":", label="1 cm")
    ax_slip.set_ylabel("foot slip along the slope [mm]")
    ax_slip.set_yscale("symlog", linthresh=0.1)
    ax_slip.set_ylim(bottom=0.0)
    ax_slip.legend(fontsize=7)
    ax_ratio.axhline(0.4, color="k", lw=0.8, ls=":", label="mu = 0.4")
    ax_ratio.set_ylabel("tangential / normal force")
    ax_ratio.set_xlabel("time [s]")
    ax_ratio.set_ylim(0.0, 0.7)
    ax_ratio.legend(fontsize=7)
    fig.suptitle("0.25 rad slope, mu 0.4, CoM swayed 4 cm up and down the slope")
    fig.tight_layout()
    plot = out / f"{experiments.output_name('slope', args.variant)}.png"
    fig.savefig(plot, dpi=120)
    print(f"plot: {plot}")
    path = out / f"{experiments.output_name('slope', args.variant)}.json"
    path.write_text(json.dumps(rows, indent=2))
    print(f"results written to {path}")
    experiments.finish_meshcat(meshcat)


if __name__ == "__main__":
    main()
