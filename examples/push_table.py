"""Push recovery table: 7 push points x 4 strengths up to 9.5 Ns (peak 288 N), PD vs LQR momentum gains.

The runs are the sweep diagrams/sweeps/push_table.yaml, run on a Dask LocalCluster (as
`drake-hid sweep` does), with --serial in this process, or taken with --results from a
`drake-hid sweep` already run.
"""

import argparse
import math
import pathlib

from drake_hid import sweep
from drake_hid.sim import experiments

REPO = pathlib.Path(__file__).resolve().parent.parent

SWEEP = experiments.DIAGRAMS_DIR / "sweeps" / "push_table.yaml"

# Seven push points: four on the torso above the hip (front, right, back, left), a higher one
# on the back of the torso (chest height, more angular momentum), the front of the pelvis and a
# diagonal one on the torso. (body, point in the body frame [m], unit push direction in World).
POINTS = {
    "torso front": ("torso", [0.12, 0.0, 0.1], [-1.0, 0.0, 0.0]),
    "torso right": ("torso", [0.0, -0.17, 0.1], [0.0, 1.0, 0.0]),
    "torso back": ("torso", [-0.12, 0.0, 0.1], [1.0, 0.0, 0.0]),
    "torso left": ("torso", [0.0, 0.17, 0.1], [0.0, -1.0, 0.0]),
    "torso back, high": ("torso", [-0.12, 0.0, 0.3], [1.0, 0.0, 0.0]),
    "pelvis front": ("pelvis", [0.11, 0.0, 0.06], [-1.0, 0.0, 0.0]),
    "torso front-left": ("torso", [0.085, 0.12, 0.1], [-math.sqrt(0.5), -math.sqrt(0.5), 0.0]),
}
# Strengths rising to the journal's 9.5 Ns with a peak of about 290 N: a 33 ms constant force.
IMPULSES_NS = (2.5, 5.0, 7.5, 9.5)
DURATION_S = 0.033


def push_text(point, impulse_ns):
    body, p, direction = POINTS[point]
    force = [impulse_ns / DURATION_S * u for u in direction]
    return ("{pushes: [{body: %s, start_s: 1.0, duration_s: %g, force_W: [%.4f, %.4f, %.4f], "
            "p_BoBq_B: [%g, %g, %g]}]}" % (body, DURATION_S, *force, *p))


def markdown(rows, title):
    lines = [f"### {title}", "",
             "| push point | impulse [Ns] | peak [N] | fall | CoM excursion [mm] | "
             "recovery to 1 cm [s] | capture margin [mm] | with L returned [mm] |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['point']} | {r['impulse_ns']:.1f} | {r['peak_n']:.0f} | "
                         f"the run raised: {r['error'][:200]} | | | | |")
            continue
        recovery = "never" if r["recovery_time_s"] is None else f"{r['recovery_time_s']:.2f}"
        lines.append(f"| {r['point']} | {r['impulse_ns']:.1f} | {r['peak_n']:.0f} | "
                     f"{'**fall**' if r['fell'] else 'no fall'} | "
                     f"{1e3 * r['com_excursion_m']:.1f} | {recovery} | "
                     f"{1e3 * r['capture_margin_m']:.1f} | "
                     f"{1e3 * r['capture_margin_with_angular_m']:.1f} |")
    falls = sum(r.get("fell", False) for r in rows)
    errors = sum("error" in r for r in rows)
    lines += ["", f"{falls} falls in {len(rows)} pushes"
              + (f" ({errors} runs raised)." if errors else "."), ""]
    return "\n".join(lines)


def with_cop_shrink(data, shrink):
    """Sweep file data with every `!CenterOfPressure` task's shrink set to `shrink`."""
    if isinstance(data, dict):
        if data.get("_tag") == "!CenterOfPressure":
            data["shrink"] = shrink
        for value in data.values():
            with_cop_shrink(value, shrink)
    elif isinstance(data, list):
        for value in data:
            with_cop_shrink(value, shrink)
    return data


def shown_path(path):
    """`path` relative to the repository when it is in it."""
    path = pathlib.Path(path).resolve()
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) \
        else str(path)


