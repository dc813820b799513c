"""Hostile and careless input, injected faults and model error (issue 20): each case reproduced
as it was reported, and the behaviour it must now have.

Bad values are refused at load naming the key, the value and what is valid; a solution the
cascade calls a success is checked before its torques are sent; the fall monitor reads the whole
state; a mass error in the plant is integrated away by the momentum task.
"""

import subprocess
import sys

import numpy as np
import pytest

from drake_hid.control.controller import HierarchicalInverseDynamicsController, NominalPose
from drake_hid.control.faults import FaultSchedule, FaultsConfig
from drake_hid.control.references import ReferenceSource
from drake_hid.errors import ScenarioError
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.sim.builder import build_diagram, make_controller_plant
from drake_hid.sim.model_error import ModelErrorConfig, apply_model_error
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario, true_com

from conftest import perturb

SCENARIOS = "diagrams/scenarios.yaml"
SOLES = ("l_sole", "r_sole")


def levels_with(motion_task: str, substitute: str = "") -> str:
    """momentum_balance's hierarchy as override text, with `motion_task` in place of its
    posture task."""
    return ("{" + substitute + "controller: !Hierarchical {levels: ["
            "{name: constraints, tasks: [!NewtonEuler {}, !TorqueLimits {}, !Contact {}, "
            "!CenterOfPressure {}, !Friction {coefficient: 0.8}, !JointAccelerationLimits {}]}, "
            "{name: motion, tasks: [!Momentum {}, " + motion_task + ", "
            "!ForceRegularizer {weight: 0.01}]}]}}")


# --- item 3: every gain, weight and limit checked at load ------------------------------------

@pytest.mark.parametrize("task, key, shown", [
    ("!Posture {joint_kp: .nan}", "levels[1].tasks[1].joint_kp", "nan"),
    ("!Posture {base_kd: .inf}", "levels[1].tasks[1].base_kd", "inf"),
    ("!Posture {joint_kp: -50}", "levels[1].tasks[1].joint_kp (!Posture) must be finite "
                                 "numbers >= 0", "-50"),
    ("!Posture {weight: 0}", "levels[1].tasks[1].weight (!Posture) must be a finite number > 0",
     "0"),
])
def test_a_bad_task_gain_is_refused_at_load(task, key, shown):
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "momentum_balance", levels_with(task))
    assert key in str(error.value) and shown in str(error.value)


@pytest.mark.parametrize("text, key", [
    ("{controller: !Hierarchical {levels: [{name: c, tasks: [!NewtonEuler {}, !Contact {}, "
     "!Friction {coefficient: -0.3}]}]}}", "tasks[2].coefficient (!Friction)"),
    ("{controller: !Hierarchical {levels: [{name: c, tasks: [!NewtonEuler {}, "
     "!TorqueLimits {fraction: 1.5}]}]}}", "tasks[1].fraction (!TorqueLimits) must be a finite "
                                           "number in (0, 1]"),
    ("{controller: !Hierarchical {levels: [{name: c, tasks: [!NewtonEuler {}, "
     "!CenterOfPressure {frame: floor}]}]}}", "tasks[1].frame (!CenterOfPressure)"),
    ("{pushes: [{force_W: [0, .nan, 0]}]}", "pushes[0].force_W"),
    ("{references: {com_sine: {frequency_hz: .inf}}}", "references.com_sine.frequency_hz"),
    ("{controller: !Hierarchical {solution_check: {contact_tolerance: 0}}}",
     "controller.solution_check.contact_tolerance"),
])
def test_other_bad_values_name_their_key(text, key):
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "momentum_balance", text)
    assert key in str(error.value)


def test_substitute_torques_false_needs_equations_of_motion():
    """Reported: accepted, and the robot fell at 0.56 s."""
    with pytest.raises(ScenarioError, match="substitute_torques is false but no level has "
                                            "!EquationsOfMotion"):
        load_scenario(SCENARIOS, "momentum_balance",
                      "{controller: !Hierarchical {substitute_torques: false}}")


