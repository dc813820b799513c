"""`diagram.SetRandomContext` draws new sensor noise; `SetDefaultContext` gives back the noise of
the sensors' seeds (`drake_hid.sensors.add_noise_seed`)."""

import pathlib

import numpy as np
import pytest
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from drake_hid.sensors import ImuConfig
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"
DURATION_S = 0.1
# The sensors on, the controller on the true state: the robot moves the same whatever the
# noise, so two runs' readings differ by their noise alone.
TRUE_STATE = "{duration_s: 0.1, sensors: {enabled: true}}"
SEED_LOOP = "{duration_s: 0.1, loop: seed}"


def _run(built, prepare):
    """Simulates DURATION_S from a Context that `prepare(diagram, context)` set up; returns
    {logger name: its data}."""
    diagram = built.diagram
    context = diagram.CreateDefaultContext()
    prepare(diagram, context)
    Simulator(diagram, context).AdvanceTo(DURATION_S)
    loggers = {"state": built.state_logger, **built.extras["sensor_loggers"]}
    return {name: logger.FindLog(context).data().copy() for name, logger in loggers.items()}


def _default(diagram, context):
    pass


def _random(seed):
    def prepare(diagram, context):
        diagram.SetRandomContext(context, RandomGenerator(seed))
    return prepare


def _random_then_default(diagram, context):
    diagram.SetRandomContext(context, RandomGenerator(11))
    diagram.SetDefaultContext(context)


@pytest.fixture(scope="module")
def true_state_runs():
    built = build_diagram(load_scenario(SCENARIOS, "momentum_balance", TRUE_STATE))
    return {"default": _run(built, _default), "default again": _run(built, _default),
            "random 1": _run(built, _random(1)), "random 1 again": _run(built, _random(1)),
            "random 2": _run(built, _random(2)),
            "random, then default": _run(built, _random_then_default)}


def test_a_default_context_keeps_the_sensors_seeds(true_state_runs):
    """Default Contexts, and a Context set random then back to default, give one run (atol 0)."""
    runs = true_state_runs
    for name in ("default again", "random, then default"):
        for signal, data in runs[name].items():
            np.testing.assert_array_equal(data, runs["default"][signal], err_msg=name + signal)


def test_set_random_context_draws_new_noise_in_every_sensor(true_state_runs):
    """The same generator seed gives the same noise (atol 0); another seed, or none, other noise
    in every sensor's log; the plant's state is the same in all (the controller reads it)."""
    runs = true_state_runs
    for signal, data in runs["random 1"].items():
        np.testing.assert_array_equal(runs["random 1 again"][signal], data, err_msg=signal)
        if signal == "state":
            np.testing.assert_array_equal(runs["default"][signal], data)
            continue
        for other in ("default", "random 2"):
            assert not np.array_equal(runs[other][signal], data), (signal, other)


def test_new_noise_has_the_configured_spread(true_state_runs):
    """The gyro readings of two realizations differ by two independent draws of its white
    noise (bias and motion are the same): their difference's spread is sqrt(2) times
    `gyro_noise_std`, within 15 % over 3 axes x 100 samples (the estimate's relative standard
    error there is about 4 %)."""
    runs = true_state_runs
    difference = (runs["random 1"]["imu_angular_velocity"]
                  - runs["default"]["imu_angular_velocity"])[:, 1:]
    assert difference.size >= 300
    spread = np.std(difference) / np.sqrt(2.0)
    expected = ImuConfig().gyro_noise_std
    assert abs(spread / expected - 1.0) < 0.15, (spread, expected)


def test_set_random_context_is_reproducible_on_the_seed_loop():
    """On the robot's loop (the EKF on the sensors) the noise reaches the robot: a random Context
    moves it differently from the default one, and the same generator seed gives the same run
    (atol 0)."""
    built = build_diagram(load_scenario(SCENARIOS, "momentum_balance", SEED_LOOP))
    first, again = _run(built, _random(5)), _run(built, _random(5))
    for signal, data in first.items():
        np.testing.assert_array_equal(again[signal], data, err_msg=signal)
    default = _run(built, _default)
    assert not np.array_equal(default["state"], first["state"])
