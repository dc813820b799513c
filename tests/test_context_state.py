"""Two Contexts of one Diagram simulate independently: every piece of state that changes a
run lives in the Context (the controller's held torques, failed ticks, CoM error integral and
warm starts; the sensors' noise generators; the estimator's and the loop delay's memory)."""

import pathlib

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"

# A push early enough for a short run (the cascade needs QPs, and so warm starts, around it).
PUSH = ("pushes: [{body: pelvis, start_s: 0.15, duration_s: 0.1, force_W: [80.0, 0.0, 0.0]}], "
        "duration_s: 0.4")
CASES = {
    "ideal": "{" + PUSH + "}",
    "seed_loop": "{" + PUSH + ", loop: seed}",
}
# The second Context starts with the pelvis moving sideways [m/s]: a different run.
KICK = 0.15
STEP_S = 0.0035


def _discrete_state(built, context) -> np.ndarray:
    """Every system's discrete state in the Diagram's Context, concatenated, but the
    controller's diagnostics (they hold wall-clock timings; `_record` compares the rest)."""
    parts = []
    for system in built.diagram.GetSystems():
        values = system.GetMyContextFromRoot(context).get_discrete_state()
        for i in range(values.num_groups()):
            vector = values.get_vector(i).CopyToVector()
            if system is built.controller:
                keep = np.ones(vector.size, dtype=bool)
                keep[built.controller.diagnostics_state_slice()] = False
                vector = vector[keep]
            parts.append(vector)
    return np.concatenate(parts)


def _start(built, context, kick):
    """Sets the plant's initial state into `context` (the pelvis's y velocity raised by
    `kick`) and returns an initialised Simulator on it."""
    simulator = Simulator(built.diagram, context)
    plant = built.plant
    x0 = built.initial_state.copy()
    # Floating base velocities [w (3); v (3); ...] follow the nq positions.
    x0[plant.num_positions() + 4] += kick
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), x0)
    simulator.Initialize()
    return simulator


def _record(built, context):
    """The run's logs, without the diagnostics' wall-clock timings."""
    controller = built.controller
    lay = controller.diagnostics_layout
    keep = np.ones(lay.size, bool)
    keep[lay.timing] = False
    for k in range(lay.num_levels):
        keep[lay.level(k, "solve_time")] = False
    record = {}
    for name, logger in [("state", built.state_logger), ("actuation", built.actuation_logger),
                         ("diagnostics", built.diagnostics_logger),
                         *built.extras.get("sensor_loggers", {}).items()]:
        log = logger.FindLog(context)
        record[name] = (log.sample_times().copy(), log.data().copy())
    times, data = record["diagnostics"]
    record["diagnostics"] = (times, data[keep])
    record["final"] = (np.array([context.get_time()]), _discrete_state(built, context))
    return record


@pytest.mark.parametrize("case", sorted(CASES))
def test_two_contexts_interleaved_give_each_ones_solo_run(case):
    """Two Contexts of one Diagram (different initial states), advanced in turn by 3.5 ms
    steps, each end with exactly (atol 0) the logs and discrete state of its solo run: with
    the ideal loop and with the seed's loop (hydraulic actuators, noisy sensors, estimator,
    delay)."""
    scenario = load_scenario(SCENARIOS, "push_recovery", CASES[case])
    built = build_diagram(scenario)
    duration = scenario.duration_s
    solo = []
    for kick in (0.0, KICK):
        context = built.diagram.CreateDefaultContext()
        _start(built, context, kick).AdvanceTo(duration)
        solo.append(_record(built, context))
    contexts = [built.diagram.CreateDefaultContext() for _ in range(2)]
    simulators = [_start(built, context, kick) for context, kick in zip(contexts, (0.0, KICK))]
    t = 0.0
    while t < duration:
        t = min(t + STEP_S, duration)
        for simulator in simulators:
            simulator.AdvanceTo(t)
    # The two runs differ (else the test would prove nothing) ...
    assert not np.array_equal(solo[0]["state"][1], solo[1]["state"][1])
    assert solo[0]["diagnostics"][1].size and np.max(solo[0]["diagnostics"][1]) > 0
    # ... and each interleaved one is its solo run, bit for bit.
    for context, expected in zip(contexts, solo):
        got = _record(built, context)
        assert got.keys() == expected.keys()
        for name in expected:
            for got_array, expected_array in zip(got[name], expected[name]):
                np.testing.assert_array_equal(got_array, expected_array, err_msg=name)