def test_equations_of_motion_with_substituted_torques_is_refused():
    text = ("{controller: !Hierarchical {levels: [{name: c, tasks: [!EquationsOfMotion {}, "
            "!Contact {}]}]}}")
    with pytest.raises(ScenarioError, match="substitute_torques is true"):
        load_scenario(SCENARIOS, "momentum_balance", text)


# --- item 4: errors instead of tracebacks ----------------------------------------------------

def test_hydroelastic_contact_without_hydroelastic_geometry_is_refused():
    with pytest.raises(ScenarioError, match="'hydroelastic' needs hydroelastic geometry"):
        load_scenario(SCENARIOS, "momentum_balance", "{plant: {contact_model: hydroelastic}}")


@pytest.mark.parametrize("content, message", [
    (b"\x00\x01\x02\xff", "is not a YAML text file"),
    (b"", "is empty"),
    (b"   \n", "is empty"),
    (None, "is not a gains file: it must hold one key, joints"),  # the scenario file itself
    (b"joints: [{name: L_KFE, proportional_gain: -1}]", "proportional_gain must be a finite"),
    (b"joints: [{name: L_KFE, spool: 3}]", "actuator.gains_file"),
])
def test_a_gains_file_that_is_not_one_is_refused(tmp_path, content, message):
    path = tmp_path / "gains.yaml"
    if content is None:
        path.write_text(open(SCENARIOS).read())
    else:
        path.write_bytes(content)
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "momentum_balance",
                      f"{{actuator: !Hydraulic {{gains_file: '{path}'}}}}")
    assert message in str(error.value) and str(path) in str(error.value)


def test_a_push_of_1e10_newton_is_refused():
    """Reported: a traceback from the contact solver (and OSQP's 'ERROR in validate_data')."""
    with pytest.raises(ScenarioError, match=r"pushes\[0\].force_W must be at most 1e\+06 N"):
        load_scenario(SCENARIOS, "push_recovery",
                      "{pushes: [{body: pelvis, force_W: [1e10, 0, 0]}]}")


# --- item 6: the controller checks each solution ----------------------------------------------

@pytest.fixture(scope="module")
def controller_at_stance(standing_state):
    """A momentum_balance controller that has just computed a tick at a perturbed state (its
    last solution kept)."""
    scenario = load_scenario(SCENARIOS, "momentum_balance")
    plant = make_controller_plant(scenario)
    robot = RobotQuantities(plant, SOLES)
    nominal = NominalPose.from_robot(robot, np.array(standing_state))
    refs = ReferenceSource(scenario.references, robot.p_WCcm.copy()).evaluate(0.0).copy()
    controller = HierarchicalInverseDynamicsController(
        plant, scenario.controller, nominal, SOLES, (True, False))
    kept = []
    solve = controller.solver.solve
    controller.solver.solve = lambda levels: kept.append(solve(levels)) or kept[-1]
    controller.compute(perturb(plant, standing_state, speed=0.3), refs)
    assert controller.rejected_solutions == 0
    return controller, kept[-1]


def _torques(controller, y):
    # (a copy: actuated_torques writes into an array the robot keeps)
    return controller.robot.actuated_torques(y, controller.inputs.Jc_T).copy()


def test_the_solution_check_passes_a_correct_solution(controller_at_stance):
    controller, solution = controller_at_stance
    y = solution.y.copy()
    assert controller.check_solution(solution, y, _torques(controller, y)) == ""


def _internal_wrench(controller):
    """A unit foot-wrench change that the floating base does not feel (in the null space of
    the base rows of Jc^T, from an SVD here): it changes the torques only."""
    Jc_T_base = controller.inputs.Jc_T[:6]
    _, _, Vt = np.linalg.svd(Jc_T_base)
    return Vt[-1]


