"""Tier 2: HierarchicalInverseDynamicsController with fixed inputs, against an independent
computation of the equations of motion (plant.CalcInverseDynamics) and the contact conditions."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.control.controller import (
    DiagnosticsLayout, HierarchicalInverseDynamicsController, NominalPose)
from drake_hid.control.references import ReferenceSource
from drake_hid.errors import SignalError
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.sim.builder import make_controller_plant
from drake_hid.sim.experiments import paper_tables
from drake_hid.sim.scenario import load_scenario
from drake_hid.tasks import support_rectangle

from conftest import perturb

MU = 0.8  # the momentum_balance scenario's friction coefficient
SOLES = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("diagrams/scenarios.yaml", "momentum_balance")


@pytest.fixture(scope="module")
def setup(scenario, standing_state):
    """The controller plant, its nominal pose and the t = 0 references of momentum_balance."""
    plant = make_controller_plant(scenario)
    robot = RobotQuantities(plant, SOLES)
    nominal = NominalPose.from_robot(robot, np.array(standing_state))
    refs = ReferenceSource(scenario.references, robot.p_WCcm.copy()).evaluate(0.0).copy()
    return plant, nominal, refs


@pytest.fixture
def make_controller(scenario, setup):
    """Factory: a fresh controller of the momentum_balance hierarchy, with a spy that keeps
    every HqpSolution its cascade returns (controller.solutions)."""
    plant, nominal, _ = setup

    def make():
        controller = HierarchicalInverseDynamicsController(
            plant, scenario.controller, nominal, SOLES, (True, False))
        controller.solutions = []
        solve = controller.solver.solve

        def spy(levels):
            solution = solve(levels)
            controller.solutions.append(solution)
            return solution

        controller.solver.solve = spy
        return controller

    return make


@pytest.fixture(scope="module")
def mildly_perturbed_state(plant, standing_state):
    """A perturbed state (fixed seed) gentle enough for the present solver settings."""
    return perturb(plant, standing_state, joint_range=0.05, angle_range=0.05, speed=0.3)


# The conftest's perturbed state (0.8 rad/s joint speeds, 0.2 rad pelvis tilt) makes a torque
# limit active; the level-2 QP's OSQP answer (eps_abs = eps_rel = 1e-5 from SolverConfig) breaks
# an inherited row by 6.5e-6 > CascadeOptions.violation_tolerance 1e-6 and the tick fails with
# HqpError (caught: torques held at zero). With eps 1e-7 it solves. See the report.
STATES = ["standing_state", "mildly_perturbed_state", "perturbed_state"]


@pytest.mark.parametrize("state_name", STATES)
def test_solution_satisfies_the_equations_of_motion_and_contact_conditions(
        setup, make_controller, inverse_dynamics, request, state_name):
    """At the standing pose and a perturbed state (references at t = 0), the solution's qdd and
    wrenches with the output torques satisfy M qdd + h - Jc^T lambda = S^T tau computed by
    plant.CalcInverseDynamics (gravity, wrenches on the sole bodies): base rows 0 to 1e-6 N,
    actuated rows tau to 1e-6 of each effort limit (output torques are clipped to the limits). Torques are finite and within the effort limits; each foot's
    wrench meets its friction-pyramid and CoP rows (mu = 0.8, shrunk support rectangle) in their
    linear form within 1e-5 of the rows' scale (m g, 0.1 m g), the solver's tolerance; the diagnostics report these wrenches, their
    largest friction-row violation (1e-9 N) and a Newton-Euler residual <= 1e-6."""
    plant, _, refs = setup
    state = np.array(request.getfixturevalue(state_name))
    controller = make_controller()
    torques, diagnostics = controller.compute(state, refs)
    torques = np.array(torques)
    solution = controller.solutions[-1]
    assert solution.success
    nv = plant.num_velocities()
    qdd, wrenches = solution.y[:nv], solution.y[nv:].reshape(2, 6)

    generalized = inverse_dynamics(plant, state, qdd, list(wrenches))
    np.testing.assert_allclose(generalized[:6], 0.0, rtol=0, atol=1e-6)
    actuated_v = [plant.get_joint_actuator(i).joint().velocity_start()
                  for i in plant.GetJointActuatorIndices()]
    limits = np.array([plant.get_joint_actuator(i).effort_limit()
                       for i in plant.GetJointActuatorIndices()])
    # Relative to each limit: output torques are clipped to the limits, which the solution may
    # exceed by the cascade's feasibility tolerance (1e-7 of the limit on unit-scale rows).
    assert np.all(np.abs(torques - generalized[actuated_v]) <= 1e-6 * limits)
    assert np.all(np.isfinite(torques)) and np.all(np.abs(torques) <= limits)

    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    friction_violation = 0.0
    for i, name in enumerate(SOLES):
        R_WS = plant.GetFrameByName(name).CalcPoseInWorld(context).rotation().matrix()
        n_S, f_S = R_WS.T @ wrenches[i, :3], R_WS.T @ wrenches[i, 3:]
        # The rows in their linear form (defined for an unloaded foot too), within the
        # cascade's violation tolerance (1e-5) times each row's scale (m g; 0.1 m g for CoP).
        weight = controller.robot.mass * 9.81
        tol = 1e-5 * weight
        assert f_S[2] >= -tol
        assert abs(f_S[0]) - MU * f_S[2] <= tol
        assert abs(f_S[1]) - MU * f_S[2] <= tol
        friction_violation = max(friction_violation, abs(f_S[0]) - MU * f_S[2],
                                 abs(f_S[1]) - MU * f_S[2])
        x_min, x_max, y_min, y_max = support_rectangle(
            controller.hierarchy.find_tasks("center_of_pressure")[0].config, i == 0)
        cop_tol = 0.1 * tol
        assert -n_S[1] - x_max * f_S[2] <= cop_tol and n_S[1] + x_min * f_S[2] <= cop_tol
        assert n_S[0] - y_max * f_S[2] <= cop_tol and -n_S[0] + y_min * f_S[2] <= cop_tol

    lay = controller.diagnostics_layout
    np.testing.assert_allclose(diagnostics[lay.wrenches], wrenches.ravel(), atol=0)
    assert diagnostics[lay.newton_euler_residual] <= 1e-6
    # Every foot in contact counts, an unloaded one too (its tangential force against mu 0).
    assert abs(diagnostics[lay.friction_violation] - friction_violation) <= 1e-9
    assert diagnostics[lay.cop_violation] <= 1e-6
    assert diagnostics[lay.failures] == 0


def test_standing_wrenches_carry_the_weight(setup, make_controller, standing_state):
    """Standing still, the two feet's vertical forces sum to m g within 1e-6 N (the robot does
    not accelerate its CoM: the momentum task is satisfied) and the CoM reference is the CoM."""
    plant, _, refs = setup
    controller = make_controller()
    _, diagnostics = controller.compute(np.array(standing_state), refs)
    lay = controller.diagnostics_layout
    wrenches = diagnostics[lay.wrenches].reshape(2, 6)
    mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    assert abs(wrenches[:, 5].sum() - mass * 9.81) < 1e-6
    np.testing.assert_allclose(diagnostics[lay.com], diagnostics[lay.com_reference], atol=1e-12)


@pytest.mark.parametrize("state_name", ["standing_state", "mildly_perturbed_state"])
def test_drake_context_update_equals_compute(setup, make_controller, request, state_name):
    """With the inputs fixed in a Drake context, the periodic update
    (EvalUniquePeriodicDiscreteUpdate), the initialization event (Simulator.Initialize) and
    give the same actuation as compute(x, refs) on a fresh controller, to 1e-9 N m; three more
    ticks (AdvanceTo 3 ms, warm-started OSQP on the same problem) agree to 1e-3 of each effort
    limit; the output ports have the layouts' sizes."""
    plant, _, refs = setup
    state = np.array(request.getfixturevalue(state_name))
    expected = np.array(make_controller().compute(state, refs)[0])

    controller = make_controller()
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, state)
    controller.GetInputPort("references").FixValue(context, refs)
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    # the discrete state's first num_actuators entries are the actuation
    np.testing.assert_allclose(update.get_vector(0).CopyToVector()[:plant.num_actuators()],
                               expected, rtol=0, atol=1e-9)

    controller = make_controller()
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, state)
    controller.GetInputPort("references").FixValue(context, refs)
    simulator = Simulator(controller, context)
    simulator.Initialize()
    actuation = controller.GetOutputPort("actuation")
    np.testing.assert_allclose(actuation.Eval(context), expected, rtol=0, atol=1e-9)
    simulator.AdvanceTo(0.003)
    limits = np.array([plant.get_joint_actuator(i).effort_limit()
                       for i in plant.GetJointActuatorIndices()])
    assert np.all(np.abs(actuation.Eval(simulator.get_context()) - expected) <= 1e-3 * limits)
    assert actuation.size() == plant.num_actuators()
    assert controller.GetOutputPort("diagnostics").size() == controller.diagnostics_layout.size


