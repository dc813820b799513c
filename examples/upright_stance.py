"""The seed's experiments on the upright stance beside the leaning one, on both loops.

The Sarcos model's nominal stance (`robot.stance_method: sarcos_pitch_search`) keeps HFE 0.12
and KFE 0.7 and pitches the pelvis back 0.236 rad to put the CoM over the CoP region; the seed's
robot stands upright. `sarcos_upright` keeps the pelvis level and KFE 0.7 and flexes the hips
instead (HFE 0.395 rad) for the same CoM. This runs the squats, single support, the 25-DoF stack
and the slope on both stances, on the ideal loop and on the seed's loop, and writes the page
with the push tables of both stances (`examples/push_table.py [--variant seed] [--stance
upright]`, read from their JSON):

    python examples/upright_stance.py --out docs/results
"""

import argparse
import json
import pathlib

from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw

from drake_hid.sim import experiments
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

LOOPS = ("ideal", "seed")
RUNS = (("squat_high", experiments.EXPERIMENTS_FILE), ("squat_low", experiments.EXPERIMENTS_FILE),
        ("single_support", experiments.EXPERIMENTS_FILE),
        ("full_stack_25dof", experiments.EXPERIMENTS_FILE),
        ("slope_optimal", experiments.DIAGRAMS_DIR / "slope.yaml"))


def pelvis_pitch_rad(state):
    """The floating base's pitch from its quaternion (w, x, y, z), the first four of q."""
    w, x, y, z = state[:4]
    # (rounded so that a level pelvis's -1e-17 prints as +0.000)
    return round(RollPitchYaw(Quaternion(w, x, y, z)).pitch_angle(), 12) + 0.0


def figures(summary, logs):
    row = {"fell": summary["fell"], "com_error_max_m": summary["com_error_max_m"],
           "pelvis_pitch_initial_rad": pelvis_pitch_rad(logs["state"][0])}
    for key in ("com_amplitude_ratio", "com_phase_lag_deg", "com_rms_error", "max_foot_slip_m",
                "max_torque_jump_nm", "max_torque_step_elsewhere_nm"):
        if summary.get(key) is not None:
            row[key] = summary[key]
    if summary.get("pushes"):
        row["push_excursion_m"] = summary["pushes"][0]["com_excursion_m"]
    return row


def cell(row, name):
    if row["fell"]:
        return "**fell**"
    if name.startswith("squat"):
        return (f"ratio {row['com_amplitude_ratio']:.3f}, lag {row['com_phase_lag_deg']:.2f} deg,"
                f" RMS {1e3 * row['com_rms_error']:.2f} mm")
    if name == "single_support":
        return (f"push excursion {1e3 * row['push_excursion_m']:.2f} mm, torque jump "
                f"{row['max_torque_jump_nm']:.3f} N m (elsewhere "
                f"{row['max_torque_step_elsewhere_nm']:.3f})")
    if name.startswith("full_stack"):
        return f"CoM error max {1e3 * row['com_error_max_m']:.2f} mm"
    return f"slip {1e3 * row['max_foot_slip_m']:.2f} mm"


def push_cell(path):
    if not path.exists():
        return f"not run (`{path.name}` missing)"
    data = json.loads(path.read_text())
    rows = data.get("pd", [])
    falls = [f"{r['point']} {r['impulse_ns']:g} Ns" for r in rows if r.get("fell")]
    worst = max(rows, key=lambda r: r.get("com_excursion_m", 0.0))
    return (f"{len(falls)} of {len(rows)} fall" + (f" ({', '.join(falls)})" if falls else "")
            + f"; largest excursion {1e3 * worst['com_excursion_m']:.1f} mm ({worst['point']} "
            f"{worst['impulse_ns']:g} Ns)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results", help="directory of the page and its JSON")
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for loop in LOOPS:
        for name, filename in RUNS:
            for stance in experiments.STANCES:
                text = experiments.with_variant(experiments.with_stance("{}", stance), loop)
                result = run_scenario(load_scenario(filename, name, text))
                row = figures(result.summary, result.logs)
                results.setdefault(loop, {}).setdefault(name, {})[stance] = row
                print(f"{loop:5s} {name:18s} {stance:7s} {cell(row, name)}; pelvis pitch "
                      f"{row['pelvis_pitch_initial_rad']:+.3f} rad", flush=True)
    experiments.write_json(out / "upright_stance.json", results)
    lines = ["# The upright stance", "",
             "The Sarcos model's nominal stance (`robot.stance_method: sarcos_pitch_search`, "
             "the scenarios' own) keeps HFE 0.12 and KFE 0.7 rad and pitches the pelvis back to "
             "put the CoM over the middle of the CoP region; `sarcos_upright` keeps the pelvis "
             "level and KFE 0.7 and flexes the hips instead (HFE 0.395, AFE 0.305 rad) for the "
             "same CoM, by joint angles alone (`drake_hid/robot/model.py` `set_standing_pose`). "
             "Initial pelvis pitch: leaning "
             f"{results['ideal']['squat_high']['leaning']['pelvis_pitch_initial_rad']:+.3f} rad, "
             f"upright {results['ideal']['squat_high']['upright']['pelvis_pitch_initial_rad']:+.3f}"
             " rad. Written by `python examples/upright_stance.py --out docs/results`.", ""]
    for loop in LOOPS:
        title = "Ideal loop" if loop == "ideal" else "The seed's loop (`loop: seed`)"
        lines += [f"## {title}", "", "| run | leaning | upright |", "|---|---|---|"]
        for name, _ in RUNS:
            rows = results[loop][name]
            lines.append(f"| {name} | {cell(rows['leaning'], name)} | "
                         f"{cell(rows['upright'], name)} |")
        suffix = "" if loop == "ideal" else "_seed"
        lines.append(f"| push table, momentum PD | {push_cell(out / f'push_table{suffix}.json')}"
                     f" | {push_cell(out / f'push_table{suffix}_upright.json')} |")
        lines += ["", "Push tables: `python examples/push_table.py --no-meshcat"
                  + (" --variant seed" if loop == "seed" else "") + " [--stance upright] "
                  f"--table docs/results/push_table{suffix}[_upright].md --out docs/results`.", ""]
    lines += ["## Where the one push falls", "",
              "Torso back, high at 9.5 Ns (forward, at chest height) is the one push that falls "
              "on the upright stance, on both loops, and the one on the leaning stance on the "
              "seed's loop. "
              "In each of those runs the hips flex to the end of their range (HFE 1.59 rad) and "
              "the knees straighten to theirs (KFE 0.01 rad) within 0.3 s of the push, the "
              "planner's replans then need the widened bounds or fail, and the robot falls about "
              "1.4 s later. The upright stance starts with the hips at 0.395 rad, 0.28 rad nearer "
              "that end than the leaning one, whose ideal loop stands the push. The default stays "
              "the leaning stance until this point stands upright.", ""]
    (out / "upright_stance.md").write_text("\n".join(lines))
    print(f"page written to {out / 'upright_stance.md'}")


if __name__ == "__main__":
    main()
