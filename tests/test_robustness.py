"""Robustness of the hierarchical controller under large pushes (issue 4): reproductions of the
bugs found, each with the property it checks."""

import pathlib
import sys

import numpy as np
import pytest

from drake_hid.control.controller import HierarchicalInverseDynamicsController, NominalPose
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.sim.builder import make_controller_plant
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

EXPERIMENTS = "diagrams/experiments.yaml"
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "examples"))
from push_table import push_text  # noqa: E402  (examples/push_table.py)
SOLES = ("l_sole", "r_sole")
# The soles' roll and pitch measured just after a 7.5 Ns push (tick 1025 of the torso-front run).
TILT_RAD = 5e-4


def _controller(scenario_text):
    scenario = load_scenario(EXPERIMENTS, "push_recovery", scenario_text)
    plant = make_controller_plant(scenario)
    return plant, scenario


def _tilted_feet_state(plant, standing_state):
    """The standing state with the ankle ab/adduction joints turned by +-TILT_RAD (soles rolled
    outward by TILT_RAD, mirrored) and the ankle flexions by TILT_RAD."""
    state = np.array(standing_state)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    for side, sign in (("L", 1.0), ("R", -1.0)):
        for joint, delta in (("AAA", sign * TILT_RAD), ("AFE", TILT_RAD)):
            j = plant.GetJointByName(f"{side}_{joint}")
            j.set_angle(context, j.get_angle(context) + delta)
    return plant.GetPositionsAndVelocities(context)


@pytest.mark.parametrize("frame", ["ground"])
def test_internal_forces_do_not_buy_cop_or_friction_margin(standing_state, frame):
    """With the soles tilted by 5e-4 rad (as measured after a push), an internal wrench pair
    (opposite lateral forces, opposite yaw moments of 100 N / 100 N m) changes none of the
    push_recovery scenario's CoP and friction rows' left-hand sides by more than 1e-12 (row
    units). In the soles' measured frames it changed them by ~5e-4 of the pair, which the
    motion level, pricing internal forces at 1e-3, used to drive HAA, HFR and AR to their torque
    limits once the CoP saturated."""
    plant, scenario = _controller("{}")
    robot = RobotQuantities(plant, SOLES)
    nominal = NominalPose.from_robot(robot, np.array(standing_state))
    controller = HierarchicalInverseDynamicsController(
        plant, scenario.controller, nominal, SOLES, (True, False))
    x = _tilted_feet_state(plant, standing_state)
    controller.robot.update(x)
    tilt = max(np.linalg.norm(f.R_WS[:2, 2]) for f in controller.robot.feet)
    assert tilt > 0.5 * TILT_RAD
    refs = np.zeros(controller.reference_layout.size)
    refs[controller.reference_layout.contact] = 1.0
    refs[controller.reference_layout.force_share] = 0.5
    controller.references.set(refs)
    controller.inputs.update_contacts()
    controller.hierarchy.write(controller.inputs)
    layout = controller.layout
    pair = np.zeros(layout.num_variables)
    pair[layout.wrench(0)] = [0.0, 0.0, 100.0, 0.0, 100.0, 0.0]
    pair[layout.wrench(1)] = [0.0, 0.0, -100.0, 0.0, -100.0, 0.0]
    for kind in ("center_of_pressure", "friction"):
        (task,) = controller.hierarchy.find_tasks(kind)
        assert task.config.frame == frame
        change = task.A @ pair
        if kind == "friction":
            # The lateral force enters the f_y rows (+-f_y) by design; the f_x rows and the
            # normal-force parts of every row must not see it.
            change = change.reshape(2, 4)[:, :2]
        np.testing.assert_allclose(change, 0.0, rtol=0, atol=1e-12)


