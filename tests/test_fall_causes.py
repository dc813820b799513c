"""examples/fall_causes.py's swaps are scenarios the loader accepts, each changing what it names
(checked on the built scenarios, before anything runs), and its misses read their figures from
the runs' summaries."""

import pathlib
import sys

import numpy as np
import pytest

from drake_hid import sweep
from drake_hid.sensors.estimator import STATE_PARTS
from drake_hid.sim import experiments
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "examples"))
import fall_causes  # noqa: E402


def swapped_scenarios(data):
    """The sweep of `data` and its runs' scenarios by their swap."""
    runs = sweep.sweep_from_data(data, source="fall_causes", directory=experiments.DIAGRAMS_DIR)
    return runs, {run.columns["swap"]: load_scenario(runs.scenario_file, runs.scenario_name,
                                                     run.scenario_text)
                  for run in runs.runs}


def test_every_swap_is_a_valid_scenario_that_changes_its_part():
    _, scenarios = swapped_scenarios(fall_causes.sweep_data([("torso back, high", 9.5)]))
    assert list(scenarios) == list(fall_causes.SWAPS)
    seed = scenarios["seed loop"]
    assert seed.sensors.enabled and seed.estimator.enabled and seed.delay_ticks == 1
    assert seed.sensors.joints.velocity_filter_frequency == 50.0
    assert seed.sensors.joints.position_noise_std > 0
    unfiltered = scenarios["noise off, velocity unfiltered"]
    assert unfiltered.sensors.joints.velocity_filter_frequency == 0.0
    assert unfiltered.sensors.joints.position_noise_std == 0.0
    assert unfiltered.sensors.imu.gyro_noise_std == 0.0
    assert scenarios["noise off"].sensors.joints.velocity_filter_frequency == 50.0
    assert not scenarios["state true"].estimator.enabled
    for part in STATE_PARTS:
        swapped = scenarios[f"{part.replace('_', ' ')} true"]
        assert swapped.estimator.enabled and swapped.estimator.true_state_parts == [part]
        assert swapped.sensors.enabled and swapped.delay_ticks == 1
    assert seed.estimator.true_state_parts == []
    assert seed.estimator.joint_velocities == "stance"
    assert scenarios["joint velocities encoders"].estimator.joint_velocities == "encoders"
    assert scenarios["delay 0"].delay_ticks == 0


@pytest.mark.parametrize("name", list(fall_causes.MISSES))
def test_each_miss_is_its_scenario_on_the_seed_loop_with_every_swap(name):
    file_name, scenario_name, *_ = fall_causes.MISSES[name]
    runs, scenarios = swapped_scenarios(fall_causes.miss_sweep_data(name))
    assert runs.scenario_name == scenario_name
    assert list(scenarios) == list(fall_causes.SWAPS)
    seed = scenarios["seed loop"]
    assert seed.sensors.enabled and seed.estimator.enabled and seed.delay_ticks == 1
    assert not scenarios["state true"].estimator.enabled
    assert not scenarios["ideal loop"].estimator.enabled
    assert type(scenarios["actuator ideal"].actuator).__name__ == "Ideal"
    assert type(seed.actuator).__name__ == "Hydraulic"
    # the miss's own overrides arrive in every swap (single support's 5 Ns hip push)
    for scenario in scenarios.values():
        assert [(p.body, p.start_s) for p in scenario.pushes] == \
            [(p.body, p.start_s) for p in seed.pushes]
    if scenario_name == "single_support":
        assert [(p.body, p.start_s) for p in seed.pushes] == [("pelvis", 8.5)]


def test_the_draws_are_each_standing_swap_on_the_noise_seeds():
    """--draws: a run per standing swap and noise seed 1..N, each the swap's scenario with its
    push and that seed."""
    standing = [("torso front", 9.5, "joint velocities true"),
                ("torso back, high", 9.5, "actuator ideal")]
    runs = sweep.sweep_from_data(fall_causes.draws_sweep_data(standing, 3),
                                 source="fall_causes", directory=experiments.DIAGRAMS_DIR)
    assert len(runs.runs) == 6
    pushes = {point: load_scenario(runs.scenario_file, runs.scenario_name,
                                   fall_causes.push_text(point, 9.5)).pushes
              for point, _, _ in standing}
    seeds = {}
    for run in runs.runs:
        scenario = load_scenario(runs.scenario_file, runs.scenario_name, run.scenario_text)
        point, swap = run.columns["point"], run.columns["swap"]
        seeds.setdefault(swap, []).append(scenario.random_seed)
        assert scenario.pushes == pushes[point]
        assert scenario.sensors.enabled and scenario.delay_ticks == 1
        if swap == "joint velocities true":
            assert scenario.estimator.true_state_parts == ["joint_velocities"]
            assert type(scenario.actuator).__name__ == "Hydraulic"
        else:
            assert scenario.estimator.true_state_parts == []
            assert type(scenario.actuator).__name__ == "Ideal"
    assert {swap: sorted(s) for swap, s in seeds.items()} == {
        "joint velocities true": [1, 2, 3], "actuator ideal": [1, 2, 3]}


def test_a_miss_cell_says_fell_over_bound_missing_and_raised():
    """miss_cell and miss_text on records of each kind (the bound of the reach: 1 mm)."""
    name = "full_stack_25dof_reach CoM error max"

    def text(summary=None, error=None):
        cell = fall_causes.miss_cell(name, {"error": error, "summary": summary})
        return cell, fall_causes.miss_text(cell, "mm", 1e3)

    assert text({"fell": False, "com_error_max_m": 0.8e-3}) == (
        {"fell": False, "value": 0.8e-3, "met": True}, "0.80 mm")
    assert text({"fell": False, "com_error_max_m": 1.2e-3})[1] == "**1.20 mm**"
    assert text({"fell": True, "com_error_max_m": 0.5e-3}) == (
        {"fell": True, "value": 0.5e-3, "met": False}, "**fall**")
    cell, shown = text({"fell": False})
    assert not cell["met"] and shown == "no com_error_max_m"
    assert text(error="RuntimeError: boom") == ({"error": "RuntimeError: boom"}, "raised")


@pytest.mark.parametrize("name, duration_s", [
    ("full_stack_25dof_reach CoM error max", 0.3),
    # past the lift-off at 5 s, the first contact switch
    ("single_support 5 Ns commanded torque jump", 5.05)])
def test_a_miss_reads_its_figure_from_the_run_summary(name, duration_s):
    """The figure a miss reports is the run's, on its bound: a short run of the ideal-loop swap."""
    runs = sweep.sweep_from_data(fall_causes.miss_sweep_data(name), source="miss_causes",
                                 directory=experiments.DIAGRAMS_DIR)
    run = next(r for r in runs.runs if r.columns["swap"] == "ideal loop")
    scenario = load_scenario(runs.scenario_file, runs.scenario_name, run.scenario_text)
    summary = run_scenario(scenario, duration_s=duration_s).summary
    cell = fall_causes.miss_cell(name, {"error": None, "summary": summary})
    *_, key, bound, unit, scale = fall_causes.MISSES[name]
    assert cell["value"] == summary[key] and np.isfinite(cell["value"])
    assert cell["met"] == (not summary["fell"] and summary[key] <= bound)
    assert fall_causes.miss_text(cell, unit, scale).startswith(
        f"{scale * summary[key]:.2f} {unit}" if cell["met"] else "**")
