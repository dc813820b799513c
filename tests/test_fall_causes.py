"""examples/fall_causes.py's swaps are scenarios the loader accepts, each changing what it names
(checked on the built scenarios, before anything runs)."""

import pathlib
import sys

from drake_hid import sweep
from drake_hid.sim import experiments
from drake_hid.sim.scenario import load_scenario

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "examples"))
import fall_causes  # noqa: E402


def test_every_swap_is_a_valid_scenario_that_changes_its_part():
    runs = sweep.sweep_from_data(fall_causes.sweep_data([("torso back, high", 9.5)]),
                                 source="fall_causes", directory=experiments.DIAGRAMS_DIR)
    scenarios = {run.columns["swap"]: load_scenario(runs.scenario_file, runs.scenario_name,
                                                    run.scenario_text)
                 for run in runs.runs}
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
    assert scenarios["delay 0"].delay_ticks == 0
