"""`estimator.joint_velocities: stance`: the EKF's joint velocities corrected, by the least
change, to keep the stance soles still at the filter's base velocity. Checked against
independent computations: the constraint through the simulated plant's own Jacobians, the
change orthogonal to the legs' null space (an SVD), the base and a swing leg untouched."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from drake_hid.errors import ModelError, ScenarioError
from drake_hid.robot.model import SOLE_FRAMES
from drake_hid.sensors.ekf_estimator import sole_chains, stance_joint_velocities
from drake_hid.sim import experiments
from drake_hid.sim.builder import build_diagram, make_controller_plant
from drake_hid.sim.scenario import load_scenario

SCENARIOS = experiments.DIAGRAMS_DIR / "scenarios.yaml"


@pytest.fixture(scope="module")
def legs():
    """The controller's plant of momentum_balance, a Context, its sole frames and their
    chains."""
    plant = make_controller_plant(load_scenario(SCENARIOS, "momentum_balance", "{}"))
    soles = [plant.GetFrameByName(name) for name in SOLE_FRAMES]
    return (plant, plant.CreateDefaultContext(), soles,
            sole_chains(plant, plant.GetBodyByName("pelvis"), soles))


def random_states(plant, seed, count, spread=0.2):
    """`count` states [q; v]: the default positions plus `spread` normal noise (the quaternion
    normalised) and standard normal velocities."""
    rng = np.random.default_rng(seed)
    nq, nv = plant.num_positions(), plant.num_velocities()
    default = plant.GetPositions(plant.CreateDefaultContext())
    for _ in range(count):
        q = default + spread * rng.standard_normal(nq)
        q[:4] /= np.linalg.norm(q[:4])
        yield np.concatenate([q, rng.standard_normal(nv)])


def sole_jacobians(plant, context, names):
    world = plant.world_frame()
    return np.vstack([plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, plant.GetFrameByName(name), np.zeros(3), world, world)
        for name in names])


@pytest.mark.parametrize("stance", [(1.0, 1.0), (1.0, 0.0)])
def test_the_correction_is_the_least_change_that_keeps_the_soles_still(legs, stance):
    plant, context, soles, chains = legs
    nq = plant.num_positions()
    for x in random_states(plant, seed=3, count=5):
        corrected = x.copy()
        stance_joint_velocities(plant, context, soles, chains, np.array(stance), corrected, nq)
        standing = [name for name, s in zip(SOLE_FRAMES, stance) if s > 0.5]
        other = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(other, corrected)
        J = sole_jacobians(plant, other, standing)
        v, v_new = x[nq:], corrected[nq:]
        assert np.max(np.abs(J @ v_new)) <= 1e-10 * max(1.0, np.max(np.abs(J @ v)))
        np.testing.assert_array_equal(corrected[:nq], x[:nq])
        np.testing.assert_array_equal(v_new[:6], v[:6])
        # least change: orthogonal to every joint motion that moves no stance sole
        _, s, Vt = np.linalg.svd(J[:, 6:])
        null = Vt[np.sum(s > 1e-9 * s[0]):]
        assert np.max(np.abs(null @ (v_new[6:] - v[6:]))) <= 1e-10 * np.max(np.abs(v))
        if stance == (1.0, 0.0):
            right = [plant.get_joint(j).velocity_start() for j in plant.GetJointIndices()
                     if plant.get_joint(j).name().startswith("R_")]
            assert len(right) == 7
            np.testing.assert_array_equal(v_new[right], v[right])


def test_the_chains_are_the_soles_non_zero_joint_columns(legs):
    """`sole_chains` by the tree's topology against the Jacobians' sparsity: at random
    configurations each sole's joint columns are non-zero exactly on its chain, and the two
    chains share no column."""
    plant, context, _, chains = legs
    assert chains.shape == (2, 7)
    assert not (set(chains[0]) - {-1}) & (set(chains[1]) - {-1})
    for x in random_states(plant, seed=5, count=3, spread=0.3):
        plant.SetPositions(context, x[:plant.num_positions()])
        for k, name in enumerate(SOLE_FRAMES):
            J = sole_jacobians(plant, context, [name])
            non_zero = np.flatnonzero(np.any(J[:, 6:] != 0.0, axis=0)) + 6
            np.testing.assert_array_equal(non_zero, chains[k])


def test_soles_that_share_a_joint_or_hang_elsewhere_are_refused(legs):
    plant, _, (left, right), _ = legs
    with pytest.raises(ModelError, match=r"sole frames 'l_sole' and 'l_sole' share the joint"):
        sole_chains(plant, plant.GetBodyByName("pelvis"), [left, left])
    with pytest.raises(ModelError, match=r"needs sole frame 'r_sole' below the floating base "
                                         r"'l_thigh'"):
        sole_chains(plant, plant.GetBodyByName("l_thigh"), [left, right])


@pytest.mark.parametrize("stance", [(1.0, 1.0), (0.0, 1.0)])
def test_the_per_sole_solve_is_numpys_least_squares_on_the_stacked_legs(legs, stance):
    """The kernel's one minimum-norm solve per sole against numpy's `lstsq` on the stance
    soles' stacked joint columns (the whole problem at once, by an SVD), within 1e-10 of the
    velocities' size: the kernel's normal equations carry the legs' condition number squared
    (the blocks' condition numbers here 13-300) times the rounding error."""
    plant, context, soles, chains = legs
    nq = plant.num_positions()
    for x in random_states(plant, seed=11, count=5):
        q = x[:nq]
        corrected = x.copy()
        stance_joint_velocities(plant, context, soles, chains, np.array(stance), corrected, nq)
        other = plant.CreateDefaultContext()
        plant.SetPositions(other, q)
        J = sole_jacobians(plant, other, [n for n, s in zip(SOLE_FRAMES, stance) if s > 0.5])
        expected = x[nq:].copy()
        expected[6:] -= np.linalg.lstsq(J[:, 6:], J @ x[nq:], rcond=None)[0]
        np.testing.assert_allclose(corrected[nq:], expected, rtol=0,
                                   atol=1e-10 * np.max(np.abs(x[nq:])))


def test_a_straight_leg_takes_the_least_squares_solve(legs):
    """Both knees straight and every joint at zero: each leg's block has rank 5, the kernel's
    Cholesky factor is refused and the sole's problem is solved by least squares: the result
    is numpy's minimum-norm `lstsq` on the stacked legs (within 1e-10), finite, and leaves the
    soles' velocity the least-squares residual only."""
    plant, context, soles, chains = legs
    nq, nv = plant.num_positions(), plant.num_velocities()
    q = np.zeros(nq)
    q[0] = 1.0
    plant.SetPositions(context, q)
    for name in SOLE_FRAMES:
        assert np.linalg.matrix_rank(sole_jacobians(plant, context, [name])[:, 6:]) == 5
    v = np.random.default_rng(2).standard_normal(nv)
    x = np.concatenate([q, v])
    corrected = x.copy()
    stance_joint_velocities(plant, context, soles, chains, np.ones(2), corrected, nq)
    plant.SetPositions(context, q)
    J = sole_jacobians(plant, context, SOLE_FRAMES)
    expected = v.copy()
    expected[6:] -= np.linalg.lstsq(J[:, 6:], J @ v, rcond=None)[0]
    assert np.all(np.isfinite(corrected))
    np.testing.assert_allclose(corrected[nq:], expected, rtol=0, atol=1e-10 * np.max(np.abs(v)))


def test_on_the_seed_loop_the_estimate_keeps_both_soles_still():
    """On the seed's loop standing (both soles in stance), the estimator's output (the loop's
    default, `joint_velocities: stance`) moves the soles at no velocity through the simulated
    plant's Jacobians, while the encoders' velocities alone (`encoders`) move them."""
    def estimate(text):
        scenario = load_scenario(SCENARIOS, "momentum_balance",
                                 "{loop: seed, duration_s: 0.3%s}" % text)
        built = build_diagram(scenario)
        simulator = Simulator(built.diagram)
        simulator.AdvanceTo(0.25)
        estimator = built.extras["estimator"]
        x = estimator.GetOutputPort("estimated_state").Eval(
            estimator.GetMyContextFromRoot(simulator.get_context()))
        plant = built.plant
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, x)
        return sole_jacobians(plant, context, SOLE_FRAMES) @ x[plant.num_positions():]

    corrected = estimate("")
    encoders = estimate(", estimator: {joint_velocities: encoders}")
    assert np.max(np.abs(corrected)) <= 1e-9
    assert np.max(np.abs(encoders)) > 1e-4


@pytest.mark.parametrize("text, message", [
    ("{estimator: {enabled: true, kind: ekf, joint_velocities: filtered}}",
     r"estimator.joint_velocities must be one of 'encoders', 'stance', got 'filtered'"),
    ("{estimator: {enabled: true, kind: complementary, joint_velocities: stance}}",
     r"estimator.joint_velocities 'stance' needs estimator.kind 'ekf'"),
    # the seed's loop sets stance with its EKF: swapping its filter back says what to write
    ("{loop: seed, estimator: {kind: complementary}}",
     r"needs estimator.kind 'ekf' .* got 'complementary'; with kind 'complementary' write "
     r"joint_velocities: encoders \(`loop: seed` sets stance with its EKF\)"),
])
def test_bad_joint_velocity_sources_are_named(text, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario(SCENARIOS, "momentum_balance", text)


def test_the_seed_loop_takes_the_complementary_filter_on_the_encoders_velocities():
    scenario = load_scenario(SCENARIOS, "momentum_balance", "{loop: seed, estimator: {kind: "
                             "complementary, joint_velocities: encoders}}")
    assert scenario.estimator.kind == "complementary"
    assert scenario.estimator.joint_velocities == "encoders" and scenario.delay_ticks == 1
