"""Full stack on the 25-DoF model (legs, torso, arms): balance with CoM motion, solve times per level."""

import argparse

from drake_hid import experiments


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    parser.add_argument("--out", default="docs/results", help="directory for plots and JSON")
    parser.add_argument("--no-meshcat", action="store_true", help="run without Meshcat")
    args = parser.parse_args()
    meshcat = None
    if not args.no_meshcat:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    name = "full_stack_25dof"
    text = "{}" if args.duration is None else "{duration_s: %g}" % args.duration
    result = experiments.run(name, text, meshcat=meshcat)
    s = result.summary
    print(f"{name}: fell={s['fell']} CoM error max {1e3 * s['com_error_max_m']:.2f} mm; tick "
          f"median {s['tick_ms_median']:.3f} ms, p99 {s['tick_ms_p99']:.3f} ms, max "
          f"{s['tick_ms_max']:.3f} ms (seed max 3 ms with the substitution)")
    print(experiments.levels_text(s["levels"]))
    for path in experiments.plot_run(result, args.out, name):
        print(f"plot: {path}")
    experiments.write_json(f"{args.out}/full_stack.json",
                           {"levels": s["levels"], "timing": experiments.timing_row(name, s),
                            "fell": s["fell"], "com_error_max_m": s["com_error_max_m"]})
    print(f"results written to {args.out}/full_stack.json")


if __name__ == "__main__":
    main()
