"""The capture planner (`drake_hid.control.capture`) and its planar model (`drake_hid.robot.planar`).

The planar model is checked against MultibodyPlant.CalcInverseDynamics on the full plant (the
push-capture study's independent check, `docs/studies/push_capture/validate.py`). A plan made
from the state 40 ms after the torso-front 9.5 Ns push is checked, knot by knot, against the
nonlinear model and the limits it claims to keep. The system is checked in a diagram: it
changes only the CoM x, z references and, standing still, leaves them where they were.
"""

import pathlib
import re
import sys

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, SolverOptions
from pydrake.systems.analysis import Simulator

from drake_hid.control.capture import CapturePlannerConfig, PlanarSqp, PlanLimits
from drake_hid.errors import ScenarioError
from drake_hid.robot import planar
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario, validate
from drake_hid.sim.simulation import run_scenario

REPO = pathlib.Path(__file__).resolve().parent.parent
EXPERIMENTS = REPO / "diagrams" / "experiments.yaml"
sys.path.insert(0, str(REPO / "docs" / "studies" / "push_capture"))

# The planar state (AFE, KFE, HFE) [rad], [rad/s] of push_recovery's stance and 40 ms after the
# torso-front 9.5 Ns push (logged by `drake-hid run ... --log`, docs/studies/push_capture).
Q_STANCE = np.array([0.34340522, 0.69817623, 0.11791337])
Q_PUSHED = np.array([0.33934501, 0.69709855, 0.08694954])
V_PUSHED = np.array([-0.17041922, -0.14759889, -1.56624876])


@pytest.fixture(scope="module")
def model():
    plant, _ = planar.make_plant()
    return planar.PlanarModel(planar.read_params(plant))


def test_planar_inverse_dynamics_match_drake(model):
    """At random planar states of the full 14-DoF plant (both legs equal, soles flat), the
    planar joint torques and ground wrench equal CalcInverseDynamics' (split between the
    soles) within 1e-6 N m / N, and its CoM and angular momentum the plant's within 1e-9."""
    import validate

    full, full_instance = planar.make_plant()
    context = full.CreateDefaultContext()
    rng = np.random.default_rng(4)
    P = model.params
    for _ in range(5):
        q = rng.uniform(P.q_lower + 0.1, P.q_upper - 0.1)
        v, a = rng.uniform(-2, 2, 3), rng.uniform(-20, 20, 3)
        vdot = validate.set_planar(full, context, model, q, v, a)
        expected, residual = validate.full_inverse_dynamics(full, context, vdot, 0.0)
        assert residual < 1e-6
        np.testing.assert_allclose(model.outputs(q, v, a), expected, atol=1e-6)
        np.testing.assert_allclose(model.centroidal(q, v),
                                   validate.full_centroidal(full, context, full_instance),
                                   atol=1e-9)


@pytest.fixture(scope="module")
def converged_plan(model):
    """A plan from the pushed state, relinearised 40 times (the closed loop makes one QP per
    replan; here the plan is taken close to the SQP's fixed point)."""
    config = CapturePlannerConfig(enabled=True)
    scenario = load_scenario(EXPERIMENTS, "push_recovery")
    limits = PlanLimits.from_hierarchy(scenario.controller, config.cop_margin_m)
    sqp = PlanarSqp(model, Q_STANCE, config, limits)
    plan = np.tile(np.r_[Q_STANCE, np.zeros(6)], (sqp.n, 1))
    steps = []
    for _ in range(40):
        new, slack = sqp.solve(Q_PUSHED, V_PUSHED, plan)
        assert new is not None
        steps.append(float(np.abs(new - plan).max()))
        plan = new
    return sqp, plan, slack, steps


def test_plan_converges_and_starts_at_the_measured_state(converged_plan):
    """The SQP converges: over 40 relinearisations the largest change of a knot shrinks below
    1e-3 rad/s^2 (a change of h^2 a = 1.6e-6 rad in q), having shrunk every 10 steps; the
    plan starts at the measured state and uses no slack (1e-9)."""
    sqp, plan, slack, steps = converged_plan
    assert steps[-1] < 1e-3, steps
    assert all(later < earlier for earlier, later in zip(steps[:-1:10], steps[10::10])), steps
    np.testing.assert_allclose(plan[0, :6], np.r_[Q_PUSHED, V_PUSHED], atol=1e-9)
    assert slack < 1e-9


