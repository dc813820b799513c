"""Squatting: CoM tracking of a 0.25 Hz high-amplitude and a 0.3 Hz low-amplitude vertical sine."""

import argparse

from drake_hid.sim import experiments

KEYS = ("com_amplitude_ratio", "com_phase_lag_deg", "com_rms_error",
        "com_velocity_amplitude_ratio", "com_velocity_phase_lag_deg", "com_velocity_rms_error")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenarios", nargs="+", default=["squat_high", "squat_low"])
    parser.add_argument("--out", default="results",
                        help="directory for plots and JSON (docs/results holds the committed ones)")
    experiments.add_meshcat_arguments(parser)
    experiments.add_variant_argument(parser)
    args = parser.parse_args()
    meshcat = experiments.start_meshcat(args.no_meshcat, args.meshcat_host)
    rows = []
    for name in args.scenarios:
        result = experiments.run(name, meshcat=meshcat, variant=args.variant)
        s = result.summary
        row = {"scenario": name, "variant": args.variant, "fell": s["fell"],
               **{k: s.get(k) for k in KEYS},
               "levels": s["levels"], "timing": experiments.timing_row(name, s)}
        rows.append(row)
        print(f"{name}: fell={s['fell']} amplitude ratio {s['com_amplitude_ratio']:.3f}, phase lag "
              f"{s['com_phase_lag_deg']:.2f} deg, RMS {1e3 * s['com_rms_error']:.2f} mm; velocity "
              f"ratio {s['com_velocity_amplitude_ratio']:.3f}, lag "
              f"{s['com_velocity_phase_lag_deg']:.2f} deg, RMS "
              f"{1e3 * s['com_velocity_rms_error']:.2f} mm/s; tick median "
              f"{s['tick_ms_median']:.3f} ms, p99 {s['tick_ms_p99']:.3f} ms, max "
              f"{s['tick_ms_max']:.3f} ms (seed max 0.9 ms)", flush=True)
        print(experiments.levels_text(s["levels"]))
        prefix = experiments.output_name(name, args.variant)
        for path in experiments.plot_run(result, args.out, prefix):
            print(f"plot: {path}")
    path = f"{args.out}/{experiments.output_name('squat', args.variant)}.json"
    experiments.write_json(path, rows)
    print(f"results written to {path}")
    experiments.finish_meshcat(meshcat)


if __name__ == "__main__":
    main()
