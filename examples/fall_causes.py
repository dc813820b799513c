"""Which part of the seed's loop makes a push fall: each push run on the seed's loop with its parts
swapped to the ideal side one at a time (actuators, state, delay, sensor noise).

For every push given (by default the falls of a push table's PD runs on the seed's loop), the
runs are the seed's loop (`loop: seed`) and, one part changed each:

    actuator ideal      actuator: !Ideal {} (torques straight to the plant)
    state true          estimator: {enabled: false} (the controller reads the plant's state)
    base pose true, base velocity true, joint positions true, joint velocities true
                        the estimate with that one part of the state the plant's
                        (estimator.true_state_parts): which part of the estimate matters
    joint velocities encoders
                        estimator: {joint_velocities: encoders}: the encoders' filtered
                        joint velocities as they are, without the loop's stance correction
    delay 0             delay_ticks: 0 (the controller reads the state of its own tick)
    noise off           every sensor's noise and bias 0 (encoder quantisation kept)
    noise off, velocity unfiltered
                        noise off, and the joint velocities the encoders' raw differences
                        (sensors.joints.velocity_filter_frequency 0): with no noise to filter,
                        what the 50 Hz velocity filter's lag costs
    ideal loop          loop: ideal (all four at once)

They run as one sweep (Dask LocalCluster, one worker per core; `--serial` in this process):

    python examples/fall_causes.py [--table docs/results/push_table_seed.json]
        [--pushes "torso front=9.5" ...] --out docs/results

Writes `fall_causes.json` and prints the table (markdown): fell, and CoM excursion, per swap.
With `--draws N`, every swap that stands is run again on the sensors' noise seeds 1..N
(`random_seed`), and its cell says on how many of them it stands too: a cause that holds, or a
draw that happened to stand.

With `--misses`, the same swaps for the seed's-loop criteria other than the push table that
the loop misses (`MISSES`: the reaching 25-DoF stack's CoM within 1 mm, single support's
commanded-torque jump across a switch within 0.47 N m), one sweep per scenario: writes
`miss_causes.json` and prints each run's figure against its bound, per swap.
"""

import argparse
import json
import pathlib
import sys
import typing

from drake_hid import sweep, yaml_safety
from drake_hid.sensors.estimator import STATE_PARTS
from drake_hid.sim import experiments

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from push_table import POINTS, push_text  # noqa: E402
from single_support import push_text as hip_push_text  # noqa: E402

NOISE_OFF = {"sensors": {
    "joints": {"position_noise_std": 0.0},
    "load_cells": {"noise_std": 0.0, "bias": []},
    "force_torque": {"force_noise_std": 0.0, "torque_noise_std": 0.0, "bias": []},
    "imu": {"orientation_noise_std": 0.0, "gyro_noise_std": 0.0, "gyro_bias": [],
            "gyro_bias_random_walk": 0.0, "accelerometer_noise_std": 0.0,
            "accelerometer_bias": []}}}
SWAPS = {
    "seed loop": {},
    "actuator ideal": {"actuator": {"_tag": "!Ideal"}},
    "state true": {"estimator": {"enabled": False}},
    **{f"{part.replace('_', ' ')} true": {"estimator": {"true_state_parts": [part]}}
       for part in STATE_PARTS},
    "joint velocities encoders": {"estimator": {"joint_velocities": "encoders"}},
    "delay 0": {"delay_ticks": 0},
    "noise off": NOISE_OFF,
    "noise off, velocity unfiltered": {"sensors": {
        **NOISE_OFF["sensors"],
        "joints": {**NOISE_OFF["sensors"]["joints"], "velocity_filter_frequency": 0.0}}},
    "ideal loop": {"loop": "ideal"},
}

# The push runs' scenario: push_recovery on the seed's loop.
SEED_PUSH_SCENARIO = {"file": "experiments.yaml", "name": "push_recovery",
                      "scenario_text": "{loop: seed}"}


class Miss(typing.NamedTuple):
    """A criterion the seed's loop misses: its run (scenario file, scenario, overrides), the
    summary's figure, the bound, and the figure's unit and scale for the table."""

    file: str
    scenario: str
    text: str
    key: str
    bound: float
    unit: str
    scale: float


# Criteria of issue 17 the seed's loop misses outside the push table, by name.
MISSES = {
    "full_stack_25dof_reach CoM error max": Miss(
        "experiments.yaml", "full_stack_25dof_reach", "{}", "com_error_max_m", 1e-3, "mm", 1e3),
    "single_support 5 Ns commanded torque jump": Miss(
        "experiments.yaml", "single_support", hip_push_text(5.0), "max_torque_jump_nm", 0.47,
        "N m", 1.0),
}


