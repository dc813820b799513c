"""Full stack on the 25-DoF model (legs, torso, arms): balance with CoM motion, solve times per level.

Runs the stack with the torque substitution (`full_stack_25dof`, y = [qdd; lambda], seed max
3 ms) and without it (`full_stack_25dof_unsubstituted`, y = [qdd; tau; lambda] with an EoM level,
seed max 5 ms), one after the other, and prints their tick and per-level times side by side with
the ratio unsubstituted / substituted. Then the stack with both hands reaching in a level of
their own under the CoM (`full_stack_25dof_reach`) and its hand-tracking errors. `--variant`
runs them in another loop (hydraulic actuators on every joint, torso and arms included, and/or
the state estimator).

    python examples/full_stack.py --no-meshcat [--duration 8] [--only substituted|unsubstituted|reach]
        [--variant ideal|hydraulic|estimator|hydraulic+estimator]
"""

import argparse

from drake_hid.sim import experiments

# Each run's scenario and the paper's table whose solve-time maximum it is set beside (the reach
# run beside the substituted stack's: the paper has no reaching table).
VARIANTS = {"substituted": ("full_stack_25dof", "full_stack_25dof"),
            "unsubstituted": ("full_stack_25dof_unsubstituted", "full_stack_25dof_unsubstituted"),
            "reach": ("full_stack_25dof_reach", "full_stack_25dof")}


def _ratio(a, b):
    return f"{b / a:5.2f}" if a and b is not None else "    -"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    parser.add_argument("--out", default="results",
                        help="directory for plots and JSON (docs/results holds the committed ones)")
    experiments.add_meshcat_arguments(parser)
    parser.add_argument("--only", choices=sorted(VARIANTS), default=None,
                        help="run one variant only")
    experiments.add_variant_argument(parser)
    args = parser.parse_args()
    meshcat = experiments.start_meshcat(args.no_meshcat, args.meshcat_host)
    text = "{}" if args.duration is None else "{duration_s: %g}" % args.duration
    summaries, report = {}, {}
    for variant in ([args.only] if args.only else list(VARIANTS)):
        name, table = VARIANTS[variant]
        seed_max = experiments.SOLVE_TIME_MAXIMA_MS[table]
        result = experiments.run(name, text, meshcat=meshcat, variant=args.variant)
        s = result.summary
        summaries[variant] = s
        print(f"{name}: fell={s['fell']} failed ticks {s['failed_ticks']} CoM error max "
              f"{1e3 * s['com_error_max_m']:.2f} mm; tick median {s['tick_ms_median']:.3f} ms, "
              f"p99 {s['tick_ms_p99']:.3f} ms, max {s['tick_ms_max']:.3f} ms "
              f"(seed max {seed_max:g} ms)")
        print(experiments.levels_text(s["levels"]))
        if "hand_error_max_m" in s:
            rms, top = s["hand_error_rms_m"], s["hand_error_max_m"]
            print(f"hands (left, right): error RMS {1e3 * rms[0]:.2f} / {1e3 * rms[1]:.2f} mm, "
                  f"max {1e3 * top[0]:.2f} / {1e3 * top[1]:.2f} mm")
            for row in s["hand_error_at_keyframes_m"]:
                print(f"  at keyframe {row['time_s']:4.1f} s: "
                      f"{1e3 * row['error_m'][0]:.3f} / {1e3 * row['error_m'][1]:.3f} mm")
        for path in experiments.plot_run(result, args.out,
                                         experiments.output_name(name, args.variant)):
            print(f"plot: {path}")
        timing = experiments.timing_row(name, s)
        timing["seed_max_ms"] = seed_max
        report[variant] = {"levels": s["levels"], "timing": timing, "fell": s["fell"],
                           "failed_ticks": s["failed_ticks"],
                           "com_error_max_m": s["com_error_max_m"]}
        for key in ("hand_error_rms_m", "hand_error_max_m", "hand_error_at_keyframes_m"):
            if key in s:
                report[variant][key] = s[key]
    if "substituted" in summaries and "unsubstituted" in summaries:
        a, b = summaries["substituted"], summaries["unsubstituted"]
        print("\nper tick [ms]            substituted  unsubstituted  ratio")
        for key in ("tick_ms_median", "tick_ms_p99", "tick_ms_max"):
            print(f"  {key:<22} {a[key]:11.3f}  {b[key]:13.3f}  {_ratio(a[key], b[key])}")
        for part in ("cascade",):
            x, y = a["tick_split_ms_median"][part], b["tick_split_ms_median"][part]
            print(f"  {part + ' median':<22} {x:11.3f}  {y:13.3f}  {_ratio(x, y)}")
        print("per level, solve median / max [ms]")
        levels_a = {level["name"]: level for level in a["levels"]}
        for level in b["levels"]:
            other = levels_a.get(level["name"])
            med_a = other["solve_ms_median"] if other else None
            max_a = other["solve_ms_max"] if other else None
            left = f"{med_a:.3f} / {max_a:.3f}" if other else "(not formulated)"
            print(f"  {level['name']:<12} {left:>18}  {level['solve_ms_median']:.3f} / "
                  f"{level['solve_ms_max']:.3f}  median ratio "
                  f"{_ratio(med_a, level['solve_ms_median'])}")
    # One variant alone goes to its own file, so that it does not replace the comparison's.
    stem = experiments.output_name("full_stack" + ("_" + args.only if args.only else ""),
                                   args.variant)
    path = f"{args.out}/{stem}.json"
    experiments.write_json(path, report)
    print(f"results written to {path}")
    experiments.finish_meshcat(meshcat)


if __name__ == "__main__":
    main()
