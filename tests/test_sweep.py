"""Sweeps (drake_hid/sweep): the sweep file and its runs, bad input refused before anything
runs, the project's sweep files, results and heat maps; then real runs: the default Dask
LocalCluster (2 workers) against a serial run, a `dask scheduler` + two `dask worker`
processes on 127.0.0.1 with one worker killed mid-sweep, and an interrupted sweep resumed.

The simulated runs are short (0.5 s of momentum_balance) and share one serial reference.
"""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import dask
import pytest

from drake_hid import yaml_safety
from drake_hid.errors import SweepError
from drake_hid.robot.model import link_names
from drake_hid.sim.experiments import EXPERIMENTS_FILE, with_keys, with_variant
from drake_hid.sim.scenario import load_scenario
from drake_hid.sweep import compare, load_sweep, read_csv, read_records, run_sweep
from drake_hid.sweep.heatmap import heat_map, write_heat_map
from drake_hid.sweep.results import is_timing, physics_columns
from drake_hid.sweep.runner import start_client
from drake_hid.sweep.spec import flow_yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "diagrams" / "scenarios.yaml"
SWEEPS = ROOT / "diagrams" / "sweeps"
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))

# Five runs: friction x (no push, a side push), and one whose torque bench names no joint (it
# loads, and raises when its run builds the bench).
SMALL_SWEEP = f"""
description: five short runs
scenario:
  file: {SCENARIOS}
  name: momentum_balance
  scenario_text: "{{duration_s: 0.5}}"
grid:
  ground.friction_coefficient: [0.6, 1.0]
runs:
  - labels: {{push: none}}
  - labels: {{push: side}}
    overrides: {{pushes: [{{body: pelvis, start_s: 0.2, duration_s: 0.1, force_W: [0, 60, 0]}}]}}
"""
BAD_RUN = """
  - labels: {push: bad bench}
    overrides: {run: !TorqueBench {joint: NOPE}, actuator: !Hydraulic {}}
"""


def write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def small_sweep_file(directory) -> pathlib.Path:
    """The small sweep: 2 frictions x (no push, a side push, the bad bench) = 6 runs, the bad
    ones at 2 and 5."""
    return write(directory, SMALL_SWEEP + BAD_RUN)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The small sweep file (6 runs: 2 frictions x 3 pushes, two of them the bad bench) and its
    results run serially in this process: the reference for the Dask runs."""
    directory = tmp_path_factory.mktemp("small")
    path = small_sweep_file(directory)
    outcome = run_sweep(load_sweep(path), directory / "serial", serial=True, progress=False)
    return path, read_csv(directory / "serial" / "results.csv"), outcome


# --- The sweep file ---------------------------------------------------------------------------

def test_runs_are_the_product_of_grid_runs_and_samples_last_fastest(tmp_path):
    """A grid field (2) x a labelled axis (2) x explicit runs (2) x samples (3) is 24 runs, the
    samples varying fastest; each run's columns name its values; its override text loads to the
    scenario the overrides give when applied one after another; per-link samples cover every
    link with mass, within [low, high], and are the same on every combination of the others."""
    path = write(tmp_path, f"""
scenario: {{file: {SCENARIOS}, name: momentum_balance, scenario_text: "{{duration_s: 1.0}}"}}
grid:
  ground.friction_coefficient: [0.5, 0.9]
  gains:
    soft: {{controller: !Hierarchical {{period_s: 0.002}}}}
    usual: {{}}
runs:
  - labels: {{push: none}}
  - labels: {{push: side}}
    overrides: {{pushes: [{{body: pelvis, start_s: 0.5, force_W: [0, 30, 0]}}]}}
samples:
  count: 3
  seed: 7
  uniform:
    model_error.link_mass_scale: {{low: 0.9, high: 1.1, per_link: true}}
    model_error.torque_scale: {{low: 0.95, high: 1.05}}