def draws_sweep_data(standing, draws):
    """The sweep of the (point, impulse, swap) runs that stood, each on noise seeds
    1..draws."""
    runs = [{"labels": {"point": point, "impulse_ns": impulse, "swap": swap},
             "overrides": {**push_overrides(point, impulse), **SWAPS[swap]}}
            for point, impulse, swap in standing]
    return {"description": "fall causes: the swaps that stood, on more draws of the noise",
            "scenario": dict(SEED_PUSH_SCENARIO),
            "grid": {"random_seed": list(range(1, draws + 1))}, "runs": runs}


def falls_of(table_path):
    """[(point, impulse)] of the PD rows that fell in a push table's JSON."""
    data = json.loads(pathlib.Path(table_path).read_text())
    return [(row["point"], row["impulse_ns"]) for row in data["pd"] if row.get("fell")]


def parse_push(text):
    point, _, impulse = text.rpartition("=")
    if point not in POINTS:
        raise SystemExit(f"--pushes: {point!r} is not a push point; valid: {list(POINTS)}")
    return point, float(impulse)


def push_overrides(point, impulse):
    """push_text's flow mapping, as the plain data a sweep run's overrides are."""
    return yaml_safety.parse_yaml(push_text(point, impulse), name="push", max_bytes=1 << 16)


def sweep_data(pushes):
    runs = [{"labels": {"point": point, "impulse_ns": impulse},
             "overrides": push_overrides(point, impulse)} for point, impulse in pushes]
    return {"description": "fall causes: the seed's loop with one part swapped at a time",
            "scenario": dict(SEED_PUSH_SCENARIO), "grid": {"swap": SWAPS}, "runs": runs}


def miss_sweep_data(name):
    """The sweep of one `MISSES` entry: its scenario on the seed's loop, each swap of `SWAPS`."""
    miss = MISSES[name]
    return {"description": f"miss causes: {name}, the seed's loop with one part swapped at a time",
            "scenario": {"file": miss.file, "name": miss.scenario,
                         "scenario_text": experiments.with_keys(miss.text, "loop: seed")},
            "grid": {"swap": SWAPS}}


def miss_cell(name, record):
    """One swap's outcome for a `MISSES` entry: fell, the figure, whether it is within bound."""
    if record["error"]:
        return {"error": record["error"]}
    miss = MISSES[name]
    s = record["summary"]
    value = s.get(miss.key)
    cell = {"fell": s["fell"], "value": value,
            "met": (not s["fell"]) and value is not None and value <= miss.bound}
    if value is None:
        # e.g. single support cut short of its first contact switch
        cell["missing"] = miss.key
    return cell


def run_misses(args):
    table = {}
    for name in MISSES:
        runs = sweep.sweep_from_data(miss_sweep_data(name), source="miss_causes",
                                     directory=experiments.DIAGRAMS_DIR)
        outcome = sweep.run_sweep(runs, f"{args.sweep_out}/{MISSES[name].scenario}",
                                  serial=args.serial, workers=args.workers)
        print(f"{name}: {outcome.ran} runs in {outcome.wall_time_s:.1f} s wall time")
        table[name] = {r["columns"]["swap"]: miss_cell(name, r) for r in outcome.records}
    rows = []
    for name, cells in table.items():
        miss = MISSES[name]
        for cell in cells.values():
            cell["text"] = miss_text(cell, miss.unit, miss.scale)
        rows.append({"criterion": name, "bound": miss.bound,
                     "bound_text": f"{miss.scale * miss.bound:g} {miss.unit}", "swaps": cells})
    print("\n".join(miss_table(rows)))
    path = f"{args.out}/miss_causes.json"
    experiments.write_json(path, rows)
    print(f"results written to {path}")


def miss_table(rows):
    """The markdown table of `run_misses`' rows (what miss_causes.json holds): a row per
    criterion, a column per swap."""
    swaps = list(rows[0]["swaps"]) if rows else []
    lines = ["| criterion | bound | " + " | ".join(swaps) + " |",
             "|---|---|" + "---|" * len(swaps)]
    for row in rows:
        lines.append(f"| {row['criterion']} | {row['bound_text']} | "
                     + " | ".join(row["swaps"].get(swap, {}).get("text", "not run")
                                  for swap in swaps) + " |")
    return lines