def test_plan_is_the_exact_integral_of_its_accelerations(converged_plan):
    """Between knots q and v are the exact integrals of the piecewise linear a (1e-9), and
    `at` reproduces the knots (1e-12)."""
    sqp, plan, _, _ = converged_plan
    h = sqp.h
    for k in range(sqp.n - 1):
        q, v, a = plan[k, :3], plan[k, 3:6], plan[k, 6:]
        a1 = plan[k + 1, 6:]
        np.testing.assert_allclose(plan[k + 1, :3], q + h * v + h * h * (2 * a + a1) / 6,
                                   atol=1e-9)
        np.testing.assert_allclose(plan[k + 1, 3:6], v + h * (a + a1) / 2, atol=1e-9)
        for got, want in zip(sqp.at(plan, k * h), (q, v, a)):
            np.testing.assert_allclose(got, want, atol=1e-12)


def test_plan_between_knots_is_the_integral_of_its_accelerations(converged_plan):
    """Between knots `at` gives the integrals of the piecewise linear a: against a
    trapezoidal integration of a on a 0.1 ms grid (1e-7 rad, 1e-7 rad/s); past the horizon it
    holds the last knot at rest."""
    sqp, plan, _, _ = converged_plan
    h, n = sqp.h, sqp.n
    t = np.linspace(0.0, (n - 1) * h, (n - 1) * 400 + 1)
    knots = np.arange(n) * h
    a = np.stack([np.interp(t, knots, plan[:, 6 + j]) for j in range(3)], axis=1)
    dt = t[1] - t[0]
    v = plan[0, 3:6] + np.vstack([np.zeros(3), np.cumsum((a[1:] + a[:-1]) / 2 * dt, axis=0)])
    q = plan[0, :3] + np.vstack([np.zeros(3), np.cumsum((v[1:] + v[:-1]) / 2 * dt, axis=0)])
    for i in range(57, len(t), 397):           # off the knots
        got_q, got_v, got_a = sqp.at(plan, t[i])
        np.testing.assert_allclose(got_q, q[i], atol=1e-7)
        np.testing.assert_allclose(got_v, v[i], atol=1e-7)
        np.testing.assert_allclose(got_a, a[i], atol=1e-12)
    q_end, v_end, a_end = sqp.at(plan, n * h + 0.5)
    np.testing.assert_array_equal(q_end, plan[-1, :3])
    assert not np.any(v_end) and not np.any(a_end)


def test_plan_keeps_the_limits(converged_plan, model):
    """At every knot, evaluated with the nonlinear model: the CoP inside the margin-shrunk
    interval (0.1 mm), friction and a positive normal force (0.1 N), torques within limits, the
    joint ranges padded as the barrier pads them and the barrier itself (1e-6), speeds within
    the URDF's. The plan catches the push: its end is at rest (0.01 rad/s) and its CoP reaches
    the heel bound (0.1 mm)."""
    sqp, plan, _, _ = converged_plan
    L, P = sqp.limits, model.params
    cops = []
    for zk in plan:
        q, v, a = zk[:3], zk[3:6], zk[6:]
        tau, fx, fz, moment = np.split(model.outputs(q, v, a), [3, 4, 5])
        fx, fz, moment = fx[0], fz[0], moment[0]
        assert fz > 0.1
        cop = -moment / fz
        cops.append(cop)
        assert L.x_heel - 1e-4 <= cop <= L.x_toe + 1e-4
        assert abs(fx) <= L.mu * fz + 0.1
        assert np.all(np.abs(tau) <= P.tau_max + 1e-6)
        assert np.all(q >= sqp.q_lo - 1e-6) and np.all(q <= sqp.q_hi + 1e-6)
        assert np.all(a >= -L.gain * np.tanh(q - sqp.q_lo) - 1e-6)
        assert np.all(a <= -L.gain * np.tanh(q - sqp.q_hi) + 1e-6)
        assert np.all(np.abs(v) <= P.v_max + 1e-6)
    assert np.abs(plan[-1, 3:6]).max() < 0.01
    assert min(cops) < L.x_heel + 1e-4