def test_non_finite_or_missized_signals_raise(setup, make_controller, standing_state):
    """A NaN or inf in estimated_state, a state of the wrong size, or non-finite references
    raise SignalError, from compute and from a Drake update alike; the held torques are not
    touched."""
    _, _, refs = setup
    controller = make_controller()
    good = np.array(controller.compute(np.array(standing_state), refs)[0])
    for bad_value in (np.nan, np.inf):
        state = np.array(standing_state)
        state[10] = bad_value
        with pytest.raises(SignalError):
            controller.compute(state, refs)
    with pytest.raises(SignalError):
        controller.compute(np.array(standing_state)[:-1], refs)
    bad_refs = refs.copy()
    bad_refs[0] = np.nan
    with pytest.raises(SignalError):
        controller.compute(np.array(standing_state), bad_refs)
    np.testing.assert_array_equal(controller._torques, good)

    context = controller.CreateDefaultContext()
    state = np.array(standing_state)
    state[3] = np.nan
    controller.GetInputPort("estimated_state").FixValue(context, state)
    controller.GetInputPort("references").FixValue(context, refs)
    with pytest.raises(SignalError):
        controller.EvalUniquePeriodicDiscreteUpdate(context)


def test_a_failed_tick_reports_itself_and_holds_the_torques(setup, make_controller,
                                                            standing_state):
    """A tick whose cascade fails (velocities of 1e20 rad/s: OSQP refuses the data) holds the
    last good torques, counts the failure, marks every level "failed" (status 4) and reports
    this tick's CoM, equal to Drake's CalcCenterOfMassPositionInWorld for that state (1e-12),
    not the previous tick's (it used to keep the previous tick's levels and CoM), with no
    task slack or residual (the good tick before it had residuals on the motion level)."""
    plant, _, refs = setup
    controller = make_controller()
    lay = controller.diagnostics_layout
    good, before = (np.array(a) for a in controller.compute(np.array(standing_state), refs))
    assert np.max(before[lay.task_slacks]) > 0.0
    state = np.array(standing_state)
    state[4] += 0.3
    state[plant.num_positions():] = 1e20
    torques, diagnostics = controller.compute(state, refs)
    np.testing.assert_array_equal(torques, good)
    assert diagnostics[lay.failures] == 1
    assert [diagnostics[lay.level(k, "status")] for k in range(lay.num_levels)] == \
        [4.0] * lay.num_levels
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    np.testing.assert_allclose(diagnostics[lay.com],
                               plant.CalcCenterOfMassPositionInWorld(context), atol=1e-12)
    assert np.all(diagnostics[lay.wrenches] == 0.0)
    assert np.all(diagnostics[lay.task_slacks] == 0.0)


