"""Tier 1: the hand-position (reaching) PD (drake_hid.tasks.hand_position), on the 25-DoF model."""

import numpy as np
import pytest

from drake_hid.sim.builder import make_controller_plant
from drake_hid.errors import ScenarioError
from drake_hid.control.hierarchy import make_task
from drake_hid.robot.model import set_standing_pose
from drake_hid.tasks.base import ReferenceLayout
from drake_hid.robot.quantities import RobotQuantities

SOLES = ("l_sole", "r_sole")
HANDS = ("l_hand", "r_hand")
from drake_hid.sim.scenario import RobotConfig, Scenario
from drake_hid.tasks import HandPosition, VariableLayout

from conftest import central_difference, perturb


@pytest.fixture(scope="module")
def arms_plant():
    return make_controller_plant(Scenario(robot=RobotConfig(variant="25dof", weld_torso=False)))


@pytest.fixture(scope="module")
def arms_standing(arms_plant):
    context = arms_plant.CreateDefaultContext()
    set_standing_pose(arms_plant, context)
    return arms_plant.GetPositionsAndVelocities(context).copy()


def hand_velocity(plant, context, name):
    """The hand frame's translational velocity in World, straight from Drake."""
    return plant.GetFrameByName(name).CalcSpatialVelocityInWorld(context).translational()


def hand_position(plant, state, name):
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    return plant.GetFrameByName(name).CalcPoseInWorld(context).translation()


def test_rows_are_hand_acceleration_minus_the_pd_law(arms_plant, arms_standing, make_inputs,
                                                     bind):
    """At a perturbed state with the standing pose as nominal, each hand's 3 rows B y + b equal
    a_H - a_des for a random qdd: a_H the central difference (dt = 1e-6 s) of Drake's hand
    velocity along (q, v, vdot = qdd), a_des = a_ref + kp (p_nom + offset - p) + kd (v_ref - v)
    from Drake's frame pose and velocity; to 1e-5. The lambda columns are zero."""
    plant = arms_plant
    state = perturb(plant, arms_standing, seed=7)
    robot = RobotQuantities(plant, SOLES, hand_frames=HANDS)
    robot.update(state)
    lay = ReferenceLayout(2)
    refs = np.zeros(lay.size)
    refs[lay.contact] = 1.0
    refs[lay.force_share] = 0.5
    offsets = ([0.2, 0.05, 0.3], [0.1, -0.1, 0.2])
    velocities = ([0.1, 0.0, 0.2], [-0.2, 0.1, 0.0])
    accelerations = ([0.5, -0.3, 1.0], [0.0, 0.4, -0.6])
    for i in range(2):
        refs[lay.hand_offset[i]] = offsets[i]
        refs[lay.hand_velocity[i]] = velocities[i]
        refs[lay.hand_acceleration[i]] = accelerations[i]
    inputs = make_inputs(robot, refs, nominal_state=arms_standing)
    names = ("l_hand", "r_hand")
    inputs.nominal_hand_positions[:] = [hand_position(plant, arms_standing, n) for n in names]
    layout = VariableLayout(robot.nv, 2)
    config = HandPosition(kp=90.0, kd=15.0)
    task = make_task(config, layout, robot, (True, False), 9.81)
    assert task.num_eq == 6
    B, b, _, _ = bind(task)
    task.write(inputs)
    qdd = np.random.default_rng(43).normal(size=robot.nv)
    y = np.r_[qdd, np.zeros(12)]
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    assert np.all(B[:, robot.nv:] == 0.0)
    for i, name in enumerate(names):
        p = plant.GetFrameByName(name).CalcPoseInWorld(context).translation()
        v = hand_velocity(plant, context, name)
        a_des = (np.array(accelerations[i])
                 + config.kp * (inputs.nominal_hand_positions[i] + offsets[i] - p)
                 + config.kd * (np.array(velocities[i]) - v))
        a_H = central_difference(plant, state, lambda c: hand_velocity(plant, c, name), vdot=qdd)
        np.testing.assert_allclose((B @ y + b)[3 * i:3 * i + 3], a_H - a_des, rtol=0, atol=1e-5)


def test_one_hand_only_writes_three_rows(arms_plant, arms_standing, make_inputs, bind):
    """`hands: [right]` gives 3 rows, which at the nominal pose, at rest, with zero references
    ask for J qdd = -Jdot v = 0 (b = 0 to 1e-12)."""
    robot = RobotQuantities(arms_plant, SOLES, hand_frames=HANDS)
    robot.update(arms_standing)
    inputs = make_inputs(robot)
    inputs.nominal_hand_positions[1] = hand_position(arms_plant, arms_standing, "r_hand")
    task = make_task(HandPosition(hands=["right"]), VariableLayout(robot.nv, 2), robot,
                     (True, False), 9.81)
    assert task.num_eq == 3
    _, b, _, _ = bind(task)
    task.write(inputs)
    np.testing.assert_allclose(b, 0.0, atol=1e-12)


def test_a_model_without_hands_and_bad_entries_are_refused_by_name(plant, arms_plant):
    """On the lower body (no arms) the task names the missing frame and the variant to use; a
    hand name outside left/right and a negative gain are refused naming the key."""
    layout = VariableLayout(plant.num_velocities(), 2)
    with pytest.raises(ScenarioError, match="no left hand frame.*variant: 25dof"):
        make_task(HandPosition(), layout, RobotQuantities(plant, SOLES), (True, False), 9.81)
    arms = RobotQuantities(arms_plant, SOLES, hand_frames=HANDS)
    layout = VariableLayout(arms.nv, 2)
    with pytest.raises(ScenarioError, match="hands must be distinct entries.*'middle'"):
        make_task(HandPosition(hands=["middle"]), layout, arms, (True, False), 9.81)
    with pytest.raises(ScenarioError, match="kp must be a finite number >= 0, got -1"):
        make_task(HandPosition(kp=-1.0), layout, arms, (True, False), 9.81)
