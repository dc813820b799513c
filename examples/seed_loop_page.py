"""The seed's robot loop beside the ideal loop: one results page from the experiment examples' JSON.

Each experiment example writes its results as JSON, on the ideal loop (ideal actuators on the
true state) by default and on the seed's robot loop with `--variant seed` (`loop: seed`:
hydraulic force loops, sensors, the state estimator, the one-tick delay). This page puts the two
side by side, each figure against issue 17's criterion for the seed's loop:

    python examples/squat.py --no-meshcat --variant seed --out docs/results
    python examples/single_support.py --no-meshcat --variant seed --out docs/results
    python examples/full_stack.py --no-meshcat --variant seed --out docs/results
    python examples/slope.py --no-meshcat [--variant seed] --out docs/results
    python examples/push_table.py --no-meshcat [--variant seed] --out docs/results ...
    python examples/seed_loop_page.py --results docs/results --page docs/results/seed_loop.md

A result file that is missing is reported as such on the page (its command beside it).
"""

import argparse
import json
import pathlib

# Issue 17's criteria on the seed's loop (item 3).
SQUAT_RATIO = (0.9, 1.1)
SQUAT_LAG_DEG = 20.0
SQUAT_RMS_M = 1e-3
SWITCH_JUMP_NM = 0.47
STACK_COM_M = 1e-3
SLIP_M = 0.01

COMMANDS = {
    "squat": "python examples/squat.py --no-meshcat{variant} --out {out}",
    "single_support": "python examples/single_support.py --no-meshcat{variant} --out {out}",
    "full_stack": "python examples/full_stack.py --no-meshcat{variant} --out {out}",
    "slope": "python examples/slope.py --no-meshcat{variant} --out {out}",
    "push_table": "python examples/push_table.py --no-meshcat{variant} --out {out}",
}
LOOPS = {"ideal": "", "seed": "_seed"}


def load(results: pathlib.Path, stem: str, loop: str):
    path = results / f"{stem}{LOOPS[loop]}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def command(stem: str, loop: str, out: str) -> str:
    variant = " --variant seed" if loop == "seed" else ""
    return COMMANDS[stem].format(variant=variant, out=out)


def verdict(ok: bool) -> str:
    return "met" if ok else "**not met**"


def mm(value) -> str:
    return "-" if value is None else f"{1e3 * value:.2f}"


def squat_rows(data):
    rows = []
    for row in data:
        if row["fell"]:
            rows.append((row["scenario"], "**fell**", False))
            continue
        ratio, lag, rms = (row["com_amplitude_ratio"], row["com_phase_lag_deg"],
                           row["com_rms_error"])
        ok = SQUAT_RATIO[0] <= ratio <= SQUAT_RATIO[1] and lag < SQUAT_LAG_DEG and \
            rms <= SQUAT_RMS_M
        rows.append((row["scenario"], f"ratio {ratio:.3f}, lag {lag:.2f} deg, RMS {mm(rms)} mm",
                     ok))
    return rows


def single_support_rows(data):
    rows = []
    for row in data:
        name = f"single_support {row['impulse_ns']:g} Ns"
        if row["fell"]:
            rows.append((name, f"**fell** ({row['fall_reason']})", False))
            continue
        jumps = [j["max_torque_jump_nm"] for j in row.get("torque_jumps") or []]
        delivered = [j["max_torque_jump_nm"] for j in row.get("delivered_torque_jumps") or []]
        ok = bool(jumps) and max(jumps) <= SWITCH_JUMP_NM
        text = (f"excursion {mm(row['com_excursion_m'])} mm; commanded jump per switch "
                f"{' / '.join(f'{j:.3f}' for j in jumps)} N m")
        if delivered:
            text += f" (delivered {' / '.join(f'{j:.3f}' for j in delivered)})"
        rows.append((name, text, ok))
    return rows