def test_plan_equals_a_tight_clarabel_solve(converged_plan, model):
    """The planner's QP settings (CLARABEL_OPTIONS) give the plan a tight Clarabel solve of the
    same QP gives (tolerances 1e-11, iterative refinement on): from the pushed state, about
    the stance and about the converged plan shifted by a period, the CoM references at every
    knot agree within 1e-4 m and 1e-3 m/s (951 QPs recorded in push runs: at most 4.7e-5 m,
    4.7e-4 m/s), the slack within 1e-9, and neither solve needs the widened bounds."""
    sqp, plan, _, _ = converged_plan
    tight = SolverOptions()
    for name, value in dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11,
                            max_iter=400).items():
        tight.SetOption(ClarabelSolver.id(), name, value)
    own = sqp.options
    guesses = (np.tile(np.r_[Q_STANCE, np.zeros(6)], (sqp.n, 1)), sqp.shifted(plan, 0.02))
    try:
        for guess in guesses:
            solved = {}
            for name, options in (("own", own), ("tight", tight)):
                sqp.options = options
                solved[name] = sqp.solve(Q_PUSHED, V_PUSHED, guess)
                assert solved[name][0] is not None and not sqp.relaxed
            references = {name: np.array([model.centroidal(k[:3], k[3:6])[:4] for k in p])
                          for name, (p, _) in solved.items()}
            difference = np.abs(references["own"] - references["tight"])
            assert difference[:, :2].max() < 1e-4 and difference[:, 2:].max() < 1e-3
            assert abs(solved["own"][1] - solved["tight"][1]) < 1e-9
    finally:
        sqp.options = own


def test_limits_come_from_the_hierarchy():
    """The plan's CoP interval, friction pyramid, torque share and barrier are the scenario's
    tasks' (1e-12)."""
    scenario = load_scenario(EXPERIMENTS, "push_recovery",
                             "{controller: !Hierarchical {levels: [{name: c, tasks: ["
                             "!CenterOfPressure {x_range_m: [-0.06, 0.1], shrink: 0.5}, "
                             "!Friction {coefficient: 0.5, inner: true}, "
                             "!TorqueLimits {fraction: 0.25}, "
                             "!JointAccelerationLimits {gain: 30, padding_rad: 0.05}]}]}}")
    limits = PlanLimits.from_hierarchy(scenario.controller, 0.01)
    assert (limits.x_heel, limits.x_toe) == pytest.approx((0.02 - 0.04 + 0.01,
                                                           0.02 + 0.04 - 0.01))
    # the inscribed pyramid's mu, as FrictionTask's
    assert limits.mu == pytest.approx(0.5 / np.sqrt(2))
    assert (limits.gain, limits.padding, limits.torque_fraction) == (30, 0.05, 0.25)


def test_planner_in_the_diagram_changes_only_the_com_x_z():
    """Standing still for 0.2 s with the planner: every replan succeeds without slack (1e-9),
    the robot does not fall, and at the end the planner's output equals its input except the
    CoM x, z entries, whose positions are within 1 mm of the scenario's."""
    scenario = load_scenario(EXPERIMENTS, "push_recovery", "{duration_s: 0.2, pushes: []}")
    built = build_diagram(scenario)
    result = run_scenario(scenario, built=built)
    planner = result.summary["capture_planner"]
    assert not result.summary["fell"]
    # replans at 0, 0.02, ..., 0.18 s: the one at 0.2 s would come after the run's end
    assert planner["failures"] == 0 and planner["replans"] == 10
    assert planner["max_slack"] < 1e-9

    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(
        built.plant.GetMyMutableContextFromRoot(context), built.initial_state)
    simulator.AdvanceTo(0.2)
    system = built.extras["capture_planner"]
    own = system.GetMyContextFromRoot(context)
    given = system.GetInputPort("references").Eval(own)
    out = system.GetOutputPort("references").Eval(own)
    lay = built.controller.reference_layout
    changed = np.zeros(lay.size, bool)
    for block in (lay.com_position, lay.com_velocity, lay.com_acceleration):
        changed[[block.start, block.start + 2]] = True
    np.testing.assert_array_equal(out[~changed], given[~changed])
    position = [lay.com_position.start, lay.com_position.start + 2]
    np.testing.assert_allclose(out[position], given[position], atol=1e-3)
    # and the x, z entries are the plan's (not the input passed through)
    xd = own.get_discrete_state(system.state_index).get_value()
    assert xd[system.START] >= 0
    plan = xd[system.HEADER:].reshape(system.sqp.n, 9)
    q, v, _ = system.sqp.at(plan, context.get_time() - xd[system.START])
    com = system.model.centroidal(q, v)
    np.testing.assert_allclose(out[position], com[:2] + xd[system.OFFSET], atol=1e-12)
    np.testing.assert_allclose(out[[lay.com_velocity.start, lay.com_velocity.start + 2]],
                               com[2:4], atol=1e-12)


