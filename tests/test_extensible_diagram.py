"""A scenario's Diagram is a part users build on (docs/architecture.md): its default Context is
the stance, it exports named ports, and `build_diagram` adds its systems to a caller's
DiagramBuilder."""

import pathlib

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_hid.sim.builder import PORT_NAMES, build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "diagrams" / "scenarios.yaml"
SLOPE = ROOT / "diagrams" / "slope.yaml"


@pytest.mark.parametrize("filename,name,text", [
    (SCENARIOS, "momentum_balance", "{duration_s: 1.0}"),
    (SLOPE, "slope_optimal", "{duration_s: 1.0}"),
    (SCENARIOS, "push_recovery", "{duration_s: 1.0, loop: seed}"),
])
def test_a_default_context_starts_in_the_stance_and_simulates_as_run_scenario(
        filename, name, text):
    """`Simulator(built.diagram)` with nothing set: the plant's state is the stance
    (`initial_state`, exactly; on the slope the placed stance), and 1 s later the logged plant
    state is `run_scenario`'s, which sets the stance by hand, sample for sample (atol 0); the
    robot stands, its CoM within 2 cm of where it started (the 5 Ns push of push_recovery acts
    at 0.5 s; the others hold still)."""
    scenario = load_scenario(filename, name, text)
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    context = simulator.get_context()
    plant_context = built.plant.GetMyContextFromRoot(context)
    np.testing.assert_array_equal(built.plant.GetPositionsAndVelocities(plant_context),
                                  built.initial_state)
    simulator.AdvanceTo(scenario.duration_s)
    log = built.state_logger.FindLog(context)
    reference = run_scenario(scenario).logs
    np.testing.assert_array_equal(log.data().T, reference["state"])
    com = built.plant.CalcCenterOfMassPositionInWorld(plant_context, [built.robot_instance])
    assert np.linalg.norm(com - built.initial_com) < 0.02


def test_the_diagram_exports_its_named_ports():
    """The exported ports are PORT_NAMES, in order, and each carries its system's signal: the
    plant's state, the controller's input state and command, the plant's net actuation (with
    ideal actuators, the command of the tick before: the plant's outputs are sampled), the feet's contact forces (summing to the weight at rest,
    1 %) and the diagnostics."""
    built = build_diagram(load_scenario(SCENARIOS, "momentum_balance"))
    diagram = built.diagram
    assert [diagram.get_output_port(i).get_name()
            for i in range(diagram.num_output_ports())] == list(PORT_NAMES)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    context = simulator.get_context()
    port = {name: diagram.GetOutputPort(name) for name in PORT_NAMES}
    plant, controller = built.plant, built.controller
    plant_context = plant.GetMyContextFromRoot(context)
    controller_context = controller.GetMyContextFromRoot(context)
    np.testing.assert_array_equal(port["true_state"].Eval(context),
                                  plant.GetPositionsAndVelocities(plant_context))
    np.testing.assert_array_equal(port["estimated_state"].Eval(context),
                                  controller.GetInputPort("estimated_state").Eval(
                                      controller_context))
    np.testing.assert_array_equal(port["actuation"].Eval(context),
                                  controller.GetOutputPort("actuation").Eval(controller_context))
    # The plant's step that ended at 0.5 s applied the command of the tick at 0.499 s.
    commands = built.actuation_logger.FindLog(context)
    assert commands.sample_times()[-2] == pytest.approx(0.499, abs=1e-12)
    np.testing.assert_array_equal(port["applied_actuation"].Eval(context),
                                  commands.data()[:, -2])
    weight = plant.CalcTotalMass(plant_context) * 9.81
    forces = port["foot_contact_forces"].Eval(context)
    assert forces[2] + forces[5] == pytest.approx(weight, rel=0.01)
    results = port["contact_results"].Eval(context)
    assert results.num_point_pair_contacts() > 0
    np.testing.assert_array_equal(port["diagnostics"].Eval(context),
                                  controller.GetOutputPort("diagnostics").Eval(
                                      controller_context))


def test_build_diagram_adds_its_systems_to_a_callers_builder():
    """With a builder, build_diagram adds and does not build: the caller adds a logger of its
    own on `built.ports`, builds, and simulates from the default Context; the logged true state
    is the scenario's own state logger's (atol 0), and nothing is exported unless the caller
    exports it."""
    scenario = load_scenario(SCENARIOS, "push_recovery", "{duration_s: 0.8}")
    builder = DiagramBuilder()
    built = build_diagram(scenario, builder=builder)
    assert built.diagram is None and built.builder is builder
    mine = LogVectorOutput(built.ports["true_state"], builder, 0.01)
    diagram = builder.Build()
    assert diagram.num_output_ports() == 0
    simulator = Simulator(diagram)
    simulator.AdvanceTo(scenario.duration_s)
    context = simulator.get_context()
    np.testing.assert_array_equal(mine.FindLog(context).data(),
                                  built.state_logger.FindLog(context).data())