def full_stack_rows(data):
    rows = []
    for variant, row in data.items():
        name = {"substituted": "full_stack_25dof", "unsubstituted": "full_stack_25dof_unsubstituted",
                "reach": "full_stack_25dof_reach"}.get(variant, variant)
        if row["fell"]:
            rows.append((name, "**fell**", False))
            continue
        text = f"CoM error max {mm(row['com_error_max_m'])} mm"
        if "hand_error_rms_m" in row:
            text += f", hands RMS {' / '.join(mm(v) for v in row['hand_error_rms_m'])} mm"
        rows.append((name, text, row["com_error_max_m"] <= STACK_COM_M
                     and row["failed_ticks"] == 0))
    return rows


def slope_rows(data):
    rows = []
    for row in data:
        slip = row["max_foot_slip_m"]
        text = ("**fell**" if row["fell"] else
                f"slip {mm(slip)} mm, force ratio {row['max_force_ratio']:.3f} (mu "
                f"{row['friction_coefficient']:g})")
        # The criterion is the paper's slope experiment, the optimal force distribution.
        ok = (not row["fell"] and slip < SLIP_M) if row["scenario"] == "slope_optimal" else None
        rows.append((row["scenario"], text, ok))
    return rows


def push_rows(data):
    rows = []
    for feedback, pushes in data.items():
        done = [p for p in pushes if "error" not in p]
        falls = [p for p in done if p["fell"]]
        worst = max(done, key=lambda p: p["com_excursion_m"], default=None)
        recoveries = [p["recovery_time_s"] for p in done if not p["fell"]
                      and p["recovery_time_s"] is not None]
        unrecovered = [p for p in done if not p["fell"] and p["recovery_time_s"] is None]
        text = f"{len(falls)} {'fall' if len(falls) == 1 else 'falls'} in {len(pushes)}"
        if len(done) < len(pushes):
            text += f" ({len(pushes) - len(done)} runs raised)"
        if falls:
            text += ": " + ", ".join(f"{p['point']} {p['impulse_ns']:g} Ns" for p in falls)
        if worst is not None:
            text += (f"; largest excursion {mm(worst['com_excursion_m'])} mm ({worst['point']} "
                     f"{worst['impulse_ns']:g} Ns)")
        if recoveries:
            text += f"; slowest recovery {max(recoveries):.2f} s"
        if unrecovered:
            text += ("; not back within 1 cm by the run's end: "
                     + ", ".join(f"{p['point']} {p['impulse_ns']:g} Ns" for p in unrecovered))
        ok = (not falls and len(done) == len(pushes)) if feedback == "pd" else None
        rows.append((f"push table, momentum {feedback.upper()}", text, ok))
    return rows


SECTIONS = [
    ("Squats (ratio 0.9-1.1, lag < 20 deg, CoM RMS <= 1 mm)", "squat", squat_rows),
    ("Single support with contact switches (commanded torque jump <= 0.47 N m per switch)",
     "single_support", single_support_rows),
    ("The 25-DoF stack (CoM within 1 mm)", "full_stack", full_stack_rows),
    ("The slope (slope_optimal: no fall, slip < 1 cm)", "slope", slope_rows),
    ("Push table, 7 points x 4 impulses to 9.5 Ns (PD: no fall)", "push_table", push_rows),
]