def test_row_counts_match_the_seed_table(make_controller):
    """The momentum_balance hierarchy has the paper's rows (diagrams/tables/paper.yaml): level 1
    (constraints) 18 equalities (Newton-Euler 6, contact 2 x 6) and 72 inequalities (torque
    2 x 14, CoP 2 x 4, friction 2 x 4, joint acceleration 2 x 14); level 2 (motion) 38
    equalities (momentum 6, posture 14 + 6, regulariser 2 x 6). Allocated arrays have these
    sizes; the diagnostics vector holds 5 numbers per level, the fixed tail and 2 per task
    (9 tasks)."""
    controller = make_controller()
    table = [tuple(level)
             for level in paper_tables()["hierarchies"]["momentum_balance"]["double_support"]]
    assert controller.level_row_counts((True, True)) == [
        (name, *rows) for name, rows in zip(("constraints", "motion"), table)]
    per_task = [[(t.kind, *t.active_rows((True, True))) for t in level.tasks]
                for level in controller.hierarchy.levels]
    assert per_task == [
        [("newton_euler", 6, 0), ("torque_limits", 0, 28), ("contact", 12, 0),
         ("center_of_pressure", 0, 8), ("friction", 0, 8), ("joint_acceleration_limits", 0, 28)],
        [("momentum", 6, 0), ("posture", 20, 0), ("force_regularizer", 12, 0)]]
    # A scenario level may become several cascade levels (hard rows first): the rows they
    # allocate add up to the table's.
    allocated = {0: [0, 0], 1: [0, 0]}
    for level, owner in zip(controller.hierarchy.cascade_levels,
                            controller.hierarchy.cascade_owner):
        for matrix, column in ((level.B, 0), (level.A, 1)):
            if matrix is not None:
                assert matrix.shape[1] == 32
                allocated[owner][column] += matrix.shape[0]
    assert allocated == {k: list(rows) for k, rows in enumerate(table)}
    lay = controller.diagnostics_layout
    assert lay.num_levels == 2 and lay.num_tasks == 9
    assert lay.size == 5 * 2 + 4 + 12 + 6 + 4 + 12 + 2 * 9