def table_row(record):
    """A row of the table from a sweep run's record (its labels and summary)."""
    labels = record["columns"]
    impulse = labels["impulse_ns"]
    row = {"point": labels["point"], "impulse_ns": impulse, "peak_n": impulse / DURATION_S}
    if record["error"]:
        return {**row, "error": record["error"]}
    s = record["summary"]
    push = s["pushes"][0]
    return {**row, "fell": s["fell"], "com_excursion_m": push["com_excursion_m"],
            "recovery_time_s": push["recovery_time_s"],
            "capture_margin_m": push["capture_margin_m"],
            "capture_margin_with_angular_m": push["capture_margin_with_angular_m"],
            "tick_ms_median": s["tick_ms_median"], "tick_ms_max": s["tick_ms_max"],
            "capture_planner": s.get("capture_planner")}


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--feedback", nargs="+", default=["pd", "lqr"], choices=["pd", "lqr"])
    parser.add_argument("--points", nargs="+", default=list(POINTS), choices=list(POINTS))
    parser.add_argument("--impulses", type=float, nargs="+", default=list(IMPULSES_NS))
    parser.add_argument("--table", default="results/push_table.md",
                        help="markdown table written here (docs/results/push_table.md is the "
                             "committed one)")
    parser.add_argument("--out", default="results", help="directory for the JSON")
    parser.add_argument("--results", default=None, metavar="DIR",
                        help="write the table from the results of `drake-hid sweep "
                             "diagrams/sweeps/push_table.yaml --out DIR` instead of running")
    parser.add_argument("--serial", action="store_true",
                        help="run in this process, one run after another (default: on a Dask "
                             "LocalCluster, one worker per core, as drake-hid sweep does)")
    parser.add_argument("--sweep-out", default=None, metavar="DIR",
                        help="where the runs' results go (default results/push_table_runs); "
                             "runs already there are not run again")
    parser.add_argument("--workers", type=int, default=None,
                        help="the LocalCluster's worker processes (default: one per core)")
    parser.add_argument("--sweep", default=str(SWEEP), help="the sweep file (default %(default)s)")
    experiments.add_meshcat_arguments(
        parser, "run without Meshcat (Meshcat draws the runs only with --serial)")
    experiments.add_variant_argument(parser)
    experiments.add_stance_argument(parser)
    parser.add_argument("--cop-shrink", type=float, default=None,
                        help="replace the CoP rectangles' shrink factor (scenario: 0.8 of the "
                             "lengths), for a sensitivity table; write it elsewhere with --table")
    parser.add_argument("--override", default=None, metavar="YAML",
                        help="scenario keys over every run's (a YAML flow mapping, e.g. "
                             "'{estimator: {joint_velocities: stance}}'); its JSON is then "
                             "<name>_override.json unless --name says otherwise")
    parser.add_argument("--name", default=None,
                        help="file-name stem of the JSON (default from --cop-shrink, --variant, "
                             "--stance and --override)")
    args = parser.parse_args()
    override = None
    if args.override is not None:
        override = args.override.strip()
        if not (override.startswith("{") and override.endswith("}")):
            parser.error(f"--override must be a YAML flow mapping {{...}}, got {args.override!r}")
        if args.results:
            parser.error("--override changes the runs: it takes no --results")
    if args.cop_shrink is not None and not 0.0 < args.cop_shrink <= 1.0:
        parser.error(f"--cop-shrink must be in (0, 1], got {args.cop_shrink}")
    name = "push_table" if args.cop_shrink is None else f"push_table_shrink_{args.cop_shrink:g}"
    name = experiments.output_name(name, args.variant)
    if args.stance != "leaning":
        name += f"_{args.stance}"
    if override is not None:
        name += "_override"
    name = args.name or name
    meshcat = None

    def wanted(labels):
        return (labels["feedback"] in args.feedback and labels["point"] in args.points
                and labels["impulse_ns"] in args.impulses)

    if args.results:
        records = [r for r in sweep.read_records(args.results) if wanted(r["columns"])]
        # the table's name and text say which loop and stance the runs were on: theirs
        for option, found, given in (
                ("--variant", {experiments.variant_of(r["scenario_text"]) for r in records},
                 args.variant),
                ("--stance", {experiments.stance_of(r["scenario_text"]) for r in records},
                 args.stance)):
            if found and found != {given}:
                theirs = " and ".join(sorted(found))
                parser.error(f"the runs in {args.results} are {option} {theirs}, not {option} "
                             f"{given}: pass {option} {theirs} (a table is of one loop and one "
                             f"stance)")
    else:
        data = sweep.spec.read_sweep_data(args.sweep)
        if args.cop_shrink is not None:
            with_cop_shrink(data, args.cop_shrink)
        if args.variant != "ideal":
            # the variant's keys beneath the sweep's base overrides and each run's
            data["scenario"]["scenario_text"] = experiments.with_variant(
                data["scenario"].get("scenario_text", "{}"), args.variant)
        data["scenario"]["scenario_text"] = experiments.with_stance(
            data["scenario"].get("scenario_text", "{}"), args.stance)
        if override is not None:
            data["scenario"]["scenario_text"] = experiments.with_keys(
                data["scenario"]["scenario_text"], override[1:-1].strip())
        runs = sweep.sweep_from_data(data, source=args.sweep,
                                     directory=pathlib.Path(args.sweep).parent)
        runs = runs.select(lambda run: wanted(run.columns))
        meshcat = (experiments.start_meshcat(args.no_meshcat, args.meshcat_host)
                   if args.serial else None)
        outcome = sweep.run_sweep(runs, args.sweep_out or f"results/{name}_runs",
                                  serial=args.serial, workers=args.workers, meshcat=meshcat)
        records = [r for r in outcome.records if wanted(r["columns"])]
        print(f"push table: {outcome.ran} runs in {outcome.wall_time_s:.1f} s wall time "
              f"({'serially, in this process' if args.serial else 'on a Dask LocalCluster'})")
    results = {}
    for record in records:
        feedback = record["columns"]["feedback"]
        row = table_row(record)
        results.setdefault(feedback, []).append(row)
        if "error" in row:
            print(f"{feedback} {row['point']:18s} {row['impulse_ns']:4.1f} Ns: the run raised "
                  f"{row['error']}", flush=True)
        else:
            print(f"{feedback} {row['point']:18s} {row['impulse_ns']:4.1f} Ns: fell={row['fell']} "
                  f"excursion {1e3 * row['com_excursion_m']:6.1f} mm recovery "
                  f"{row['recovery_time_s']}", flush=True)
    results = {feedback: results[feedback] for feedback in ("pd", "lqr") if feedback in results}
    text = ["# Push recovery table", "",
            "Momentum-based balance in double support (`diagrams/experiments.yaml`, scenarios "
            "`push_recovery` and `push_recovery_lqr`); one push per run at t = 1 s, a constant "
            f"force for {1e3 * DURATION_S:.0f} ms; CoM excursion is the largest distance of the "
            "CoM from its reference after the push starts; recovery is the time after the push "
            "until the CoM stays within 1 cm of it. Written by "
            + (f"`drake-hid sweep {shown_path(args.sweep)} --out {args.results}` and "
               if args.results else "")
            + f"`python examples/push_table.py --no-meshcat --feedback {' '.join(args.feedback)}"
            + (f" --results {args.results}" if args.results else "")
            + (" --serial" if args.serial and not args.results else "")
            + (f" --cop-shrink {args.cop_shrink:g}" if args.cop_shrink is not None else "")
            + (f" --variant {args.variant}" if args.variant != "ideal" else "")
            + (f" --stance {args.stance}" if args.stance != "leaning" else "")
            + (f" --override '{override}'" if override is not None else "")
            + (f" --name {args.name}" if args.name else "")
            + f" --table {args.table} --out {args.out}`"
            + ("" if args.points == list(POINTS) and args.impulses == list(IMPULSES_NS)
               else " (a subset of the points or strengths)")
            + f", the runs of `{shown_path(args.sweep)}`."
            + (f" The CoP rectangles are shrunk by {args.cop_shrink:g} of their lengths instead "
               "of the scenario's 0.8." if args.cop_shrink is not None else "")
            + (f" Loop: `{experiments.VARIANTS[args.variant]}` (`--variant {args.variant}`)."
               if args.variant != "ideal" else "")
            + (f" Every run also has `{override}` (`--override`)." if override is not None else "")
            + (f" Stance: {args.stance}, `robot: {{stance_method: "
               f"{experiments.STANCES[args.stance]}}}` (`--stance {args.stance}`)."
               if args.stance != "leaning" else ""),
            "",
            "Capture margins, at the push's end (`drake_hid/sim/metrics.py`, `capture_margins`): "
            "the signed distance of the capture point c + v / omega (omega = sqrt(g / z)) from "
            "the edges of the support polygon (the convex hull of the feet's shrunk CoP "
            "rectangles); negative means the linear inverted pendulum cannot stop the CoM with "
            "the CoP alone. The second margin also brings the angular momentum L the push gave "
            "back to zero at once, which moves the capture point by omega L / (m g): a push that "
            "ends with a negative second margin can only be survived by keeping L for a while, "
            "i.e. by swinging the pelvis and torso about the hips (the hip strategy) within the "
            "hips' range.",
            "",
            "Both scenarios run the capture planner (`capture_planner`, `drake_hid/control/capture.py`): "
            "every 20 ms it replans a 1.2 s motion of a planar sagittal model of the robot from "
            "the measured state, one QP per replan, within the controller's CoP, friction, "
            "torque and acceleration-barrier limits, and passes its CoM x, z to the momentum "
            "task, whose angular rows weigh 0.1. Without it the torso-front and torso-back-high "
            "9.5 Ns pushes fall (the tick-by-tick hierarchy holds the CoM's height; the planned "
            "motion crouches and catches the push at the heels, docs/studies/push_capture). "
            "The planner's solve times per push are in the JSON beside this table.",
            "",
            "The CoP and friction rows are written in the ground's frame (`frame: ground`, "
            "`drake_hid/geometry/surface.py`): in the soles' measured frames, which tilt by about "
            "5e-4 rad on the contact's compliance, internal forces bought CoP margin once the CoP "
            "saturated and 13 of the 28 pushes fell. The force regulariser weighs 1e-2: at 1e-3 "
            "the motion level traded a 1e-3 N gain in its momentum rows for +-172 N opposite "
            "fore-aft forces and 16 N m yaw moments per foot (tests/test_robustness.py).", ""]
    titles = {"pd": "Momentum PD (the robot's gains P = (20, 20, 40), D = (8, 8, 12, 8, 8, 8))",
              "lqr": "Momentum with LQR gains (tasks/momentum.py, Bryson costs)"}
    for feedback, rows in results.items():
        text.append(markdown(rows, titles[feedback]))
    if len(results) == 2:
        text += ["### PD vs LQR", "", "| push point | impulse [Ns] | PD excursion [mm] | "
                 "LQR excursion [mm] | PD recovery [s] | LQR recovery [s] |",
                 "|---|---|---|---|---|---|"]
        for a, b in zip(results["pd"], results["lqr"]):
            def excursion(r):
                return "-" if "error" in r else f"{1e3 * r['com_excursion_m']:.1f}"

            def rec(r):
                if "error" in r:
                    return "error"
                return "fall" if r["fell"] else (
                    "never" if r["recovery_time_s"] is None else f"{r['recovery_time_s']:.2f}")
            text.append(f"| {a['point']} | {a['impulse_ns']:.1f} | "
                        f"{excursion(a)} | {excursion(b)} | "
                        f"{rec(a)} | {rec(b)} |")
        text.append("")
    table = pathlib.Path(args.table)
    table.parent.mkdir(parents=True, exist_ok=True)
    table.write_text("\n".join(text))
    experiments.write_json(f"{args.out}/{name}.json", results)
    print(f"table written to {args.table}")
    experiments.finish_meshcat(meshcat)


if __name__ == "__main__":
    main()