""")
    sweep = load_sweep(path)
    assert len(sweep.runs) == 2 * 2 * 2 * 3
    run = sweep.runs[10]  # 0.5, usual, push side, sample 1: 0 * 12 + 1 * 6 + 1 * 3 + 1
    assert [run.columns[k] for k in ("ground.friction_coefficient", "gains", "push", "sample")] \
        == [0.5, "usual", "side", 1]
    scenario = load_scenario(SCENARIOS, "momentum_balance", run.scenario_text)
    assert scenario.ground.friction_coefficient == 0.5 and scenario.duration_s == 1.0
    assert scenario.controller.period_s == 1e-3
    assert scenario.pushes[0].force_W == [0, 30, 0]
    masses = scenario.model_error.link_mass_scale
    assert sorted(masses) == list(link_names())
    assert all(0.9 <= s <= 1.1 for s in masses.values())
    assert 0.95 <= scenario.model_error.torque_scale <= 1.05
    # Sample 1's masses are the same in every cell, sample 0's differ from them.
    same = [load_scenario(SCENARIOS, "momentum_balance", r.scenario_text).model_error
            for r in sweep.runs if r.columns["sample"] == 1]
    assert all(m.link_mass_scale == masses for m in same)
    other = load_scenario(SCENARIOS, "momentum_balance", sweep.runs[9].scenario_text)
    assert other.model_error.link_mass_scale != masses
    # Loading again gives the same runs, keys and values.
    assert [(r.key, r.scenario_text) for r in load_sweep(path).runs] == \
        [(r.key, r.scenario_text) for r in sweep.runs]


def test_override_text_reads_back_as_the_same_data():
    """flow_yaml's text parses (the scenario loader's parser) to the data it was written from:
    tags, floats that need a dot (1e-05), text with commas or YAML words, booleans, null."""
    data = {"a": [1e-05, 1e20, -0.0, 0.1, 3], "b": {"_tag": "!Momentum", "feedback": "lqr"},
            "c": "torso back, high", "d": "yes", "e": True, "f": None, "g": [{"_tag": "!X"}],
            "h": "57.99999999999999", "i": 57.99999999999999}
    assert yaml_safety.parse_yaml(flow_yaml(data), name="t", max_bytes=10_000) == data


BAD_SWEEPS = [
    # (what is wrong, the sweep file's text after its scenario, words the message must have)
    ("an unknown top-level key", "grids: {}", ["grids", "valid keys", "grid"]),
    ("no runs at all", "", ["no runs", "grid, runs and/or samples"]),
    ("an unknown field path", "grid: {ground.friction: [0.3]}",
     ["grid.ground.friction", "'ground.friction' is not a field of ground",
      "friction_coefficient"]),
    ("the ground's field path in the plant", "grid: {plant.friction_coefficient: [0.3]}",
     ["'plant.friction_coefficient' is not a field of plant", "time_step",
      "did you mean ground.friction_coefficient?"]),
    ("a field path into Drake's plant config", "grid: {plant.time_stp: [1e-3]}",
     ["'plant.time_stp' is not a field of plant", "time_step"]),
    ("a path into a list", "grid: {'pushes[0].start_s': [1.0]}", ["indexes a list", "pushes"]),
    ("a value the scenario refuses", "grid: {ground.friction_coefficient: [0.5, -0.3]}",
     ["run 1", "ground.friction_coefficient=-0.3", "must be > 0.0, got -0.3"]),
    ("a value of the wrong type", "grid: {duration_s: [fast]}",
     ["run 0", "duration_s", "fast"]),
    ("an empty axis", "grid: {duration_s: []}", ["grid.duration_s is an empty list"]),
    ("a labelled axis named as a field", "grid: {ground: {low: {friction_coefficient: 0.3}}}",
     ["grid.ground is a scenario field", "list of values"]),
    ("overrides that are not a mapping", "runs: [{overrides: [1, 2]}]",
     ["runs[0].overrides must be a mapping"]),
    ("an unknown key of a run", "runs: [{label: {a: 1}}]", ["runs[0].label", "labels"]),
    ("a reserved column", "runs: [{labels: {seed: 3}}]", ["column 'seed' is reserved"]),
    ("two axes setting one field",
     "grid: {duration_s: [1.0]}\nruns: [{labels: {long: 1}, overrides: {duration_s: 2.0}}]",
     ["grid.duration_s[0] and runs[0] both set duration_s"]),
    ("an unknown push body",
     "runs: [{overrides: {pushes: [{body: head, force_W: [1, 0, 0]}]}}]",
     ["run 0", "pushes[0].body", "'head'", "valid bodies", "pelvis"]),
    ("an unknown link", "runs: [{overrides: {model_error: {link_mass_scale: {arm: 1.1}}}}]",
     ["model_error.link_mass_scale", "no link 'arm'", "l_foot"]),
    ("per_link on a number", "samples: {count: 2, uniform: {duration_s: "
     "{low: 1, high: 2, per_link: true}}}", ["per_link needs a mapping of link names"]),
    ("a mapping sampled as a number", "samples: {count: 2, uniform: "
     "{model_error.link_mass_scale: {low: 0.9, high: 1.1}}}", ["per_link: true samples"]),
    ("low above high", "samples: {count: 2, uniform: {model_error.mass_scale: "
     "{low: 1.1, high: 0.9}}}", ["low must be <= high", "low 1.1, high 0.9"]),
    ("a count that is not a count", "samples: {count: 2.5, uniform: {model_error.mass_scale: "
     "{low: 0.9, high: 1.1}}}", ["samples.count must be an integer", "2.5"]),
    ("one column from two axes", "grid: {duration_s: [1.0]}\nruns: [{overrides: "
     "{duration_s: 2.0}}]", ["grid.duration_s[0] and runs[0] both give the column"]),
    ("a key given twice", "grid: {duration_s: [1.0]}\ngrid: {duration_s: [2.0]}",
     ["duplicate key 'grid'"]),
]


@pytest.mark.parametrize("what, text, words", BAD_SWEEPS, ids=[b[0] for b in BAD_SWEEPS])
def test_bad_sweep_files_are_refused_before_anything_runs(tmp_path, what, text, words):
    """Each mistake is a SweepError at load naming the sweep file, the key (or run) and the
    value, and what is valid."""
    path = write(tmp_path, f"scenario: {{file: {SCENARIOS}, name: momentum_balance}}\n{text}\n")
    with pytest.raises(SweepError) as error:
        load_sweep(path)
    message = str(error.value)
    assert str(path) in message
    for word in words:
        assert word in message, message


def test_bad_scenario_part_is_refused(tmp_path):
    """The scenario part: a missing file (with where it was looked for), an unknown name (with
    the valid ones), a base text the scenario refuses."""
    cases = [("{file: nope.yaml, name: x}", ["scenario.file 'nope.yaml' does not exist",
                                              str(tmp_path / "nope.yaml")]),
             (f"{{file: {SCENARIOS}, name: nope}}", ["'nope' is not in", "momentum_balance"]),
             (f"{{file: {SCENARIOS}, name: momentum_balance, scenario_text: \"{{duration_s: -1}}"
              f"\"}}", ["scenario:", "duration_s must be > 0"]),
             (f"{{file: {SCENARIOS}}}", ["scenario needs the key 'name'"])]
    for scenario, words in cases:
        path = write(tmp_path, f"scenario: {scenario}\ngrid: {{duration_s: [1.0]}}\n")
        with pytest.raises(SweepError) as error:
            load_sweep(path)
        for word in words:
            assert word in str(error.value), str(error.value)


def import_push_table():
    """examples/push_table.py as a module (its points, impulses and push texts)."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import push_table
    finally:
        sys.path.pop(0)
    return push_table


