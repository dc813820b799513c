"""When the controller's tick reads the plant, and when its torques act: pinned against the
plant's own states, for both of Drake's plant output modes (`plant.use_sampled_output_ports`)."""

import numpy as np
import pytest
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import EventStatus

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario


def ticks_and_states(sampled: bool, duration=0.006):
    """Runs momentum_balance; returns [(tick time, state it read, torques it returned)] and the
    plant's state after every step {time: [q; v]}."""
    scenario = load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                             f"{{plant: {{use_sampled_output_ports: {str(sampled).lower()}}}}}")
    built = build_diagram(scenario)
    controller, plant = built.controller, built.plant
    ticks, compute = [], controller.compute
    simulator = Simulator(built.diagram)

    def spy(x, refs):
        torques, diagnostics = compute(x, refs)
        ticks.append((simulator.get_context().get_time(), x.copy(), torques.copy()))
        return torques, diagnostics

    controller.compute = spy
    root = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(root), built.initial_state)
    states = {}

    def monitor(context):
        states[round(context.get_time(), 6)] = plant.GetPositionsAndVelocities(
            plant.GetMyContextFromRoot(context)).copy()
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return ticks, states, built


@pytest.mark.parametrize("sampled, lead_s", [(True, 1e-3), (False, 0.0)])
def test_the_tick_at_t_reads_the_documented_plant_state(sampled, lead_s):
    """With sampled output ports (Drake's default) the periodic tick at t reads exactly the
    state the plant's step reaches at t + 1 ms (it steps first, in an unrestricted update);
    without them, the state at t. Exact (0 difference), ticks at 1-4 ms."""
    ticks, states, _ = ticks_and_states(sampled)
    checked = 0
    for t, x, _ in ticks:
        if 1e-3 - 1e-9 <= t <= 4e-3 + 1e-9:
            np.testing.assert_array_equal(x, states[round(t + lead_s, 6)])
            checked += 1
    assert checked >= 4


@pytest.mark.parametrize("sampled", [True, False])
def test_which_ticks_torques_drive_each_plant_step(sampled):
    """Re-running one plant step from a logged state with a chosen tick's torques in the
    controller's held state reproduces the logged next state exactly (0 difference) only with
    the documented tick: with sampled ports the step from the state of t + 1 ms is driven by
    the tick at t, which read that very state (no delay); without them the step from t is
    driven by the tick at t - 1 ms (one tick late). The other candidate misses by > 1e-6."""
    ticks, states, built = ticks_and_states(sampled)
    periodic = {round(t, 6): torques for t, _, torques in ticks}  # the last call at t
    plant, controller = built.plant, built.controller

    def step(x, torques):
        simulator = Simulator(built.diagram)
        root = simulator.get_mutable_context()
        plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(root), x)
        controller.SetHeldTorques(controller.GetMyMutableContextFromRoot(root), torques)
        simulator.Initialize(InitializeParams(suppress_initialization_events=True))
        simulator.AdvanceTo(1e-3)
        return plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(root))

    for t in (0.002, 0.003):
        start = states[round(t + (1e-3 if sampled else 0.0), 6)]
        reached = states[round(t + (2e-3 if sampled else 1e-3), 6)]
        documented, other = (t, round(t - 1e-3, 6)) if sampled else (round(t - 1e-3, 6), t)
        np.testing.assert_array_equal(step(start, periodic[documented]), reached)
        assert np.max(np.abs(step(start, periodic[other]) - reached)) > 1e-6