def test_sole_frame_rows_see_the_internal_pair(standing_state):
    """The reproduction's premise: in the measured sole frame (`frame: sole`, the default) the
    same internal pair changes the CoP rows by more than 1e-5 (row units)."""
    text = ("{controller: !Hierarchical {levels: [{name: constraints, tasks: [!NewtonEuler {}, "
            "!TorqueLimits {}, !Contact {}, !CenterOfPressure {}, !Friction { coefficient: 0.8 }, "
            "!JointAccelerationLimits {}]}, {name: motion, tasks: [!Momentum {}, "
            "!Posture { weight: 0.1 }, !ForceRegularizer { weight: 0.001 }]}]}}")
    plant, scenario = _controller(text)
    robot = RobotQuantities(plant, SOLES)
    nominal = NominalPose.from_robot(robot, np.array(standing_state))
    controller = HierarchicalInverseDynamicsController(
        plant, scenario.controller, nominal, SOLES, (True, False))
    controller.robot.update(_tilted_feet_state(plant, standing_state))
    refs = np.zeros(controller.reference_layout.size)
    refs[controller.reference_layout.contact] = 1.0
    controller.references.set(refs)
    controller.inputs.update_contacts()
    controller.hierarchy.write(controller.inputs)
    layout = controller.layout
    pair = np.zeros(layout.num_variables)
    pair[layout.wrench(0)] = [0.0, 0.0, 100.0, 0.0, 100.0, 0.0]
    pair[layout.wrench(1)] = [0.0, 0.0, -100.0, 0.0, -100.0, 0.0]
    (task,) = controller.hierarchy.find_tasks("center_of_pressure")
    assert np.max(np.abs(task.A @ pair)) > 1e-5


def test_torso_front_push_7_5_ns_no_fall():
    """The torso-front 7.5 Ns push (227 N for 33 ms, backwards, at the torso above the hip):
    no fall, no failed tick, and the CoM back within 1 cm of its reference within 2 s. Before
    the CoP and friction rows moved to the ground's frame the legs twisted to the HAA, HFR and
    AR torque limits from t = 1.016 s, the feet spun (13 rad/s yaw) and the robot fell at
    1.56 s."""
    summary = run_scenario(load_scenario(EXPERIMENTS, "push_recovery",
                                         push_text("torso front", 7.5))).summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["failed_ticks"] == 0
    recovery = summary["pushes"][0]["recovery_time_s"]
    assert recovery is not None and recovery <= 2.0


# Torsional friction a foot can carry, as a lever arm on mu f_z: the sole's smallest half-size
# (the inner half-width, 0.04 m) is a lower bound on the mean distance of a patch's pressure
# from its CoP, so |n_z| <= mu f_z 0.04 m is a conservative capacity.
TORSION_LEVER_M = 0.04


def test_saturated_cop_does_not_buy_internal_yaw_moments():
    """The torso-front 9.5 Ns push, to 0.3 s after the push: the planned yaw moment of each
    foot stays within its torsional friction (|n_z| <= 0.8 f_z 0.04 m), and the two feet's
    fore-aft forces never oppose each other by more than 5 N. With the force regulariser at
    1e-3 (curvature 1e-6 per N^2) the motion level, its CoP at the heels and its momentum rows
    64 N short, traded a 1e-3 N gain in those rows (a 6e-6 coupling) for +-172 N fore-aft
    forces and 16 N m yaw moments per foot at t = 1.222 s (the exact optimum: Clarabel and
    OSQP agreed); at 1e-2 the same tick plans 2 N and 0.3 N m."""
    scenario = load_scenario(EXPERIMENTS, "push_recovery", push_text("torso front", 9.5))
    scenario.duration_s = 1.333
    result = run_scenario(scenario)
    layout = result.built.controller.diagnostics_layout
    t = result.logs["diagnostics_time"]
    wrenches = result.logs["diagnostics"][:, layout.wrenches].reshape(len(t), 2, 6)
    after = t >= 1.0
    n_z, f_x, f_z = (wrenches[after, :, k] for k in (2, 3, 5))
    capacity = 0.8 * f_z * TORSION_LEVER_M
    assert np.all(np.abs(n_z) <= capacity), np.max(np.abs(n_z) - capacity)
    opposing = np.where(f_x[:, 0] * f_x[:, 1] < 0, np.min(np.abs(f_x), axis=1), 0.0)
    assert np.max(opposing) <= 5.0, np.max(opposing)