def assert_seed_loop_push_runs(sweep, runs, push_text, keys):
    """Each of `runs` resolves to push_recovery on the seed's loop with `push_text(labels)` and
    the keys `keys(run)` put in front, field for field (pydrake's typed dump)."""
    from pydrake.common.yaml import yaml_dump_typed

    for run in runs:
        text = with_keys(with_variant(push_text(run.columns), "seed"), keys(run))
        expected = load_scenario(EXPERIMENTS_FILE, "push_recovery", text)
        actual = load_scenario(sweep.scenario_file, sweep.scenario_name, run.scenario_text)
        assert yaml_dump_typed(actual) == yaml_dump_typed(expected), run.columns


def test_push_table_sweep_is_the_push_table():
    """diagrams/sweeps/push_table.yaml's 56 runs are examples/push_table.py's: each run's
    scenario equals push_recovery (pd) or push_recovery_lqr (lqr) of diagrams/experiments.yaml
    with that script's push text, field for field (pydrake's typed dump)."""
    from pydrake.common.yaml import yaml_dump_typed

    push_table = import_push_table()
    sweep = load_sweep(SWEEPS / "push_table.yaml")
    assert len(sweep.runs) == 56
    names = {"pd": "push_recovery", "lqr": "push_recovery_lqr"}
    seen = set()
    for run in sweep.runs:
        labels = run.columns
        seen.add((labels["feedback"], labels["point"], labels["impulse_ns"]))
        expected = load_scenario(EXPERIMENTS_FILE, names[labels["feedback"]],
                                 push_table.push_text(labels["point"], labels["impulse_ns"]))
        actual = load_scenario(sweep.scenario_file, sweep.scenario_name, run.scenario_text)
        # The descriptions differ (the sweep runs push_recovery with LQR levels); all else not.
        actual.description = expected.description
        assert yaml_dump_typed(actual) == yaml_dump_typed(expected), labels
    assert len(seen) == 2 * len(push_table.POINTS) * len(push_table.IMPULSES_NS)


def test_noise_seed_and_robustness_sweeps_are_the_documented_runs():
    """noise_seeds.yaml: single support in the hydraulic + estimator variant, seeds 0-7 x the
    three hip pushes of docs/results/single_support.md (24 runs). robustness_map.yaml: 3 frictions x the
    7 push points at 9.5 Ns x 32 samples of per-link masses in [0.9, 1.1] (672 runs)."""
    from pydrake.common.yaml import yaml_dump_typed

    seeds = load_sweep(SWEEPS / "noise_seeds.yaml")
    assert [(r.seed, r.columns["impulse_ns"]) for r in seeds.runs] == \
        [(s, j) for s in range(8) for j in (4.5, 5.0, 5.8)]
    run = seeds.runs[5]  # seed 1, 5.8 Ns
    text = with_variant("{random_seed: 1, pushes: [{body: pelvis, start_s: 8.5, duration_s: 0.1, "
                        "force_W: [-57.99999999999999, 0.0, 0.0], p_BoBq_B: [0.1, 0.0, 0.0]}]}",
                        "hydraulic+estimator")
    expected = load_scenario(EXPERIMENTS_FILE, "single_support", text)
    actual = load_scenario(seeds.scenario_file, "single_support", run.scenario_text)
    assert yaml_dump_typed(actual) == yaml_dump_typed(expected)
    robust = load_sweep(SWEEPS / "robustness_map.yaml")
    assert len(robust.runs) == 3 * 7 * 32
    frictions = {r.columns["ground.friction_coefficient"] for r in robust.runs}
    assert frictions == {0.3, 0.5, 0.8}
    assert {r.columns["impulse_ns"] for r in robust.runs} == {9.5}
    assert len({r.columns["sample"] for r in robust.runs}) == 32
    scales = [v for r in robust.runs for k, v in r.columns.items()
              if k.startswith("model_error.link_mass_scale.")]
    assert len(scales) == 672 * len(link_names()) and 0.9 <= min(scales) < max(scales) <= 1.1