@pytest.mark.parametrize("controller", ["Hierarchical", "Orthogonal"])
def test_a_second_simulation_of_one_diagram_repeats_the_first(controller):
    """State the controller keeps outside Drake's Context (held torques, failed-tick count,
    warm starts) is reset by its initialization event: simulating one built diagram twice
    gives the same logged states and torques bit for bit."""
    from drake_hid.sim.builder import build_diagram
    from drake_hid.sim.simulation import run_scenario

    scenario = load_scenario("diagrams/scenarios.yaml", "push_recovery",
                             f"{{duration_s: 0.3, controller: !{controller} {{}}, pushes: "
                             "[{body: pelvis, start_s: 0.05, duration_s: 0.1, "
                             "force_W: [50, 0, 0]}]}")
    built = build_diagram(scenario)
    first = run_scenario(scenario, built=built)
    second = run_scenario(scenario, built=built)
    np.testing.assert_array_equal(first.logs["state"], second.logs["state"])
    np.testing.assert_array_equal(first.logs["actuation"], second.logs["actuation"])


def test_a_minimal_subclass_of_the_controller_base_simulates():
    """A BalanceControllerSystem subclass that only declares the ports and defines compute (the
    base class's contract) initialises and runs: the initialization reset leaves alone what a
    subclass does not keep. Its held output is compute's value (exactly)."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_hid import BalanceControllerSystem

    class Minimal(BalanceControllerSystem):
        def __init__(self):
            super().__init__()
            self._declare_controller_ports(2, 1, 1, 1, 0.01)

        def compute(self, x, refs):
            return np.array([x[0] + refs[0]]), np.zeros(1)

    builder = DiagramBuilder()
    controller = builder.AddSystem(Minimal())
    builder.Connect(builder.AddSystem(ConstantVectorSource([1.0, 2.0])).get_output_port(),
                    controller.GetInputPort("estimated_state"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([0.5])).get_output_port(),
                    controller.GetInputPort("references"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.02)
    context = controller.GetMyContextFromRoot(simulator.get_context())
    assert controller.GetOutputPort("actuation").Eval(context)[0] == 1.5


STARVED = ("{controller: !Hierarchical {levels: [{name: constraints, tasks: [!NewtonEuler {}, "
           "!TorqueLimits {fraction: 0.01}, !Contact {}, !CenterOfPressure {}, "
           "!Friction {coefficient: 0.8}, !JointAccelerationLimits {}]}, "
           "{name: motion, tasks: [!Momentum {}, !Posture {weight: 0.1}, "
           "!ForceRegularizer {weight: 0.01}]}]}, duration_s: 0.05}")


def test_each_tasks_slack_and_residual_are_its_own_rows_at_the_solution():
    """Standing on 1 % of the torque limits (the knees need 8 %) conflicts with the physics:
    the torques can only be that small if the joints accelerate beyond their limits, and the
    constraints level's slack goes to both, the torque-limit and the joint-acceleration rows
    (> 1e-3 each), never to the hard Newton-Euler and contact rows (< 1e-9). Each task's
    reported slack (largest max(0, A y + a) of its rows) and residual (largest |B y + b|)
    equal its own rows evaluated at the tick's solution y (1e-12), and the level's slack is
    the largest of its tasks'. The summary and the command-line report name both tasks."""
    from drake_hid.sim.builder import build_diagram
    from drake_hid.cli import _format_summary
    from drake_hid.sim.simulation import run_scenario

    built = build_diagram(load_scenario("diagrams/scenarios.yaml", "momentum_balance", STARVED))
    controller = built.controller
    solutions, solve = [], controller.solver.solve

    def spy(levels):
        solutions.append(solve(levels))
        return solutions[-1]

    controller.solver.solve = spy
    _, d = controller.compute(built.initial_state, built.references.evaluate(0.0))
    y, lay = solutions[-1].y, controller.diagnostics_layout
    reported = {}
    for j, task in enumerate(controller.hierarchy.tasks):
        slack = max(0.0, float(np.max(task.A @ y + task.a))) if task.num_ineq else 0.0
        residual = float(np.max(np.abs(task.B @ y + task.b))) if task.num_eq else 0.0
        assert d[lay.task(j, "max_slack")] == pytest.approx(slack, abs=1e-12), task.name
        assert d[lay.task(j, "max_residual")] == pytest.approx(residual, abs=1e-12), task.name
        reported[task.name] = (slack, residual)
    assert reported["torque_limits"][0] > 1e-3
    assert reported["joint_acceleration_limits"][0] > 1e-3
    constraints = [task.name for task in controller.hierarchy.levels[0].tasks]
    assert max(reported[name][0] for name in constraints) == pytest.approx(
        d[lay.level(0, "max_slack")], abs=1e-12)
    for hard in ("newton_euler", "contact"):
        assert reported[hard][1] < 1e-9

    # The summary: every level's tasks in order, each with the largest of its own logged
    # columns over the run's ticks (the per-tick columns checked above), the level's slack
    # and residual the largest of its tasks'.
    result = run_scenario(load_scenario("diagrams/scenarios.yaml", "momentum_balance", STARVED))
    summary, ticks = result.summary, result.logs["diagnostics"][1:]
    lay = result.built.controller.diagnostics_layout
    j = 0
    for k, level in enumerate(result.built.controller.hierarchy.levels):
        entries = summary["levels"][k]["tasks"]
        assert [t["name"] for t in entries] == [task.name for task in level.tasks]
        for entry in entries:
            assert entry["max_slack"] == float(np.max(ticks[:, lay.task(j, "max_slack")]))
            assert entry["max_eq_residual"] == float(
                np.max(ticks[:, lay.task(j, "max_residual")]))
            j += 1
        assert max(t["max_slack"] for t in entries) == summary["levels"][k]["max_slack"]
        assert max(t["max_eq_residual"] for t in entries) == pytest.approx(
            summary["levels"][k]["max_eq_residual"], rel=1e-12)
    report = _format_summary(summary).splitlines()
    slack_line = next(line for line in report if "slack on:" in line)
    assert "torque_limits" in slack_line and "joint_acceleration_limits" in slack_line
    assert "newton_euler" not in slack_line and "contact" not in slack_line
    residual_lines = [line for line in report if "residual:" in line]
    assert len(residual_lines) == 1 and "momentum" in residual_lines[0]


