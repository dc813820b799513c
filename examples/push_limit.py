"""Up to the physical limit: each push point of the push table at 10.5 Ns, and where it falls, the
largest impulse it survives (bisection to --resolution Ns).

The project's optimal-control study (docs/studies/push_capture) finds 10.5 Ns capturable within
every limit at the torso-front point, so 10.5 Ns is the row issue 17 asks for. Each run is
`push_recovery` (diagrams/experiments.yaml, the PD momentum gains and the capture planner) with
one 33 ms push at t = 1 s, as in examples/push_table.py, on the loop `--variant` names:

    python examples/push_limit.py [--variant seed] [--points ...] --out docs/results

Writes `push_limit[_seed].json` and prints the table (markdown).
"""

import argparse
import pathlib
import sys

from drake_hid.sim import experiments

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from push_table import POINTS, push_text  # noqa: E402


def run_push(point, impulse_ns, variant, extra=""):
    """(fell, CoM excursion [m] or None, recovery time [s] or None) of one push."""
    text = push_text(point, impulse_ns)
    if extra:
        text = text[:-1] + ", " + extra + "}"
    summary = experiments.run("push_recovery", text, variant=variant).summary
    push = (summary.get("pushes") or [{}])[0]
    return summary["fell"], push.get("com_excursion_m"), push.get("recovery_time_s")


def limit(point, variant, top, known_survived, resolution, log):
    """The largest impulse in (0, top] survived, to `resolution`, and the runs made."""
    runs = []

    def survives(impulse):
        fell, excursion, recovery = run_push(point, impulse, variant)
        runs.append({"impulse_ns": impulse, "fell": fell, "com_excursion_m": excursion,
                     "recovery_time_s": recovery})
        log(f"  {point:18s} {impulse:5.2f} Ns: {'fell' if fell else 'stood'}"
            + ("" if excursion is None else f", excursion {1e3 * excursion:.1f} mm"))
        return not fell

    if survives(top):
        return top, runs
    high, low = top, known_survived
    while low > 0 and not survives(low):
        high, low = low, max(0.0, low - 1.0)
    while high - low > resolution + 1e-9:
        middle = round(0.5 * (low + high), 3)
        if survives(middle):
            low = middle
        else:
            high = middle
    return low, runs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", nargs="+", default=list(POINTS), choices=list(POINTS))
    parser.add_argument("--impulse", type=float, default=10.5, help="the row's impulse [N s]")
    parser.add_argument("--survived", type=float, default=9.5,
                        help="an impulse the points are known to survive, where the bisection "
                             "starts (the push table's largest) [N s]")
    parser.add_argument("--resolution", type=float, default=0.125, help="[N s]")
    parser.add_argument("--out", default="results", help="directory for the JSON")
    experiments.add_variant_argument(parser)
    args = parser.parse_args()
    rows = []
    for point in args.points:
        largest, runs = limit(point, args.variant, args.impulse, args.survived,
                              args.resolution, lambda line: print(line, flush=True))
        rows.append({"point": point, "impulse_ns": args.impulse, "variant": args.variant,
                     "fell": runs[0]["fell"], "com_excursion_m": runs[0]["com_excursion_m"],
                     "recovery_time_s": runs[0]["recovery_time_s"],
                     "largest_survived_ns": largest, "resolution_ns": args.resolution,
                     "runs": runs})
    print(f"\n| push point | {args.impulse:g} Ns | CoM excursion [mm] | recovery [s] | "
          f"largest survived [Ns] |\n|---|---|---|---|---|")
    for r in rows:
        excursion = "-" if r["com_excursion_m"] is None else f"{1e3 * r['com_excursion_m']:.1f}"
        recovery = ("-" if r["fell"] or r["recovery_time_s"] is None
                    else f"{r['recovery_time_s']:.2f}")
        largest = (f">= {r['largest_survived_ns']:g}" if not r["fell"]
                   else f"{r['largest_survived_ns']:g} (+{r['resolution_ns']:g})")
        print(f"| {r['point']} | {'**fall**' if r['fell'] else 'no fall'} | {excursion} | "
              f"{recovery} | {largest} |")
    path = f"{args.out}/{experiments.output_name('push_limit', args.variant)}.json"
    experiments.write_json(path, rows)
    print(f"results written to {path}")


if __name__ == "__main__":
    main()