def test_push_noise_seed_sweep_is_the_seed_loop_push_table_pushes():
    """push_noise_seeds.yaml: the torso-front and torso-back-high 9.5 Ns pushes of the push table
    on the seed's loop with the encoders' joint velocities (the loop of the study it
    reproduces), noise seeds 1-8 x the EKF's stance-sole noise 0.01 / 0.001 (32 runs)."""
    push_table = import_push_table()
    sweep = load_sweep(SWEEPS / "push_noise_seeds.yaml")
    assert sorted((r.seed, r.columns["foot_velocity_noise"], r.columns["point"])
                  for r in sweep.runs) == sorted(
        (s, f, p) for s in range(1, 9) for f in ("0.01", "0.001")
        for p in ("torso front", "torso back, high"))
    assert_seed_loop_push_runs(
        sweep, sweep.runs, lambda labels: push_table.push_text(labels["point"], 9.5),
        lambda run: (f"random_seed: {run.seed}, estimator: {{joint_velocities: encoders, "
                     f"ekf: {{foot_velocity_noise: {run.columns['foot_velocity_noise']}}}}}"))


def test_push_table_noise_seed_sweep_is_the_seed_loop_push_table_over_seeds():
    """push_table_noise_seeds.yaml: examples/push_table.py's 28 pushes with push_recovery's
    own (PD) hierarchy on the seed's loop, each on noise seeds 1-8 (224 runs)."""
    push_table = import_push_table()
    sweep = load_sweep(SWEEPS / "push_table_noise_seeds.yaml")
    assert sorted((r.seed, r.columns["point"], r.columns["impulse_ns"]) for r in sweep.runs) == \
        sorted((s, p, j) for s in range(1, 9) for p in push_table.POINTS
               for j in push_table.IMPULSES_NS)
    # every push on one seed, and each seed on one push
    checked = [r for r in sweep.runs if r.seed == 3 or
               (r.columns["point"], r.columns["impulse_ns"]) == ("torso back, high", 9.5)]
    assert len(checked) == 28 + 7
    assert_seed_loop_push_runs(
        sweep, checked, lambda labels: push_table.push_text(labels["point"], labels["impulse_ns"]),
        lambda run: f"random_seed: {run.seed}")



# The capture planner's fields each run of planner_settings*.yaml changes, by its label.
PLANNER_SETTINGS = {"defaults": {}, "period_s 0.01": {"period_s": 0.01},
                    "knots 40 (1.6 s)": {"knots": 40},
                    "knots 40 x 0.03 s": {"knots": 40, "knot_interval_s": 0.03},
                    "cop_margin_m 0.003": {"cop_margin_m": 0.003},
                    "cop_margin_m 0": {"cop_margin_m": 0.0},
                    "posture weights 0.1": {"posture_weight": 0.1,
                                            "terminal_posture_weight": 0.1},
                    "posture_weight 10": {"posture_weight": 10.0},
                    "terminal_velocity_weight 100": {"terminal_velocity_weight": 100.0},
                    "velocity_weight 1": {"velocity_weight": 1.0},
                    "velocity_weight 0.01": {"velocity_weight": 0.01},
                    "acceleration_weight 1e-3": {"acceleration_weight": 1e-3}}


def test_planner_settings_sweep_changes_one_setting_at_each_push_of_the_study():
    """planner_settings.yaml: the ideal loop's torso-front and torso-back-high pushes at 10.5 Ns
    and the seed loop's at 9.5 Ns (examples/push_table.py's pushes; the seed's loop with the
    encoders' joint velocities, as when the study ran), each under push_recovery's
    planner and 11 variants of it (48 runs). Each run is push_recovery with its push, its loop,
    and the planner's fields its label names changed to the values it names, none other."""
    import dataclasses

    from pydrake.common.yaml import yaml_dump_typed

    push_table = import_push_table()
    sweep = load_sweep(SWEEPS / "planner_settings.yaml")
    cases = {"ideal, torso front 10.5 Ns": ("ideal", "torso front", 10.5),
             "ideal, torso back high 10.5 Ns": ("ideal", "torso back, high", 10.5),
             "seed, torso front 9.5 Ns": ("seed", "torso front", 9.5),
             "seed, torso back high 9.5 Ns": ("seed", "torso back, high", 9.5)}
    assert sorted((r.columns["case"], r.columns["planner"]) for r in sweep.runs) == \
        sorted((c, p) for c in cases for p in PLANNER_SETTINGS)
    for run in sweep.runs:
        loop, point, impulse = cases[run.columns["case"]]
        text = push_table.push_text(point, impulse)
        if loop == "seed":   # the seed's loop of the study: the encoders' joint velocities
            text = with_keys(with_variant(text, "seed"), "estimator: {joint_velocities: encoders}")
        expected = load_scenario(EXPERIMENTS_FILE, "push_recovery", text)
        actual = load_scenario(sweep.scenario_file, sweep.scenario_name, run.scenario_text)
        planner, default = actual.capture_planner, expected.capture_planner
        changed = {f.name: getattr(planner, f.name) for f in dataclasses.fields(default)
                   if getattr(planner, f.name) != getattr(default, f.name)}
        assert changed == PLANNER_SETTINGS[run.columns["planner"]], run.columns
        assert yaml_dump_typed(dataclasses.replace(actual, capture_planner=default)) == \
            yaml_dump_typed(expected), run.columns