def miss_text(cell, unit, scale):
    """A `miss_cell` as a table cell."""
    if cell is None:
        return "not run"
    if "error" in cell:
        return "raised"
    if cell["fell"]:
        return "**fall**"
    if cell["value"] is None:
        return f"no {cell['missing']}"
    figure = f"{scale * cell['value']:.2f} {unit}"
    return figure if cell["met"] else f"**{figure}**"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", default="docs/results/push_table_seed.json",
                        help="a push table's JSON whose PD falls are the pushes")
    parser.add_argument("--pushes", nargs="+", default=None, metavar="POINT=NS",
                        help='pushes instead of the table\'s falls, e.g. "torso front=9.5"')
    parser.add_argument("--out", default="results", help="directory for the JSON")
    parser.add_argument("--sweep-out", default=None,
                        help="where the runs' results go (default results/fall_causes_runs, "
                             "with --misses results/miss_causes_runs); runs already there are "
                             "not run again")
    parser.add_argument("--serial", action="store_true", help="run in this process")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--draws", type=int, default=0,
                        help="run each swap that stands again on noise seeds 1..DRAWS")
    parser.add_argument("--misses", action="store_true",
                        help="the swaps for the missed criteria of MISSES instead of the falls")
    args = parser.parse_args()
    if args.misses:
        if args.pushes or args.table != parser.get_default("table"):
            parser.error("--misses runs MISSES' scenarios: it takes no --pushes or --table")
        args.sweep_out = args.sweep_out or "results/miss_causes_runs"
        run_misses(args)
        return
    args.sweep_out = args.sweep_out or "results/fall_causes_runs"
    pushes = ([parse_push(p) for p in args.pushes] if args.pushes else falls_of(args.table))
    if not pushes:
        print("no pushes: the table has no falls")
        if not args.pushes:
            # the table's swaps are then none: say so, not what an older table's falls were
            path = f"{args.out}/fall_causes.json"
            experiments.write_json(path, [])
            print(f"results written to {path}")
        return
    runs = sweep.sweep_from_data(sweep_data(pushes), source="fall_causes",
                                 directory=experiments.DIAGRAMS_DIR)
    outcome = sweep.run_sweep(runs, args.sweep_out, serial=args.serial, workers=args.workers)
    print(f"fall causes: {outcome.ran} runs in {outcome.wall_time_s:.1f} s wall time")
    table = {}
    for record in outcome.records:
        labels = record["columns"]
        key = (labels["point"], labels["impulse_ns"])
        if record["error"]:
            cell = {"error": record["error"]}
        else:
            s = record["summary"]
            push = (s.get("pushes") or [{}])[0]
            cell = {"fell": s["fell"], "fall_time_s": s["fall_time_s"],
                    "com_excursion_m": push.get("com_excursion_m")}
        table.setdefault(key, {})[labels["swap"]] = cell
    if args.draws > 0:
        standing = [(p, i, swap) for (p, i), cells in table.items()
                    for swap, cell in cells.items() if "error" not in cell and not cell["fell"]]
        more = sweep.run_sweep(
            sweep.sweep_from_data(draws_sweep_data(standing, args.draws), source="fall_causes",
                                  directory=experiments.DIAGRAMS_DIR),
            f"{args.sweep_out}/draws", serial=args.serial, workers=args.workers)
        print(f"fall causes, {args.draws} more draws: {more.ran} runs in "
              f"{more.wall_time_s:.1f} s wall time")
        for record in more.records:
            labels = record["columns"]
            cell = table[(labels["point"], labels["impulse_ns"])][labels["swap"]]
            stood = not record["error"] and not record["summary"]["fell"]
            cell.setdefault("draws", {"stood": 0, "of": 0})
            cell["draws"]["stood"] += int(stood)
            cell["draws"]["of"] += 1
    header = "| push | " + " | ".join(SWAPS) + " |"
    lines = [header, "|---|" + "---|" * len(SWAPS)]
    for (point, impulse), cells in table.items():
        shown = []
        for swap in SWAPS:
            cell = cells.get(swap)
            if cell is None:
                shown.append("not run")
            elif "error" in cell:
                shown.append("raised")
            elif cell["fell"]:
                shown.append(f"**fall** {cell['fall_time_s']:.2f} s")
            else:
                shown.append(f"stands, {1e3 * cell['com_excursion_m']:.0f} mm"
                             + draws_text(cell))
        lines.append(f"| {point} {impulse:g} Ns | " + " | ".join(shown) + " |")
    print("\n".join(lines))
    path = f"{args.out}/fall_causes.json"
    experiments.write_json(path, [{"point": p, "impulse_ns": i, "swaps": cells}
                                  for (p, i), cells in table.items()])
    print(f"results written to {path}")


def draws_text(cell):
    """'; on k of N more draws' for a cell run on more noise draws, else ''."""
    draws = cell.get("draws")
    return f"; on {draws['stood']} of {draws['of']} more draws" if draws else ""


if __name__ == "__main__":
    main()