@pytest.mark.parametrize("change, reason", [
    ("nan", "not finite"),
    ("wrench", "newton_euler"),
    ("acceleration", "contact"),
    ("torque", "torque_limits"),
])
def test_the_solution_check_rejects_a_wrong_one(controller_at_stance, change, reason):
    """Each way a y can be wrong, made by hand so that it breaks that check alone, measured
    independently of the check: the floating base's Newton-Euler residual from M, h and Jc,
    the foot acceleration from J and Jdot v, the torque from tau = S (M qdd + h - Jc^T lambda)
    against the limits."""
    controller, solution = controller_at_stance
    robot, layout, inputs = controller.robot, controller.layout, controller.inputs
    nv = robot.nv
    y = solution.y.copy()
    tau0 = _torques(controller, y)

    def base_residual(y):
        return np.max(np.abs(robot.M[:6] @ y[:nv] + robot.h[:6]
                             - inputs.Jc_T[:6] @ y[layout.wrenches]))

    def foot_acceleration(y):
        return max(np.max(np.abs(f.J @ y[:nv] + f.Jdot_v)) for f in robot.feet)

    if change == "nan":
        y[3] = np.nan
    elif change == "wrench":
        y[layout.wrench(0)] += np.array([0, 0, 0, 0.5, 0, 0])  # 0.5 N more along x
        assert base_residual(y) > 0.4
    elif change == "acceleration":
        # A knee acceleration of 0.5 rad/s^2 with the foot wrenches that keep the base's
        # Newton-Euler rows: a stance foot now accelerates.
        knee = robot.plant.GetJointByName("L_KFE").velocity_start()
        y[knee] += 0.5
        correction, *_ = np.linalg.lstsq(inputs.Jc_T[:6], robot.M[:6, knee] * 0.5, rcond=None)
        y[layout.wrenches] += correction
        assert base_residual(y) < 1e-9 and foot_acceleration(y) > 1e-2
        assert np.max(np.abs(_torques(controller, y)) / robot.torque_limits) < 1.0
    elif change == "torque":
        # An internal wrench between the feet, large enough to push a torque past its limit.
        y[layout.wrenches] += 5e4 * _internal_wrench(controller)
        assert base_residual(y) < 1e-6 and foot_acceleration(y) < 1e-9
        assert np.max(np.abs(_torques(controller, y)) / robot.torque_limits) > 1.01
    assert controller.check_solution(solution, y, _torques(controller, y)) == reason
    assert np.max(np.abs(tau0) / robot.torque_limits) < 1.0  # the correct one was within


