"""drake-hid's control tick beside TSID's on the same URDF, alternated in one run (a benchmark).

Ours: the `momentum_balance` hierarchy (strict cascade, torques substituted out) replayed over
the ticks of a simulated run with four 5 Ns pelvis pushes, so that every tick's state differs.
TSID's: its usual biped balance formulation on the same URDF (two 6-D contacts with friction
pyramids, CoM and posture tasks, actuation and joint-acceleration bounds; one weighted QP per
tick, eiquadprog-fast), timed by ../shared/tools/tsid_tick.py in TSID's own environment:

    python3 -m venv ~/venv-tsid
    ~/venv-tsid/bin/pip install --only-binary=:all: tsid==1.7.1 "pin==3.4.0" \\
        "cmeel-urdfdom<5" "cmeel-tinyxml2<11"
    python benchmarks/bench_vs_tsid.py [--tsid-python ~/venv-tsid/bin/python] [--rounds 2]
    python benchmarks/bench_vs_tsid.py --robot talos   # Talos (pip install -e '.[robots]')

With `--robot talos`, ours replays `talos_push` of diagrams/robots.yaml with the same four
pushes at base_link, and TSID gets the URDF text drake-hid parses (arms, head and grippers
welded: `drake_hid.robot.description.urdf_text`), written to a temporary file.

Prints each side's median, p99 and max per round, and the ratios ours / TSID's; then each
side's median over the rounds of its per-round median and p99, and their ratios (the figure a
noisy machine leaves fair: use --rounds 10). Without TSID it times our side alone and says so.

`--tracking` (Talos) compares CoM tracking instead, on `talos_com_sine` of diagrams/robots.yaml:
ours simulated in Drake's MultibodyPlant with contact, TSID's standard biped formulation
(benchmarks/tsid_com_sine.py) integrated on its own model from the same stance with the same
reference, as TSID's exercises run it; both report the CoM's amplitude ratio, phase lag and RMS
error on the sine's axis after its first period, and their tick times.

    python benchmarks/bench_vs_tsid.py --robot talos --tracking
"""

import argparse
import os
import pathlib
import re
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_controller import PUSHES, SCENARIOS, record_ticks  # noqa: E402

from drake_hid.robot.description import load_description, urdf_text  # noqa: E402
from drake_hid.sim.builder import build_diagram  # noqa: E402
from drake_hid.sim.scenario import load_scenario  # noqa: E402

URDF = ROOT / "models" / "sarcos_lower_body" / "sarcos_lower_body.urdf"
TSID_LINE = re.compile(r"median (\d+) us, p99 (\d+) us, max (\d+) us")


ROBOTS = ROOT / "diagrams" / "robots.yaml"
TALOS = ROOT / "models" / "talos" / "talos.yaml"


def record_momentum_balance(duration_s, robot="sarcos"):
    if robot == "talos":
        scenario = load_scenario(ROBOTS, "talos_push", f"{{duration_s: {duration_s}, pushes: "
                                 f"{PUSHES.replace('pelvis', 'base_link')}}}")
    else:
        scenario = load_scenario(SCENARIOS, "momentum_balance",
                                 f"{{duration_s: {duration_s}, pushes: {PUSHES}}}")
    return scenario, record_ticks(scenario)[0]


def tsid_model(robot):
    """(URDF path, left sole, right sole) for TSID's side."""
    if robot != "talos":
        return URDF, "l_sole", "r_sole"
    description = load_description(TALOS)
    _, text = urdf_text(description)
    handle = tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False)
    handle.write(text)
    handle.close()
    return pathlib.Path(handle.name), *description.sole_frames


def time_ours(controller, recorded):
    lay = controller.diagnostics_layout
    ticks = np.empty(len(recorded))
    for k, (x, refs) in enumerate(recorded):
        _, d = controller.compute(x, refs)
        ticks[k] = d[lay.timing][3]
    return 1e6 * ticks


def time_tsid(python, script, ticks, model=(URDF, "l_sole", "r_sole")):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    urdf, left, right = model
    out = subprocess.run([python, str(script), str(urdf), left, right, str(ticks)],
                         capture_output=True, text=True, env=env, check=True).stdout
    match = TSID_LINE.search(out)
    if match is None:
        raise RuntimeError(f"unexpected output from {script}: {out!r}")
    return tuple(float(v) for v in match.groups())