def page(results: pathlib.Path, out: str) -> str:
    lines = [
        "# The seed's loop beside the ideal loop", "",
        "Every experiment on the ideal loop (ideal actuators on the true state, no delay) and on "
        "the seed's robot loop (`loop: seed`, `--variant seed`, `scenario.LOOPS`: the hydraulic "
        "force loops with the legs' tuned gains, their integral terms and the pressure-scaled "
        "velocity compensation; the sensors at their rates and noise; the invariant EKF on them, "
        "its joint velocities corrected to keep the stance soles still (`estimator."
        "joint_velocities: stance`); and one tick between a state and the torques made from "
        "it). The criteria are issue "
        "17's for the seed's loop; the ideal loop's figures are beside them. Written by `python "
        f"examples/seed_loop_page.py --results {out}` from the examples' JSON (commands below "
        "each table).", ""]
    met = failed = 0
    for title, stem, rows_of in SECTIONS:
        lines += [f"## {title}", "", "| run | ideal loop | seed's loop | seed's loop vs criterion |",
                  "|---|---|---|---|"]
        data = {loop: load(results, stem, loop) for loop in LOOPS}
        rows = {loop: (rows_of(d) if d is not None else None) for loop, d in data.items()}
        names = []
        for loop_rows in rows.values():
            for name, _, _ in loop_rows or []:
                if name not in names:
                    names.append(name)
        for name in names:
            cells = []
            for loop in LOOPS:
                found = [r for r in rows[loop] or [] if r[0] == name]
                cells.append(found[0] if found else None)
            ideal, seed = cells
            if seed is not None and seed[2] is not None:
                met += seed[2]
                failed += not seed[2]
            lines.append(f"| {name} | {ideal[1] if ideal else 'not run'} | "
                         f"{seed[1] if seed else 'not run'} | "
                         f"{'-' if seed is None or seed[2] is None else verdict(seed[2])} |")
        if any(d is None for d in data.values()):
            lines.append("| (results file) | " + " | ".join(
                "present" if data[loop] is not None else f"missing: {stem}{LOOPS[loop]}.json"
                for loop in LOOPS) + " | |")
        lines += ["", "Commands: " + "; ".join(f"`{command(stem, loop, out)}`"
                                               for loop in LOOPS), ""]
    lines += [f"Criteria met on the seed's loop: {met} of {met + failed}.", ""]
    lines += (noise_section(results, out) + limit_section(results, out)
              + causes_section(results, out) + misses_section(results, out))
    return "\n".join(lines)


def limit_section(results, out):
    """Item 4: the 10.5 Ns row per point on both loops (examples/push_limit.py)."""
    data = {loop: load(results, "push_limit", loop) for loop in LOOPS}
    lines = ["## Up to the physical limit: 10.5 Ns per push point", ""]
    if all(d is None for d in data.values()):
        return lines + ["Not run (`python examples/push_limit.py [--variant seed] "
                        f"--out {out}`).", ""]
    lines += ["| push point | ideal loop | seed's loop |", "|---|---|---|"]
    points = []
    for rows in data.values():
        for row in rows or []:
            if row["point"] not in points:
                points.append(row["point"])

    def cell(rows, point):
        found = [r for r in rows or [] if r["point"] == point]
        if not found:
            return "not run"
        r = found[0]
        if not r["fell"]:
            return (f"no fall, excursion {mm(r['com_excursion_m'])} mm"
                    + (", not back within 1 cm by the run's end" if r["recovery_time_s"] is None
                       else f", recovery {r['recovery_time_s']:.2f} s"))
        return (f"**fall**; largest survived {r['largest_survived_ns']:g} Ns "
                f"(to {r['resolution_ns']:g} Ns)")
    for point in points:
        lines.append(f"| {point} | {cell(data['ideal'], point)} | {cell(data['seed'], point)} |")
    lines += ["", "Commands: " + "; ".join(
        f"`python examples/push_limit.py{' --variant seed' if loop == 'seed' else ''}"
        f" --out {out}`" for loop in LOOPS), ""]
    return lines


def causes_section(results, out):
    """Item 5: the falls with the loop's parts swapped back one at a time
    (examples/fall_causes.py)."""
    path = results / "fall_causes.json"
    lines = ["## Which part fails: each fall with one part of the seed's loop swapped back", ""]
    if not path.is_file():
        return lines + [f"Not run (`python examples/fall_causes.py --out {out}`).",
                        ""]
    from fall_causes import draws_text   # beside this file; imports the sweep package

    data = json.loads(path.read_text())
    if not data:
        return lines + [f"The push table (`{out}/push_table_seed.json`) has no fall: no swap "
                        "to run.", "", f"Command: `python examples/fall_causes.py --table "
                        f"{out}/push_table_seed.json --out {out}`", ""]
    swaps = list(data[0]["swaps"])
    lines += ["| push | " + " | ".join(swaps) + " |", "|---|" + "---|" * len(swaps)]
    for row in data:
        cells = []
        for swap in swaps:
            c = row["swaps"].get(swap, {})
            if "error" in c:
                cells.append("raised")
            elif c.get("fell"):
                cells.append(f"**fall** {c['fall_time_s']:.2f} s")
            else:
                cells.append(f"stands, {mm(c.get('com_excursion_m'))} mm" + draws_text(c))
        lines.append(f"| {row['point']} {row['impulse_ns']:g} Ns | " + " | ".join(cells) + " |")
    ran_draws = {c["draws"]["of"] for row in data for c in row["swaps"].values() if "draws" in c}
    option = f" --draws {max(ran_draws)}" if ran_draws else ""
    if ran_draws:
        lines += ["", f"Each swap that stands ran again on the sensors' noise seeds 1-"
                  f"{max(ran_draws)} (`random_seed`): on how many of those it stands too."]
    lines += ["", f"Command: `python examples/fall_causes.py --table {out}/push_table_seed.json "
              f"--out {out}{option}`", ""]
    return lines