def test_planner_settings_noise_seed_sweep_is_the_seed_loop_torso_front_push():
    """planner_settings_noise_seeds.yaml: the seed loop's torso-front 9.5 Ns push of the push
    table on noise seeds 1-8, under push_recovery's planner and the eight settings under which
    it stood on the table's draw (72 runs), each field for field."""
    push_table = import_push_table()
    sweep = load_sweep(SWEEPS / "planner_settings_noise_seeds.yaml")
    stood = ["defaults", "knots 40 (1.6 s)", "knots 40 x 0.03 s", "cop_margin_m 0.003",
             "cop_margin_m 0", "posture weights 0.1", "posture_weight 10",
             "terminal_velocity_weight 100", "velocity_weight 1"]
    assert sorted((r.seed, r.columns["planner"]) for r in sweep.runs) == \
        sorted((seed, p) for seed in range(1, 9) for p in stood)

    def keys(run):
        setting = PLANNER_SETTINGS[run.columns["planner"]]
        fields = "".join(f", {k}: {v!r}" for k, v in setting.items())
        return (f"random_seed: {run.seed}, estimator: {{joint_velocities: encoders}}, "
                f"capture_planner: {{enabled: true{fields}}}")

    assert_seed_loop_push_runs(sweep, sweep.runs,
                               lambda labels: push_table.push_text("torso front", 9.5), keys)

# --- Results and heat maps --------------------------------------------------------------------

def test_timing_entries_are_kept_apart_from_the_physics():
    """Clock measurements of a summary (tick and solve times, real-time factor, wall time) are
    timing; the rest (fell, excursions, slacks, replans) is physics, which `compare` checks."""
    for name in ("tick_ms_median", "levels.0.solve_ms_max", "tick_split_ms_median.cascade",
                 "capture_planner.solve_ms_p99", "realtime_factor", "wall_time_s"):
        assert is_timing(name), name
    for name in ("fell", "pushes.0.com_excursion_m", "levels.0.max_slack",
                 "capture_planner.replans", "max_torque_jump_nm", "torque_jumps.0.time_s"):
        assert not is_timing(name), name
    rows = [{"run": 0, "fell": False, "wall_time_s": 1.0, "timing.tick_ms_max": 3.0}]
    other = [{"run": 0, "fell": False, "wall_time_s": 9.0, "timing.tick_ms_max": 1.0}]
    assert compare(rows, other) == []
    assert physics_columns(rows[0]) == ["run", "fell"]
    assert compare(rows, [{"run": 0, "fell": True}]) == ["run 0: fell False != True"]
    assert compare(rows, []) == ["run 0: only in the first"]


def test_heat_map_gives_survival_per_cell(tmp_path):
    """Over synthetic results: a cell's survival is the fraction of its finished runs that did
    not fall; runs with an error are counted apart; numbers are sorted, labels keep the run
    order; the PNG and the cells' JSON are written; a column not in the results is named."""
    rows = []
    for k, (point, friction, fell, error) in enumerate([
            ("front", 0.8, False, ""), ("front", 0.8, True, ""), ("back", 0.8, False, ""),
            ("front", 0.3, True, ""), ("back", 0.3, False, "boom"), ("back", 0.3, False, "")]):
        rows.append({"run": k, "point": point, "ground.friction_coefficient": friction,
                     "fell": fell, "pushes.0.com_excursion_m": 0.01 * (k + 1), "error": error})
    heat = heat_map(rows, "point", "ground.friction_coefficient")
    assert heat.x_values == ["front", "back"] and heat.y_values == [0.3, 0.8]
    assert heat.cell("front", 0.8).value == 0.5 and heat.cell("front", 0.8).runs == 2
    assert heat.cell("back", 0.3).value == 1.0 and heat.cell("back", 0.3).errors == 1
    assert heat.cell("front", 0.3).value == 0.0
    assert heat_map(rows, "point", "ground.friction_coefficient", "pushes.0.com_excursion_m",
                    "max").cell("front", 0.8).value == pytest.approx(0.02, abs=1e-15)
    csv = tmp_path / "results.csv"
    csv.write_text("run,point,ground.friction_coefficient,fell,error\n"
                   + "".join(f"{r['run']},{r['point']},{r['ground.friction_coefficient']},"
                             f"{r['fell']},{r['error']}\n" for r in rows))
    _, png, cells = write_heat_map(csv, "point", "ground.friction_coefficient")
    assert png == tmp_path / "map_fell_point_ground.friction_coefficient.png"
    assert png.stat().st_size > 1000
    assert json.loads(cells.read_text())["cells"][0] == {
        "x": "front", "y": 0.3, "value": 0.0, "runs": 1, "errors": 0}
    with pytest.raises(SweepError, match="--x 'pt' is not a column"):
        heat_map(rows, "pt", "point")