def _expected_faulty_ticks(seed, rate, duration_s, period_s=1e-3, lower=0.0):
    """The ticks of a run whose fault draw falls in [lower, lower + rate): the draws as
    `drake_hid.control.faults` documents them (uniform, seeded by (seed, stream 1, block of 4096)),
    counted here from numpy directly. Tick 0 runs twice (initialisation and the first
    periodic update); the update at the run's end time is not run (Drake's Simulator does a
    time's discrete updates at the start of the next step)."""
    ticks = np.arange(0, int(round(duration_s / period_s)))
    draws = np.concatenate([np.random.default_rng([seed, 1, block]).random(4096)
                            for block in range(ticks[-1] // 4096 + 1)])[ticks]
    hit = (draws >= lower) & (draws < lower + rate)
    return int(np.sum(hit)) + int(hit[0])


def test_two_percent_corrupted_solutions_are_all_counted_and_the_robot_stands():
    """Reported: with 2 % of solves returning a wrong y marked as success, the robot fell with
    0 failed ticks. Acceptance: no fall, every corrupted solution counted as failed."""
    duration = 2.0
    scenario = load_scenario(SCENARIOS, "push_recovery", (
        f"{{duration_s: {duration}, faults: {{seed: 7, corrupted_solution_rate: 0.02}}, "
        f"monitor: {{max_failed_tick_fraction: 0.05}}}}"))
    result = run_scenario(scenario)
    summary = result.summary
    expected = _expected_faulty_ticks(7, 0.02, duration)
    assert expected > 20  # about 2 % of 2000 ticks
    assert summary["failed_ticks"] == expected
    assert result.built.controller.rejected_solutions == expected
    assert not summary["fell"]
    assert summary["com_error_final_m"] < 0.01
    # The torques sent stayed finite and within the limits on every tick.
    torques = result.logs["actuation"]
    limits = result.built.controller.robot.torque_limits
    assert np.all(np.isfinite(torques)) and np.all(np.abs(torques) <= limits + 1e-12)


def test_a_run_with_too_many_failed_ticks_says_so_and_exits_nonzero():
    """Reported: NaN gains failed every tick with exit 0 and nothing in the printed summary."""
    run = subprocess.run(
        [sys.executable, "-m", "drake_hid.cli", "run", SCENARIOS, "--scenario_name",
         "momentum_balance", "--duration", "0.3", "--quiet", "--scenario_text",
         "{faults: {seed: 1, solver_failure_rate: 0.05}}"],
        capture_output=True, text=True, timeout=300)
    assert run.returncode == 3, run.stderr
    expected = _expected_faulty_ticks(1, 0.05, 0.3)
    assert f"failed ticks: {expected} " in run.stdout
    assert "TOO MANY" in run.stdout and "max_failed_tick_fraction" in run.stderr


# --- item 7: the fall monitor reads the whole state --------------------------------------------

def test_a_robot_thrown_by_a_huge_push_has_fallen():
    """Reported: after a 1e5 N push a 0.3 s run said fell: False with the CoM 6.1 m away."""
    scenario = load_scenario(SCENARIOS, "push_recovery", (
        "{duration_s: 0.3, pushes: [{body: pelvis, start_s: 0.1, duration_s: 0.1, "
        "force_W: [1e5, 0, 0]}]}"))
    summary = run_scenario(scenario).summary
    assert summary["fell"] and summary["fall_time_s"] <= 0.3
    assert summary["termination"].startswith("fell at")


def test_recovery_cut_off_by_the_run_is_unknown():
    """Reported: --duration 1.1 (the run ends as the push ends) said 'back within 1 cm after
    0.00 s'."""
    scenario = load_scenario(SCENARIOS, "push_recovery", "{duration_s: 1.1}")
    push, = run_scenario(scenario).summary["pushes"]
    assert push["recovery"] == "unknown" and push["recovery_time_s"] is None


def test_a_run_ending_while_the_com_is_still_out_says_unknown_not_never():
    """A push that moves the CoM past 1 cm (the 9.5 Ns torso push), and a run that ends 0.1 s
    after it, while it is still out: not 'not recovered' (no run long enough to say)."""
    scenario = load_scenario("diagrams/experiments.yaml", "push_recovery", "{duration_s: 1.13}")
    summary = run_scenario(scenario).summary
    push, = summary["pushes"]
    assert push["com_excursion_m"] > 0.01
    assert push["recovery"] == "unknown" and push["recovery_time_s"] is None


# --- item 8: model error, corrected by the momentum task's integral term -------------------------

def test_model_error_scales_the_simulated_plant_only(standing_state):
    """Total mass and a link's CoM in the plant Context against the defaults, computed from
    the URDF's numbers through Drake (the controller's plant keeps them)."""
    scenario = load_scenario(SCENARIOS, "momentum_balance")
    built = build_diagram(scenario)
    plant, instance = built.plant, built.robot_instance
    context = plant.CreateDefaultContext()
    nominal_mass = plant.CalcTotalMass(context, [instance])
    config = ModelErrorConfig(mass_scale=1.1, link_mass_scale={"pelvis": 2.0},
                              link_com_offset_m={"pelvis": [0.01, 0.0, -0.02]})
    apply_model_error(config, plant, context, instance)
    pelvis = plant.GetBodyByName("pelvis", instance)
    pelvis_mass = pelvis.default_mass()
    assert plant.CalcTotalMass(context, [instance]) == pytest.approx(
        1.1 * nominal_mass + 1.1 * pelvis_mass, rel=1e-12)
    assert pelvis.CalcCenterOfMassInBodyFrame(context) == pytest.approx(
        pelvis.default_com() + np.array([0.01, 0.0, -0.02]), abs=1e-12)
    # The pelvis's central inertia scaled with its mass (2.2 x), not shifted by the offset.
    I_nominal = pelvis.default_spatial_inertia().Shift(pelvis.default_com())
    I_error = pelvis.CalcSpatialInertiaInBodyFrame(context).Shift(
        pelvis.CalcCenterOfMassInBodyFrame(context))
    assert I_error.CalcRotationalInertia().CopyToFullMatrix3() == pytest.approx(
        2.2 * I_nominal.CalcRotationalInertia().CopyToFullMatrix3(), rel=1e-9)
    controller_plant = built.controller.robot.plant
    assert built.controller.robot.mass == pytest.approx(
        controller_plant.CalcTotalMass(controller_plant.CreateDefaultContext()), rel=1e-12)
    assert built.controller.robot.mass == pytest.approx(nominal_mass, rel=1e-12)


def test_an_unknown_link_in_the_model_error_is_refused():
    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{model_error: {link_mass_scale: {pelvsi: 1.1}}}")
    with pytest.raises(ScenarioError, match="has no link 'pelvsi'"):
        build_diagram(scenario)


def _com_error_after(scenario_text, at_s):
    scenario = load_scenario(SCENARIOS, "push_recovery", scenario_text)
    result = run_scenario(scenario)
    times = result.logs["state_time"]
    k = int(np.argmin(np.abs(times - at_s)))
    com = true_com(result.built, result.logs["state"][k:k + 1])[0]
    reference = result.built.references.evaluate(times[k])[0:3]
    return result.summary, float(np.linalg.norm(com - reference))


@pytest.mark.parametrize("mass_scale", [1.1, 0.9])
def test_a_ten_percent_mass_error_is_integrated_away(mass_scale):
    """Reported: with every link 10 % heavier in the plant the CoM settled 12.8 mm low and
    never came back within 1 cm. Acceptance: +-10 % mass in the plant only, the CoM back within
    2 mm of its reference 3 s after the 5 Ns push (it ends at 1.1 s)."""
    summary, error = _com_error_after(
        f"{{duration_s: 4.1, model_error: {{mass_scale: {mass_scale}}}}}", 4.1)
    assert not summary["fell"] and summary["failed_ticks"] == 0
    assert error < 2e-3


def test_without_the_integral_term_the_mass_error_stays():
    """The case as reported: the PD alone leaves about 1.3 mm per 1 % of mass error."""
    text = ("{duration_s: 4.1, model_error: {mass_scale: 1.1}, controller: !Hierarchical "
            "{levels: [{name: constraints, tasks: [!NewtonEuler {}, !TorqueLimits {}, "
            "!Contact {}, !CenterOfPressure {frame: ground}, !Friction {coefficient: 0.8, "
            "frame: ground}, !JointAccelerationLimits {}]}, {name: motion, tasks: ["
            "!Momentum {}, !Posture {weight: 0.1}, !ForceRegularizer {weight: 0.01}]}]}}")
    _, error = _com_error_after(text, 4.1)
    assert error > 1e-2


@pytest.mark.parametrize("momentum, message", [
    ("!Momentum {position_integral_gain: [10, 10, 500]}", "must be below position gain x linear "
                                                          "damping"),
    ("!Momentum {feedback: lqr, position_integral_gain: [10, 10, 600]}", "must be below"),
    ("!Momentum {position_integral_gain: [10, 10, 40], integral_window_m: 0}",
     "integral_window_m (!Momentum) must be a finite number > 0"),
])
def test_a_bad_integral_term_is_refused_at_load(momentum, message):
    text = levels_with("!Posture {weight: 0.1}").replace("!Momentum {}", momentum)
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_scenario(SCENARIOS, "momentum_balance", text)


def test_two_integrating_momentum_tasks_are_refused():
    text = levels_with("!Momentum {position_integral_gain: [1, 1, 1]}").replace(
        "!Momentum {}", "!Momentum {position_integral_gain: [1, 1, 1]}")
    with pytest.raises(ScenarioError, match="one CoM error integral"):
        load_scenario(SCENARIOS, "momentum_balance", text)


@pytest.mark.parametrize("file, name, text, message", [
    ("diagrams/slope.yaml", None, "{faults: {corrupted_solution_rate: 0.1}}",
     "act on the hierarchical controller's cascade"),
    (SCENARIOS, "torque_tracking_15hz", "{model_error: {mass_scale: 1.1}}",
     "the torque bench"),
])
def test_faults_where_they_do_not_act_are_refused(file, name, text, message):
    from drake_hid.control.orthogonal import Orthogonal
    from drake_hid.sim.scenario import scenario_names

    names = [name] if name else [n for n in scenario_names(file) if
                                 isinstance(load_scenario(file, n).controller, Orthogonal)][:1]
    assert names
    with pytest.raises(ScenarioError, match=message):
        load_scenario(file, names[0], text)


def test_the_integral_starts_from_zero_in_each_simulation():
    """The CoM error integral is the controller's discrete state: a second simulation of the
    same Context after an Initialize starts it from zero again, and the run is reproduced."""
    from pydrake.systems.analysis import Simulator

    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{model_error: {mass_scale: 1.1}}")
    built = build_diagram(scenario)
    controller = built.controller
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    plant_context = built.plant.GetMyMutableContextFromRoot(context)
    finals = []
    for _ in range(2):
        context.SetTime(0.0)
        built.plant.SetPositionsAndVelocities(plant_context, built.initial_state)
        apply_model_error(scenario.model_error, built.plant, plant_context,
                          built.robot_instance)
        simulator.Initialize()
        state = controller.com_error_integral(controller.GetMyContextFromRoot(context))
        assert np.all(state == 0.0)
        simulator.AdvanceTo(0.3)
        finals.append(controller.com_error_integral(controller.GetMyContextFromRoot(context)))
    # The heavier robot sinks: reference - CoM > 0 integrates up (to about 1e-3 m s in 0.3 s).
    assert finals[0][2] > 5e-4
    assert np.array_equal(finals[0], finals[1])


# --- fault injection as data ------------------------------------------------------------------

def test_fault_draws_depend_on_seed_and_time_only():
    a, b = FaultSchedule(3, 1, 1e-3), FaultSchedule(3, 1, 1e-3)
    times = np.arange(0, 5000) * 1e-3
    forward = [a.uniform(t) for t in times]
    backward = [b.uniform(t) for t in times[::-1]][::-1]
    assert forward == backward
    assert forward != [FaultSchedule(4, 1, 1e-3).uniform(t) for t in times]


def test_dropped_and_stuck_samples_reach_a_reader_as_held_values():
    """SampleFaults between a signal (the time itself) and a 1 kHz reader that records what it
    reads at each tick, as the controller does: on a dropped tick it reads the previous tick's
    value, over the stuck window the value from before the window, otherwise the signal."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder, LeafSystem

    from drake_hid.control.faults import SampleFaults

    class Time(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("t", 1, lambda c, out: out.SetAtIndex(0, c.get_time()))

    class Reader(LeafSystem):
        """Reads at initialisation (as the controller does) and at every tick."""

        def __init__(self):
            super().__init__()
            self.read = []
            self.initial = None
            self.port = self.DeclareVectorInputPort("u", 1)
            self.DeclarePeriodicDiscreteUpdateEvent(1e-3, 0.0, self._tick)
            self.DeclareInitializationDiscreteUpdateEvent(self._start)
            self.DeclareDiscreteState(1)

        def _start(self, context, state):
            self.initial = self.port.Eval(context)[0]

        def _tick(self, context, state):
            self.read.append((context.get_time(), self.port.Eval(context)[0]))

    # A stuck window from t = 0: the reader's initialisation and first tick still see the
    # signal (there is nothing older to hold), then it sticks at that first value.
    early = FaultsConfig(seed=5, state_stuck_start_s=0.0, state_stuck_duration_s=0.01)
    builder = DiagramBuilder()
    clock = builder.AddSystem(Time())
    faults = builder.AddSystem(SampleFaults(1, early, 1e-3))
    reader = builder.AddSystem(Reader())
    builder.Connect(clock.get_output_port(), faults.get_input_port())
    builder.Connect(faults.get_output_port(), reader.get_input_port())
    diagram = builder.Build()
    diagram_context = diagram.CreateDefaultContext()
    diagram_context.SetTime(0.0)
    simulator = Simulator(diagram, diagram_context)
    simulator.AdvanceTo(0.02)
    assert reader.initial == 0.0
    read = np.array(reader.read)
    assert np.all(read[:10, 1] == 0.0) and read[10, 1] == pytest.approx(0.010, abs=1e-12)

    config = FaultsConfig(seed=5, state_dropout_rate=0.1, state_stuck_start_s=0.2,
                          state_stuck_duration_s=0.02)
    builder = DiagramBuilder()
    clock = builder.AddSystem(Time())
    faults = builder.AddSystem(SampleFaults(1, config, 1e-3))
    reader = builder.AddSystem(Reader())
    builder.Connect(clock.get_output_port(), faults.get_input_port())
    builder.Connect(faults.get_output_port(), reader.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.3)
    times, read = np.array(reader.read).T
    ticks = np.round(times / 1e-3).astype(int)
    assert np.array_equal(ticks, np.arange(300))
    # The dropout draws as faults.py documents them: uniform, seeded by (seed, stream 2, block).
    dropped = np.random.default_rng([5, 2, 0]).random(4096)[ticks] < 0.1
    stuck = (ticks >= 200) & (ticks < 220)
    expected = np.zeros(300)
    for k in range(300):
        holds = k > 0 and (dropped[k] or stuck[k])
        expected[k] = expected[k - 1] if holds else times[k]
    assert np.array_equal(read, expected)
    assert np.all(read[200:220] == read[199]) and read[199] == pytest.approx(0.199, abs=1e-12)
    assert 10 < np.sum(dropped & ~stuck) < 60  # about 10 % of 280 ticks


def test_on_the_robots_loop_the_joint_sensor_samples_drop():
    scenario = load_scenario(SCENARIOS, "momentum_balance", (
        "{sensors: {enabled: true}, estimator: {enabled: true}, "
        "faults: {state_dropout_rate: 0.1}}"))
    built = build_diagram(scenario)
    faults = built.diagram.GetSubsystemByName("state_faults")
    estimator = built.diagram.GetSubsystemByName("state_estimator")
    sources = {(system.get_name(), built.diagram.GetSubsystemByName(system.get_name())
                .get_input_port(index).get_name()): source.get_name()
               for (system, index), (source, _) in built.diagram.connection_map().items()}
    assert sources[("state_estimator", "joint_state")] == "state_faults"
    assert sources[("state_faults", "signal")] == "joint_sensors"
    assert sources[("hierarchical_controller", "estimated_state")] == "state_estimator"
    assert faults.get_input_port().size() == estimator.GetInputPort("joint_state").size()


def test_the_scenario_puts_the_sample_faults_before_the_controller():
    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{faults: {state_dropout_rate: 0.1}}")
    built = build_diagram(scenario)
    faults = built.diagram.GetSubsystemByName("state_faults")
    assert faults.config == scenario.faults
    sources = {(system.get_name(), index): source.get_name()
               for (system, index), (source, _) in built.diagram.connection_map().items()}
    controller = built.controller
    state_port = controller.GetInputPort("estimated_state").get_index()
    assert sources[("hierarchical_controller", state_port)] == "state_faults"
    assert faults.get_input_port().size() == built.plant.num_multibody_states()


def test_actuator_saturation_caps_the_applied_torques():
    scenario = load_scenario(SCENARIOS, "momentum_balance", (
        "{duration_s: 0.3, faults: {torque_limit_fraction: 0.05}}"))
    result = run_scenario(scenario)
    limits = result.built.controller.robot.torque_limits
    applied = result.logs["applied_torque"]
    assert np.all(np.abs(applied) <= 0.05 * limits + 1e-9)
    assert np.max(np.abs(applied) / limits) == pytest.approx(0.05, rel=1e-9)


def test_fault_settings_are_checked_at_load():
    for text, key in [("{faults: {solver_failure_rate: 1.5}}", "faults.solver_failure_rate"),
                      ("{faults: {seed: -1}}", "faults.seed"),
                      ("{faults: {torque_limit_fraction: 0}}", "faults.torque_limit_fraction"),
                      ("{monitor: {max_tilt_rad: 0}}", "monitor.max_tilt_rad"),
                      ("{model_error: {mass_scale: 0}}", "model_error.mass_scale")]:
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
            load_scenario(SCENARIOS, "momentum_balance", text)
    assert FaultsConfig().validate() is None