@pytest.mark.parametrize("text,key", [
    ("{capture_planner: {knots: 1}}", "capture_planner.knots"),
    ("{capture_planner: {period_s: 0.0}}", "capture_planner.period_s"),
    ("{capture_planner: {posture_weight: -1.0}}", "capture_planner.posture_weight"),
    ("{capture_planner: {period_s: 5.0}}", "capture_planner.period_s"),
    ("{robot: {variant: 25dof, weld_torso: false}}", "capture_planner needs robot"),
    ("{controller: !Orthogonal {}}", "capture_planner needs controller"),
    ("{ground: {slope_rad: 0.1}}", "ground.slope_rad"),
    ("{capture_planner: {knots: 500}}", "capture_planner.knots"),
    ("{capture_planner: {period_s: 0.0005}}", "capture_planner.period_s"),
    ("{capture_planner: {cop_margin_m: 0.06}}", "capture_planner.cop_margin_m"),
    ("{references: {keyframes: [{time_s: 1.0, com_offset_m: [0, 0, -0.02]}]}}",
     r"references.keyframes[0].com_offset_m"),
    ("{references: {keyframes: [{time_s: 1.0, contact: [true, false], force_share: [1, 0]}]}}",
     r"references.keyframes[0].contact"),
    ("{references: {com_sine: {amplitude_m: [0, 0, 0.02], frequency_hz: 0.3}}}",
     "references.com_sine.amplitude_m"),
])
def test_bad_planner_settings_are_refused(text, key):
    """Settings the planner cannot run with are refused at load, naming the key."""
    with pytest.raises(ScenarioError, match=re.escape(key)):
        load_scenario(EXPERIMENTS, "push_recovery", text)


def test_knots_must_be_an_integer():
    """knots set from Python as a float is refused by name (YAML makes it an int)."""
    scenario = load_scenario(EXPERIMENTS, "push_recovery")
    scenario.capture_planner.knots = 30.0
    with pytest.raises(ScenarioError, match=r"capture_planner\.knots must be an integer"):
        validate(scenario)


def test_non_finite_state_is_refused():
    """A replan from a non-finite state raises SignalError naming the input, the time and the
    value, instead of passing NaN references on."""
    from drake_hid.errors import SignalError

    scenario = load_scenario(EXPERIMENTS, "push_recovery", "{duration_s: 0.05, pushes: []}")
    built = build_diagram(scenario)
    system = built.extras["capture_planner"]
    context = system.CreateDefaultContext()
    state = np.array(built.initial_state, float)
    state[3] = np.nan
    system.GetInputPort("state").FixValue(context, state)
    system.GetInputPort("references").FixValue(
        context, np.zeros(built.controller.reference_layout.size))
    with pytest.raises(SignalError, match=r"capture_planner input state is not finite at t = 0"):
        system.EvalUniquePeriodicDiscreteUpdate(context)


def test_a_joint_that_cannot_stop_in_the_padding_widens_the_bounds(model):
    """The knee 0.057 rad above its URDF limit and closing at 1.9 rad/s (a state of the
    torso-back-high 9.5 Ns run): no plan keeps the padded range, so the QP is solved again with
    the URDF's limits, which every knot keeps (1e-6)."""
    config = CapturePlannerConfig(enabled=True)
    scenario = load_scenario(EXPERIMENTS, "push_recovery")
    limits = PlanLimits.from_hierarchy(scenario.controller, config.cop_margin_m)
    sqp = PlanarSqp(model, Q_STANCE, config, limits)
    q0 = np.array([-0.10056383, 0.06657905, 1.29250601])
    v0 = np.array([-1.05078463, -1.8976182, 2.85626296])
    plan, slack = sqp.solve(q0, v0, np.tile(np.r_[q0, np.zeros(6)], (sqp.n, 1)))
    assert plan is not None and sqp.relaxed
    assert np.all(plan[:, :3] >= model.params.q_lower - 1e-6)
    assert np.all(plan[:, :3] <= model.params.q_upper + 1e-6)
    assert plan[:, 1].min() < sqp.q_lo[1]        # it does use the padding