# --- Runs -------------------------------------------------------------------------------------

def cli(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "drake_hid.cli", *args], env=ENV,
                          capture_output=True, text=True, timeout=300, **kwargs)


def test_serial_run_records_every_run_and_the_error(small):
    """The serial reference: 6 rows in run order, each with its columns, seed and summary; the
    two bad-bench runs are rows with their error (not a lost sweep); the CSV's physics columns
    come before `error`, the execution's after it."""
    path, rows, outcome = small
    assert [row["run"] for row in rows] == list(range(6))
    assert outcome.errors == 2 and outcome.ran == 6
    bad = [row for row in rows if row["push"] == "bad bench"]
    assert len(bad) == 2 and all("joints ['NOPE'] are not in the robot model" in row["error"]
                                 for row in bad)
    good = [row for row in rows if row["push"] != "bad bench"]
    assert all(row["fell"] is False and row["error"] is None and row["seed"] == 0
               for row in good)
    columns = list(rows[0])
    assert columns.index("error") < columns.index("wall_time_s")
    assert all(c in ("wall_time_s", "worker") or c.startswith("timing.")
               for c in columns[columns.index("error") + 1:])
    record = read_records(path.parent / "serial")[4]
    assert record["summary"]["pushes"][0]["impulse_ns"] == pytest.approx(6.0)


def test_local_cluster_gives_the_serial_rows(small, tmp_path):
    """`drake-hid sweep` on its default LocalCluster (2 workers here: one per core) writes the
    serial run's rows figure for figure (every column but wall time, worker and timing.*),
    runs on both workers, exits 1 because two runs raised, and prints the dashboard's state."""
    path, reference, _ = small
    result = cli("sweep", str(path), "--out", str(tmp_path / "dask"), "--workers", "2")
    assert result.returncode == 1, result.stderr
    assert "Dask: LocalCluster, 2 workers" in result.stdout
    assert "Dask dashboard:" in result.stdout
    rows = read_csv(tmp_path / "dask" / "results.csv")
    assert compare(reference, rows) == []
    assert len({row["worker"] for row in rows}) == 2


def test_a_sweep_of_one_run_needs_no_setup(tmp_path):
    """From Python, with nothing but the sweep file: one run, a LocalCluster started and shut
    down for it, one row."""
    path = write(tmp_path, f"scenario: {{file: {SCENARIOS}, name: momentum_balance}}\n"
                           f"grid: {{duration_s: [0.05]}}\n")
    outcome = run_sweep(load_sweep(path), tmp_path / "out", progress=False)
    assert outcome.ran == 1 and outcome.errors == 0
    assert read_csv(tmp_path / "out" / "results.csv")[0]["duration_s"] == pytest.approx(0.05)


