"""Single-support balance with contact switches and hip pushes from the front of 4.5, 5.0, 5.8 Ns."""

import argparse
import json

from drake_hid.sim import experiments


def push_text(impulse_ns, duration_s=0.1):
    force = impulse_ns / duration_s
    return ("{pushes: [{body: pelvis, start_s: 8.5, duration_s: %g, force_W: [%g, 0.0, 0.0], "
            "p_BoBq_B: [0.1, 0.0, 0.0]}]}" % (duration_s, -force))


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--impulses", type=float, nargs="+", default=[4.5, 5.0, 5.8],
                        help="push impulses at the front of the hip [N s]")
    parser.add_argument("--out", default="results",
                        help="directory for plots and JSON (docs/results holds the committed ones)")
    experiments.add_meshcat_arguments(parser)
    experiments.add_variant_argument(parser)
    args = parser.parse_args()
    meshcat = experiments.start_meshcat(args.no_meshcat, args.meshcat_host)
    rows = []
    for impulse in args.impulses:
        result = experiments.run("single_support", push_text(impulse), meshcat=meshcat,
                                 variant=args.variant)
        s = result.summary
        # No push entry when the robot fell before the push (summary "pushes_not_applied").
        push = (s.get("pushes") or [{}])[0]
        row = {"impulse_ns": impulse, "variant": args.variant, "fell": s["fell"],
               "fall_reason": s["fall_reason"],
               "com_excursion_m": push.get("com_excursion_m"),
               "recovery_time_s": push.get("recovery_time_s"),
               "max_torque_jump_nm": s.get("max_torque_jump_nm"),
               "torque_jumps": s.get("torque_jumps"),
               "max_torque_step_elsewhere_nm": s.get("max_torque_step_elsewhere_nm"),
               "max_delivered_torque_jump_nm": s.get("delivered_max_torque_jump_nm"),
               "delivered_torque_jumps": s.get("delivered_torque_jumps"),
               "cop_violation_max_m": s["cop_violation_max_m"],
               "levels_double_support": s["levels"],
               "levels_single_support": s.get("levels_single_support"),
               "timing": experiments.timing_row("single_support", s)}
        rows.append(row)
        print(f"push {impulse:.1f} Ns: fell={s['fell']} excursion "
              f"{1e3 * push.get('com_excursion_m', float('nan')):.1f} mm, max torque jump across switches "
              f"{s.get('max_torque_jump_nm', float('nan')):.3f} N m (largest step elsewhere "
              f"{s.get('max_torque_step_elsewhere_nm', float('nan')):.3f} N m; delivered "
              f"{s.get('delivered_max_torque_jump_nm', float('nan')):.3f} N m), tick median "
              f"{s['tick_ms_median']:.3f} ms max {s['tick_ms_max']:.3f} ms", flush=True)
        if impulse == max(args.impulses):
            for path in experiments.plot_run(
                    result, args.out,
                    experiments.output_name(f"single_support_{impulse:g}ns", args.variant)):
                print(f"plot: {path}")
    print(experiments.levels_text(rows[-1]["levels_double_support"]))
    print("single support:", json.dumps(rows[-1]["levels_single_support"]))
    path = f"{args.out}/{experiments.output_name('single_support', args.variant)}.json"
    experiments.write_json(path, rows)
    print(f"results written to {path}")
    experiments.finish_meshcat(meshcat)


if __name__ == "__main__":
    main()
