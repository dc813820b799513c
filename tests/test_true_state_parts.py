"""`estimator.true_state_parts`: the controller's state with chosen parts of it the plant's
(examples/fall_causes.py's part swaps). The parts are copies: checked entry by entry against
the plant's state and the estimator's output (atol 0), and with every part the plant's, the run
is the run without the estimator (every commanded torque bitwise)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.errors import ScenarioError
from drake_hid.sim import experiments
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

SCENARIOS = experiments.DIAGRAMS_DIR / "scenarios.yaml"
ALL = "[base_pose, base_velocity, joint_positions, joint_velocities]"


def seed_loop(text=""):
    return load_scenario(SCENARIOS, "momentum_balance",
                         "{loop: seed, duration_s: 0.2" + (", " + text if text else "") + "}")


def test_each_part_is_the_plants_and_the_rest_the_estimate():
    scenario = seed_loop("estimator: {true_state_parts: [base_velocity, joint_positions]}")
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(0.05)   # a moving, noisy estimate, not the initial state
    root = simulator.get_context()
    diagram = built.diagram
    joined = diagram.GetSubsystemByName("controller_state_parts")
    estimator = built.extras["estimator"]
    mixed = joined.get_output_port().Eval(joined.GetMyContextFromRoot(root))
    estimate = estimator.GetOutputPort("estimated_state").Eval(
        estimator.GetMyContextFromRoot(root))
    plant = built.plant
    true = plant.get_state_output_port().Eval(plant.GetMyContextFromRoot(root))
    nq = plant.num_positions()
    from_plant = np.zeros(len(true), dtype=bool)
    from_plant[nq:nq + 6] = True            # base_velocity
    from_plant[7:nq] = True                 # joint_positions
    np.testing.assert_array_equal(mixed[from_plant], true[from_plant])
    np.testing.assert_array_equal(mixed[~from_plant], estimate[~from_plant])
    # the estimate differs from the truth here, so the check above could fail
    assert np.max(np.abs(estimate - true)) > 1e-6


def test_every_part_true_is_the_run_without_the_estimator():
    every = run_scenario(seed_loop("estimator: {true_state_parts: %s}" % ALL))
    plain = run_scenario(seed_loop("estimator: {enabled: false}"))
    np.testing.assert_array_equal(every.logs["actuation"], plain.logs["actuation"])
    assert len(every.logs["actuation"]) > 150


@pytest.mark.parametrize("text, message", [
    ("estimator: {true_state_parts: [joint_speeds]}",
     r"estimator.true_state_parts\[0\] must be one of 'base_pose', 'base_velocity', "
     r"'joint_positions', 'joint_velocities', got 'joint_speeds'"),
    ("estimator: {true_state_parts: [base_pose, base_pose]}",
     r"estimator.true_state_parts\[1\] 'base_pose' is listed twice"),
    ("estimator: {true_state_parts: base_pose}",
     r"estimator.true_state_parts must be a list, got 'base_pose'"),
    ("estimator: {enabled: false, true_state_parts: [base_pose]}",
     r"estimator.true_state_parts \['base_pose'\] needs estimator.enabled: true"),
])
def test_bad_parts_are_named_before_anything_runs(text, message):
    with pytest.raises(ScenarioError, match=message):
        seed_loop(text)
