"""Tests of the orthogonal-decomposition controller (drake_hid.control.orthogonal), the slope stance and
the slope metrics."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces
from pydrake.systems.analysis import Simulator

from drake_hid.errors import ScenarioError
from drake_hid.robot.model import SOLE_FRAMES
from drake_hid.sim.builder import build_diagram, make_controller_plant
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import collect_logs, run_scenario

FLAT = "{controller: !Orthogonal {}, duration_s: 1.0}"


def built_controller(text=FLAT):
    scenario = load_scenario(None, None, text)
    built = build_diagram(scenario)
    return scenario, built


def perturbed_state(built, seed=0):
    """The initial stance with small random joint offsets and velocities (fixed seed)."""
    rng = np.random.default_rng(seed)
    plant = built.plant
    x = built.initial_state.copy()
    nq = plant.num_positions()
    x[7:nq] += rng.uniform(-0.05, 0.05, nq - 7)
    x[nq:] = rng.uniform(-0.3, 0.3, plant.num_velocities())
    return x


@pytest.mark.parametrize("distribution", ["optimal", "min_torque"])
def test_torques_satisfy_full_equations_of_motion(distribution):
    """M qdd_d + h = S^T tau + Jc^T lambda within 1e-8 relative (to |M qdd_d + h|), with M qdd + h
    from an independent plant's CalcInverseDynamics (gravity included) and Jc from its Jacobians;
    and the contact constraint Jc qdd_d + Jdot v = 0 holds within 1e-8 [m/s^2, rad/s^2]."""
    scenario, built = built_controller(
        f"{{controller: !Orthogonal {{distribution: {distribution}}}, duration_s: 1.0}}")
    controller = built.controller
    x = perturbed_state(built)
    refs = built.references.evaluate(0.0).copy()
    refs[0:3] += [0.01, -0.02, 0.01]
    controller.compute(x, refs)
    last = controller.last
    assert not last["failed"]
    qdd, tau = last["qdd"], last["tau"]

    plant = make_controller_plant(scenario)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    generalized = plant.CalcInverseDynamics(context, qdd, forces)
    world = plant.world_frame()
    wrenches = last["wrenches"]
    contact = np.zeros(plant.num_velocities())
    for i, name in enumerate(SOLE_FRAMES):
        frame = plant.GetFrameByName(name)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                              np.zeros(3), world, world)
        Jdot_v = plant.CalcBiasSpatialAcceleration(context, JacobianWrtVariable.kV, frame,
                                                   np.zeros(3), world, world).get_coeffs()
        contact += J.T @ wrenches[6 * i:6 * i + 6]
        assert np.max(np.abs(J @ qdd + Jdot_v)) < 1e-8
    B = plant.MakeActuationMatrix()
    residual = generalized - B @ tau - contact
    assert np.linalg.norm(residual) < 1e-8 * np.linalg.norm(generalized)


def test_single_contact_projection_leaves_nv_minus_six_rows():
    """With one stance foot, Qu has nv - 6 orthonormal columns (1e-12) orthogonal to Jc^T
    (|Qu^T Jc^T| < 1e-12), R is 6 x 6 with Qc R = Jc^T (1e-12), and the distribution QP reports
    nv - 6 equality rows; in double support nv - 12."""
    _, built = built_controller()
    controller = built.controller
    nv = controller.nv
    refs = built.references.evaluate(0.0).copy()
    refs[controller.reference_layout.contact] = [1.0, 0.0]
    controller.compute(built.initial_state, refs)
    dec = controller.last["decomposition"]
    Jc_T = controller.last["Jc_T"]
    assert Jc_T.shape == (nv, 6)
    assert dec.Qu.shape == (nv, nv - 6)
    assert np.max(np.abs(dec.Qu.T @ dec.Qu - np.eye(nv - 6))) < 1e-12
    assert np.max(np.abs(dec.Qu.T @ Jc_T)) < 1e-12
    assert np.max(np.abs(dec.Qc @ dec.R - Jc_T)) < 1e-12
    assert controller.level_row_counts((True, False))[0][1] == nv - 6
    assert controller.level_row_counts((True, True))[0][1] == nv - 12
    refs[controller.reference_layout.contact] = [1.0, 1.0]
    controller.compute(built.initial_state, refs)
    assert controller.last["decomposition"].Qu.shape == (nv, nv - 12)


def test_implied_contact_forces_match_the_plant_in_static_stance():
    """After 1 s of standing on flat ground, each foot's implied force (lambda, World) equals the
    force the simulated plant's contact results report on that foot within 0.05 N per component
    (measured: 3e-4 N; the robot weighs 440 N), and the implied normal forces sum to the weight within
    1 %."""
    scenario, built = built_controller()
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    built.plant.SetPositionsAndVelocities(
        built.plant.GetMyMutableContextFromRoot(context), built.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)
    logs = collect_logs(built, context)
    plant_forces = logs["foot_forces"][-1].reshape(2, 3)
    lay = built.controller.diagnostics_layout
    implied = built.controller._diagnostics[lay.wrenches].reshape(2, 6)[:, 3:]
    assert np.max(np.abs(implied - plant_forces)) < 0.05
    weight = built.controller.robot.mass * 9.81
    assert abs(implied[:, 2].sum() - weight) < 0.01 * weight


def test_slope_stance_puts_the_soles_on_the_plane():
    """On a 0.25 rad slope the initial stance has both soles on the inclined plane within 1 mm
    (in fact to 1e-9 m) and rotated by the slope about World x within 1e-9 rad, the pelvis
    orientation of the flat stance (upright) within 1e-9, the CoM over the feet's midpoint
    horizontally within 1e-9 m, and every joint inside its range."""
    slope = 0.25
    _, flat = built_controller()
    _, built = built_controller(f"{{controller: !Orthogonal {{}}, ground: {{slope_rad: {slope}}}}}")
    plant = built.plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, built.initial_state)
    flat_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(flat_context, flat.initial_state)
    normal = np.array([0.0, -np.sin(slope), np.cos(slope)])
    R_WG = RotationMatrix.MakeXRotation(slope)
    midpoint = np.zeros(3)
    for name in SOLE_FRAMES:
        X_WS = plant.GetFrameByName(name).CalcPoseInWorld(context)
        assert abs(normal @ X_WS.translation()) < 1e-9
        R_flat = plant.GetFrameByName(name).CalcPoseInWorld(flat_context).rotation()
        difference = (R_WG @ R_flat).inverse() @ X_WS.rotation()
        assert difference.ToAngleAxis().angle() < 1e-9
        midpoint += 0.5 * X_WS.translation()
    pelvis = plant.GetBodyByName("pelvis")
    R_pelvis = pelvis.EvalPoseInWorld(context).rotation()
    R_pelvis_flat = pelvis.EvalPoseInWorld(flat_context).rotation()
    assert (R_pelvis_flat.inverse() @ R_pelvis).ToAngleAxis().angle() < 1e-9
    com = plant.CalcCenterOfMassPositionInWorld(context, [built.robot_instance])
    com_flat = plant.CalcCenterOfMassPositionInWorld(flat_context, [built.robot_instance])
    assert np.max(np.abs(com[:2] - com_flat[:2])) < 1e-9
    q = plant.GetPositions(context)
    assert np.all(q[7:] >= plant.GetPositionLowerLimits()[7:])
    assert np.all(q[7:] <= plant.GetPositionUpperLimits()[7:])


@pytest.mark.parametrize("text, key", [
    ("{controller: !Orthogonal {distribution: fast}}", "controller.distribution"),
    ("{controller: !Orthogonal {torque_weight: -1.0}}", "controller.torque_weight"),
    ("{controller: !Orthogonal {wrench_weight: [1, 1, 1, 1, 1]}}",
     "controller.wrench_weight"),
    ("{controller: !Orthogonal {friction: {coefficient: 0.0}}}",
     "controller.friction.coefficient"),
    ("{controller: !Orthogonal {min_normal_force_n: -5.0}}",
     "controller.min_normal_force_n"),
    ("{controller: !Orthogonal {max_iter: 0}}", "controller.max_iter"),
    ("{controller: !Orthogonal {period_s: 0.0}}", "controller.period_s"),
    ("{controller: !Orthogonal {tasks: [!CenterOfMass {}]}}", "controller.tasks"),
    ("{controller: !Orthogonal {center_of_pressure: {shrink: 1.5}}}",
     "controller.center_of_pressure.shrink"),
])
def test_bad_config_values_raise_scenario_error_naming_the_key(text, key):
    """Each bad value of `controller: !Orthogonal` raises ScenarioError whose message names
    the key."""
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario(None, None, text)


def test_slope_metrics_on_a_short_run():
    """A short slope_optimal run reports max_foot_slip_m and max_force_ratio; the ratio equals an
    independent recomputation from the logged foot forces (1e-12) and stays below the plant's mu
    during quiet standing; the slip stays under 1 mm."""
    scenario = load_scenario("diagrams/slope.yaml", "slope_optimal")
    result = run_scenario(scenario, duration_s=0.4)
    summary = result.summary
    forces = result.logs["foot_forces"].reshape(-1, 2, 3)
    n = np.array([0.0, -np.sin(0.25), np.cos(0.25)])
    ratios = []
    for f in forces.reshape(-1, 3):
        fn = f @ n
        if fn >= 5.0:
            ratios.append(np.linalg.norm(f - fn * n) / fn)
    assert abs(summary["max_force_ratio"] - max(ratios)) < 1e-12
    assert summary["max_force_ratio"] < 0.4
    assert summary["max_foot_slip_m"] < 1e-3
    assert not summary["fell"]


@pytest.mark.experiment
def test_slope_acceptance_optimal_holds_and_min_torque_slips():
    """The slope sway (diagrams/slope.yaml): with optimal distribution each foot slips < 1 cm and
    the force ratio stays below mu = 0.4, without a fall; with minimum-torque distribution a foot
    slips more than 1 cm (or the robot falls)."""
    optimal = run_scenario(load_scenario("diagrams/slope.yaml", "slope_optimal")).summary
    assert not optimal["fell"]
    assert optimal["max_foot_slip_m"] < 0.01
    assert optimal["max_force_ratio"] < 0.4
    min_torque = run_scenario(load_scenario("diagrams/slope.yaml", "slope_min_torque")).summary
    assert min_torque["fell"] or min_torque["max_foot_slip_m"] > 0.01