def misses_section(results, out):
    """Item 5 for the criteria missed outside the push table: the same swaps
    (examples/fall_causes.py --misses, whose JSON holds each cell's text)."""
    path = results / "miss_causes.json"
    lines = ["## Which part misses: each missed criterion with one part of the seed's loop "
             "swapped back", ""]
    if not path.is_file():
        return lines + [f"Not run (`python examples/fall_causes.py --misses --out {out}`).", ""]
    from fall_causes import miss_table   # beside this file; imports the sweep package

    lines += miss_table(json.loads(path.read_text()))
    lines += ["", "Bold: the bound not met. Command: "
              f"`python examples/fall_causes.py --misses --out {out}`", ""]
    return lines


def noise_section(results, out):
    """The push table on the seed's loop over noise seeds 1-8 (a sweep's heat-map cells:
    diagrams/sweeps/push_table_noise_seeds.yaml, then `drake-hid sweep-plot`)."""
    path = results / "push_table_seed_noise.json"
    lines = ["## The push table over eight more draws of the sensors' noise", ""]
    commands = ("`drake-hid sweep diagrams/sweeps/push_table_noise_seeds.yaml --out "
                "results/push_table_noise`; `drake-hid sweep-plot "
                "results/push_table_noise/results.csv --x point --y impulse_ns --value fell "
                f"--out {out}/push_table_seed_noise.png`")
    if not path.is_file():
        return lines + [f"Not run ({commands}).", ""]
    data = json.loads(path.read_text())
    if (data["value"], data["stat"], data["x"], data["y"]) != ("fell", "mean", "point",
                                                              "impulse_ns"):
        raise SystemExit(f"{path}: a map of the survival fraction (value fell, stat mean) over "
                         f"point x impulse_ns is needed, got value {data['value']!r}, stat "
                         f"{data['stat']!r} over {data['x']!r} x {data['y']!r}")
    cells = {(c["x"], c["y"]): c for c in data["cells"]}
    points = list(dict.fromkeys(c["x"] for c in data["cells"]))
    impulses = sorted({c["y"] for c in data["cells"]})
    draws = sorted({c["runs"] + c["errors"] for c in data["cells"]})
    lines += ["The table above is one draw of the sensors' noise (seed 0, each sensor's own). "
              f"The same {len(cells)} PD pushes on "
              f"{'/'.join(str(d) for d in draws)} more draws: falls per push.", "",
              "| push point | " + " | ".join(f"{j:g} Ns" for j in impulses) + " |",
              "|---|" + "---|" * len(impulses)]
    for point in points:
        row = []
        for j in impulses:
            c = cells.get((point, j))
            if c is None or c["value"] is None:
                row.append("-")
                continue
            falls = round((1.0 - c["value"]) * c["runs"])
            text = f"{falls} of {c['runs']}"
            if c["errors"]:
                text += f" ({c['errors']} raised)"
            row.append(f"**{text}**" if falls else text)
        lines.append(f"| {point} | " + " | ".join(row) + " |")
    lines += ["", "![survival over the noise draws](push_table_seed_noise.png)", "",
              f"Commands: {commands}", ""]
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="docs/results",
                        help="directory holding the examples' JSON (default %(default)s)")
    parser.add_argument("--page", default=None,
                        help="markdown page written (default RESULTS/seed_loop.md)")
    args = parser.parse_args()
    results = pathlib.Path(args.results)
    text = page(results, args.results)
    target = pathlib.Path(args.page) if args.page else results / "seed_loop.md"
    target.write_text(text)
    print(text)
    print(f"page written to {target}")


if __name__ == "__main__":
    main()