def test_local_workers_keep_glibcs_trim_threshold_and_one_blas_thread():
    """The LocalCluster's worker processes run without Dask's MALLOC_TRIM_THRESHOLD_ (which
    makes a run fault its pages in again every tick, `runner.LOCAL_WORKER_ENVIRON`) and with
    its one-thread OpenMP and BLAS settings; the caller's Dask config is as it was. (The
    nanny writes its variables into this process's environment too: read it before.)"""
    ours = os.environ.get("MALLOC_TRIM_THRESHOLD_")
    client, cluster = start_client(None, 1)
    try:
        environs = client.run(lambda: {name: os.environ.get(name) for name in
                                       ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS",
                                        "OPENBLAS_NUM_THREADS")})
    finally:
        client.close()
        cluster.close()
    assert len(environs) == 1
    for environ in environs.values():
        assert environ == {"MALLOC_TRIM_THRESHOLD_": ours,
                           "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    assert dask.config.get("distributed.nanny.pre-spawn-environ")["MALLOC_TRIM_THRESHOLD_"] \
        == 65536


def _kill_group(process):
    """Ends a process this test started, and its children (its own session), by its id."""
    if process.poll() is None:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    process.wait(timeout=30)


def test_cluster_with_a_worker_killed_mid_sweep(small, tmp_path):
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1 (separate processes, no
    nanny), the sweep through --scheduler, and one worker killed while it runs a run: the run
    is done again on the other worker, and the results hold every run exactly once with the
    serial run's figures."""
    from distributed import Client

    path, reference, _ = small
    scheduler_file = tmp_path / "scheduler.json"
    processes = []

    def start(*args):
        process = subprocess.Popen(["dask", *args], env=ENV, cwd=tmp_path,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                   start_new_session=True)
        processes.append(process)
        return process

    client = None
    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(scheduler_file))
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [start("worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                         "--no-nanny", "--no-dashboard", "--local-directory", str(tmp_path))
                   for _ in range(2)]
        client = Client(address, timeout="30s")
        client.wait_for_workers(2, timeout=60)
        pids = client.run(os.getpid)  # worker address -> its process id
        sweep = subprocess.Popen(
            [sys.executable, "-m", "drake_hid.cli", "sweep", str(path), "--out",
             str(tmp_path / "cluster"), "--scheduler", address], env=ENV,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        processes.append(sweep)
        # Kill a worker while it runs a run that can finish (not a bad bench, which ends at
        # once), after a run has finished so that the runs are under way.
        victim, key = None, None
        deadline = time.monotonic() + 240
        while victim is None and time.monotonic() < deadline:
            time.sleep(0.2)
            for address_of, keys in client.processing().items():
                pid = pids[address_of]
                running = [k for k in keys if int(k.split("-")[3]) % 3 != 2]
                if running and (tmp_path / "cluster" / "results.json").is_file():
                    # `dask worker` may run the worker in a child: the one in our session.
                    assert os.getpgid(pid) in [w.pid for w in workers]
                    victim, key = pid, running[0]
                    break
        assert victim is not None, "no worker was seen running a run"
        os.kill(victim, signal.SIGKILL)
        output, _ = sweep.communicate(timeout=300)
        assert sweep.returncode == 1, output  # the two bad runs
        records = read_records(tmp_path / "cluster")
        assert [r["run"] for r in records] == list(range(6))
        killed_run = int(key.split("-")[3])
        assert not records[killed_run]["worker"].endswith(f":{victim}")
        assert compare(reference, read_csv(tmp_path / "cluster" / "results.csv")) == []
    finally:
        if client is not None:
            client.close()
        for process in reversed(processes):
            _kill_group(process)


def test_an_interrupted_sweep_resumes_without_running_a_run_twice(small, tmp_path):
    """A sweep stopped by SIGINT (Ctrl-C) after its first rows are written exits 130 and keeps
    them; the same command again runs only the others (it says how many it skips), leaves the
    first rows as they were (same worker and wall time), and ends with the serial figures. A
    third time runs nothing."""
    path, reference, _ = small
    out = tmp_path / "resumed"
    command = [sys.executable, "-m", "drake_hid.cli", "sweep", str(path), "--out", str(out),
               "--workers", "2"]
    first = subprocess.Popen(command, env=ENV, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            time.sleep(0.2)
            try:
                if len(read_records(out)) >= 1:
                    break
            except SweepError:
                pass
        first.send_signal(signal.SIGINT)
        output, _ = first.communicate(timeout=120)
    finally:
        _kill_group(first)
    assert first.returncode == 130, output
    assert "interrupted:" in output
    kept = read_records(out)
    assert 1 <= len(kept) < 6, "the sweep ended before it could be interrupted"
    second = cli("sweep", str(path), "--out", str(out), "--workers", "2")
    assert second.returncode == 1, second.stderr
    assert f"6 runs, {len(kept)} already in {out}; running {6 - len(kept)}" in second.stdout
    records = read_records(out)
    assert [r["run"] for r in records] == list(range(6))
    for before in kept:
        after = records[before["run"]]
        assert (after["worker"], after["wall_time_s"]) == (before["worker"],
                                                           before["wall_time_s"])
    assert compare(reference, read_csv(out / "results.csv")) == []
    third = cli("sweep", str(path), "--out", str(out), "--serial")
    assert "6 runs, 6 already in" in third.stdout and "running 0" in third.stdout


def test_results_of_another_sweep_are_not_mixed_in(small, tmp_path):
    """A results directory holds one sweep: giving it to a sweep whose run 0 differs is an
    error naming the run, before anything runs."""
    path, _, _ = small
    other = write(tmp_path, path.read_text().replace("duration_s: 0.5", "duration_s: 0.4"))
    with pytest.raises(SweepError, match="holds a run 0 that is not this sweep's run 0"):
        run_sweep(load_sweep(other), path.parent / "serial", serial=True, progress=False)


def test_results_from_before_a_default_changed_are_not_passed_off_as_this_runs(small,
                                                                              monkeypatch):
    """A run's key covers the scenario its texts resolve to, the code's defaults included: with
    the same sweep file and results, a default changed in code (here the ideal loop's delay)
    makes the old results another sweep's, an error naming the run, before anything runs."""
    from drake_hid.sim import scenario as scenario_module

    path, _, _ = small
    before = [run.key for run in load_sweep(path).runs]
    monkeypatch.setitem(scenario_module.LOOPS, "ideal", {"delay_ticks": 1})
    after = load_sweep(path)
    assert load_scenario(after.scenario_file, after.scenario_name,
                         after.runs[0].scenario_text).delay_ticks == 1
    assert all(a != b for a, b in zip(before, (run.key for run in after.runs)))
    with pytest.raises(SweepError, match="holds a run 0 that is not this sweep's run 0 .*a "
                                         "default of the code"):
        run_sweep(after, path.parent / "serial", serial=True, progress=False)


def test_a_tagged_member_merges_on_its_tag_and_another_tag_replaces_it(tmp_path):
    """Overrides of a tagged union's member on the same tag merge field by field, as pydrake
    merges a second override text (the base text's substeps stay beside an axis's velocity
    compensation and another axis's pressure scaling); another tag replaces the member; two
    axes giving one key different tags is an error naming both."""
    from drake_hid.actuators.hydraulic import Hydraulic
    from drake_hid.sim.scenario import Ideal

    path = write(tmp_path, f"""
scenario: {{file: {SCENARIOS}, name: momentum_balance,
            scenario_text: "{{duration_s: 0.5, actuator: !Hydraulic {{substeps: 2}}}}"}}
grid:
  compensation:
    off: {{actuator: !Hydraulic {{velocity_compensation: false}}}}
    ideal: {{actuator: !Ideal {{}}}}
  scaling:
    scaled: {{actuator: !Hydraulic {{pressure_scaled_compensation: true}}}}
""")
    with pytest.raises(SweepError, match="both set actuator"):
        load_sweep(path)
    path.write_text(path.read_text().replace("    ideal: {actuator: !Ideal {}}\n", ""))
    run = load_sweep(path).runs[0]
    scenario = load_scenario(SCENARIOS, "momentum_balance", run.scenario_text)
    assert scenario.actuator == Hydraulic(substeps=2, velocity_compensation=False,
                                          pressure_scaled_compensation=True)
    path.write_text(path.read_text().replace(
        "    off: {actuator: !Hydraulic {velocity_compensation: false}}\n",
        "    ideal: {actuator: !Ideal {}}\n").replace(
        "    scaled: {actuator: !Hydraulic {pressure_scaled_compensation: true}}\n",
        "    none: {}\n"))
    run = load_sweep(path).runs[0]
    assert load_scenario(SCENARIOS, "momentum_balance", run.scenario_text).actuator == Ideal()


def test_a_field_path_into_a_tagged_union_follows_the_scenarios_member(tmp_path):
    """`actuator.substeps` as a grid key sets the field of the member the base scenario chose,
    with its tag, so that it merges with that member (the seed loop's gains file and pressure
    scaling stay); where the chosen member has no such field the error names the member."""
    from drake_hid.actuators.hydraulic import Hydraulic

    path = write(tmp_path, f"""
scenario: {{file: {SCENARIOS}, name: momentum_balance,
            scenario_text: "{{duration_s: 0.5, loop: seed}}"}}
grid:
  actuator.substeps: [1, 3]
  controller.period_s: [0.001]
""")
    sweep = load_sweep(path)
    seed = load_scenario(SCENARIOS, "momentum_balance", "{loop: seed}").actuator
    for run, substeps in zip(sweep.runs, (1, 3), strict=True):
        assert run.columns["actuator.substeps"] == substeps
        actuator = load_scenario(SCENARIOS, "momentum_balance", run.scenario_text).actuator
        assert isinstance(actuator, Hydraulic) and actuator.substeps == substeps
        assert (actuator.gains_file, actuator.pressure_scaled_compensation) == (
            seed.gains_file, seed.pressure_scaled_compensation)
    path.write_text(path.read_text().replace("loop: seed", "loop: ideal"))
    with pytest.raises(SweepError, match=r"'actuator.substeps' is not a field of actuator "
                                         r"\(!Ideal, the scenario's member\)"):
        load_sweep(path)


def test_push_table_from_results_refuses_another_loop(tmp_path, monkeypatch, capsys):
    """`push_table.py --results DIR` on runs of the seed's loop without `--variant seed` (or of
    the upright stance without `--stance upright`) stops before writing anything, naming the
    runs' loop and the option to pass: the table's name and text would say the ideal loop."""
    push_table = import_push_table()
    record = {"run": 0, "columns": {"feedback": "pd", "point": "torso front", "impulse_ns": 2.5},
              "scenario_text": with_variant(push_table.push_text("torso front", 2.5), "seed")}
    results = tmp_path / "runs"
    results.mkdir()
    (results / "results.json").write_text(json.dumps({"runs": [record]}))
    table = tmp_path / "table.md"
    for extra, words in (([], ["--variant seed", "not --variant ideal"]),
                         (["--variant", "seed", "--stance", "upright"],
                          ["--stance leaning", "not --stance upright"])):
        monkeypatch.setattr(sys, "argv", [
            "push_table.py", "--no-meshcat", "--results", str(results), "--table", str(table),
            "--out", str(tmp_path), *extra])
        with pytest.raises(SystemExit):
            push_table.main()
        message = capsys.readouterr().err
        for word in words:
            assert word in message, message
    assert not table.exists() and not list(tmp_path.glob("*.json"))