def test_two_tasks_of_one_kind_are_numbered_in_the_reports():
    """Two !Posture tasks in one level: the tasks are posture#1 and posture#2 (scenario order),
    each with its own entry in the summary; a kind that occurs once keeps its plain name."""
    from drake_hid.sim.simulation import run_scenario

    text = ("{controller: !Hierarchical {levels: [{name: constraints, tasks: [!NewtonEuler {}, "
            "!TorqueLimits {}, !Contact {}, !CenterOfPressure {}, !Friction {coefficient: 0.8}, "
            "!JointAccelerationLimits {}]}, {name: motion, tasks: [!Momentum {}, "
            "!Posture {weight: 0.1}, !Posture {weight: 0.01}, "
            "!ForceRegularizer {weight: 0.01}]}]}, duration_s: 0.02}")
    summary = run_scenario(load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                                         text)).summary
    motion = [t["name"] for t in summary["levels"][1]["tasks"]]
    assert motion == ["momentum", "posture#1", "posture#2", "force_regularizer"]
    residuals = {t["name"]: t["max_eq_residual"] for t in summary["levels"][1]["tasks"]}
    # The same rows, weighted 0.1 and 0.01: residuals in that ratio (1e-9).
    assert residuals["posture#2"] == pytest.approx(0.1 * residuals["posture#1"], rel=1e-9)


def test_diagnostics_layout_refuses_indices_outside_it():
    """`level` and `task` name what is valid instead of returning an index into another block
    (level 5 of a 2-level layout used to be an index in the timing block)."""
    lay = DiagnosticsLayout(2, num_tasks=3)
    assert lay.level(1, "iterations") == 9 and lay.task(2, "max_residual") == lay.size - 1
    with pytest.raises(IndexError, match="levels 0 to 1"):
        lay.level(5, "max_slack")
    with pytest.raises(IndexError, match="tasks 0 to 2"):
        lay.task(99, "max_slack")
    with pytest.raises(KeyError, match="level field 'slack'.*max_slack"):
        lay.level(0, "slack")
    with pytest.raises(KeyError, match="task field 'slack'"):
        lay.task(0, "slack")