def tracking(python):
    """Both sides' CoM tracking of talos_com_sine (see the module docstring); prints a table."""
    import json

    from drake_hid.sim.simulation import run_scenario

    scenario = load_scenario(ROBOTS, "talos_com_sine")
    result = run_scenario(scenario)
    ours = result.summary
    plant, x0 = result.built.plant, result.built.initial_state
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x0)
    base = plant.GetFreeBodyPose(context, plant.GetBodyByName(
        load_description(TALOS).base_link))
    joints = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if joint.num_positions() == 1:
            joints[joint.name()] = float(joint.GetOnePosition(context))
    quaternion = base.rotation().ToQuaternion()
    stance = {"base": [*base.translation(), quaternion.w(), quaternion.x(), quaternion.y(),
                       quaternion.z()], "joints": joints}
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as handle:
        json.dump(stance, handle)
    urdf, left, right = tsid_model("talos")
    sine = scenario.references.com_sine
    axis = int(np.argmax(np.abs(sine.amplitude_m)))
    out = subprocess.run(
        [python, str(ROOT / "benchmarks" / "tsid_com_sine.py"), str(urdf), left, right,
         handle.name, "xyz"[axis], str(sine.amplitude_m[axis]), str(sine.frequency_hz),
         str(sine.start_s), str(scenario.duration_s)],
        capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"), check=True)
    theirs = json.loads(out.stdout.strip().splitlines()[-1])
    print(f"CoM sine {1e3 * sine.amplitude_m[axis]:g} mm at {sine.frequency_hz:g} Hz along "
          f"{'xyz'[axis]}, {scenario.duration_s:g} s")
    print("| | amplitude ratio | phase lag [deg] | RMS error [mm] | tick median / p99 [us] |")
    print("|---|---|---|---|---|")
    print(f"| drake-hid (MultibodyPlant, contact) | {ours['com_amplitude_ratio']:.4f} | "
          f"{ours['com_phase_lag_deg']:.3f} | {1e3 * ours['com_rms_error']:.3f} | "
          f"{1e3 * ours['tick_ms_median']:.0f} / {1e3 * ours['tick_ms_p99']:.0f} |")
    print(f"| TSID (its own model, integrated) | {theirs['com_amplitude_ratio']:.4f} | "
          f"{theirs['com_phase_lag_deg']:.3f} | {1e3 * theirs['com_rms_error_m']:.3f} | "
          f"{theirs['tick_us_median']:.0f} / {theirs['tick_us_p99']:.0f} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tsid-python", default=os.path.expanduser("~/venv-tsid/bin/python"))
    parser.add_argument("--tsid-script", default=str(ROOT.parent / "shared" / "tools" /
                                                     "tsid_tick.py"))
    parser.add_argument("--rounds", type=int, default=2, help="alternations of the two sides")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated s to replay")
    parser.add_argument("--robot", choices=["sarcos", "talos"], default="sarcos")
    parser.add_argument("--tracking", action="store_true",
                        help="CoM tracking of talos_com_sine, both sides (with --robot talos)")
    args = parser.parse_args()
    if args.tracking:
        if args.robot != "talos":
            parser.error("--tracking compares on Talos: add --robot talos")
        tracking(args.tsid_python)
        return
    have_tsid = pathlib.Path(args.tsid_python).exists() and pathlib.Path(args.tsid_script).exists()
    if not have_tsid:
        print(f"TSID not found ({args.tsid_python}, {args.tsid_script}): timing drake-hid only")
    scenario, recorded = record_momentum_balance(args.duration, args.robot)
    model = tsid_model(args.robot)
    controller = build_diagram(scenario).controller
    print(f"drake-hid: {scenario.description}, {len(recorded)} recorded ticks, "
          f"{controller.layout.num_variables} variables, "
          f"{len(controller.hierarchy.cascade_levels)} cascade levels")
    rows, stats = [], []
    for round_ in range(1, args.rounds + 1):
        ours = time_ours(controller, recorded)
        ours_stats = (np.median(ours), np.percentile(ours, 99), ours.max())
        print(f"round {round_} drake-hid  median {ours_stats[0]:6.0f} us  p99 "
              f"{ours_stats[1]:6.0f} us  max {ours_stats[2]:6.0f} us")
        if have_tsid:
            tsid_stats = time_tsid(args.tsid_python, args.tsid_script, len(recorded), model)
            print(f"round {round_} TSID       median {tsid_stats[0]:6.0f} us  p99 "
                  f"{tsid_stats[1]:6.0f} us  max {tsid_stats[2]:6.0f} us")
            rows.append((ours_stats[0] / tsid_stats[0], ours_stats[1] / tsid_stats[1]))
            stats.append((ours_stats[0], ours_stats[1], tsid_stats[0], tsid_stats[1]))
            print(f"round {round_} ratio drake-hid / TSID: median {rows[-1][0]:.2f}, "
                  f"p99 {rows[-1][1]:.2f}")
    if rows:
        medians, p99s = zip(*rows)
        print(f"ratio over {len(rows)} rounds: median {min(medians):.2f}-{max(medians):.2f}, "
              f"p99 {min(p99s):.2f}-{max(p99s):.2f} (target <= 1.0 and <= 1.5)")
        # The machine's slow spells last seconds, longer than a round's side (0.2-0.3 s), so
        # one side of a round can fall in one and the other not: each side's median over the
        # rounds, and their ratio, is the figure the alternation makes fair.
        ours_median, ours_p99, tsid_median, tsid_p99 = np.median(stats, axis=0)
        print(f"median over the {len(rows)} rounds: drake-hid median {ours_median:.1f} us, p99 "
              f"{ours_p99:.1f} us; TSID median {tsid_median:.1f} us, p99 {tsid_p99:.1f} us; "
              f"ratio median {ours_median / tsid_median:.2f}, p99 {ours_p99 / tsid_p99:.2f}")


if __name__ == "__main__":
    main()
