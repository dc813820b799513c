"""Tests of the robot model files and drake_hid.robot.model."""

import numpy as np
import pinocchio as pin
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.common.eigen_geometry import Quaternion

from drake_hid.errors import ModelError
from drake_hid.robot import model

LOWER_BODY_MASS = 44.9
RIGHT_LEG_LIMITS = {  # effort [N m], lower, upper [rad] (REFERENCE section 1).
    "HAA": (107.0, -0.51, 0.25),
    "HFE": (226.0, -0.49, 1.59),
    "HFR": (42.0, -0.44, 0.44),
    "KFE": (293.0, 0.01, 2.08),
    "AR": (74.0, -0.26, 0.26),
    "AFE": (202.0, -0.53, 0.69),
    "AAA": (167.0, -0.27, 0.26),
}
MIRRORED = {"HAA", "HFR", "AR", "AAA"}
TORSO_RANGES = {"B_TR": (-0.31, 0.31), "B_TAA": (-0.48, 0.48), "B_TFE": (-0.17, 0.61)}


def make_plant(variant="lower_body", weld_torso=True):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    instance = model.add_robot(plant, variant, weld_torso=weld_torso)
    plant.Finalize()
    make_plant.scene_graph = scene_graph
    return plant, instance, plant.CreateDefaultContext()


def pinocchio_model(variant):
    return pin.buildModelFromUrdf(str(model.model_path(variant)), pin.JointModelFreeFlyer())


@pytest.mark.parametrize("variant", ["lower_body", "25dof"])
def test_total_mass_drake_equals_pinocchio(variant):
    """Drake and Pinocchio total masses agree within 1e-9 kg; the lower body is 44.9 kg within 1 %."""
    plant, _, context = make_plant(variant, weld_torso=False)
    drake_mass = plant.CalcTotalMass(context)
    pin_mass = sum(inertia.mass for inertia in pinocchio_model(variant).inertias)
    assert abs(drake_mass - pin_mass) < 1e-9
    if variant == "lower_body":
        assert abs(drake_mass - LOWER_BODY_MASS) < 0.01 * LOWER_BODY_MASS


def test_joint_names_limits_and_efforts():
    """Joint names, chain order, ranges and effort limits equal REFERENCE section 1 exactly (1e-12);
    left-leg asymmetric ranges mirror the right leg's."""
    plant, instance, _ = make_plant(weld_torso=False)
    for side in model.SIDES:
        previous_body = plant.GetBodyByName("pelvis", instance)
        for name in model.LEG_JOINTS:
            joint = plant.GetJointByName(f"{side}_{name}", instance)
            effort, lower, upper = RIGHT_LEG_LIMITS[name]
            if side == "L" and name in MIRRORED:
                lower, upper = -upper, -lower
            assert joint.type_name() == "revolute"
            assert joint.parent_body().index() == previous_body.index(), f"{side}_{name} out of chain order"
            np.testing.assert_allclose(joint.position_lower_limits(), [lower], atol=1e-12)
            np.testing.assert_allclose(joint.position_upper_limits(), [upper], atol=1e-12)
            actuator = plant.GetJointActuatorByName(f"{side}_{name}_actuator", instance)
            assert actuator.joint().index() == joint.index()
            assert abs(actuator.effort_limit() - effort) < 1e-12
            assert 0.01 <= actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2 <= 0.05
            previous_body = joint.child_body()
        assert previous_body.name() == f"{side.lower()}_foot"
    previous_body = plant.GetBodyByName("pelvis", instance)
    for name in model.TORSO_JOINTS:
        joint = plant.GetJointByName(name, instance)
        assert joint.parent_body().index() == previous_body.index()
        np.testing.assert_allclose(
            [joint.position_lower_limits()[0], joint.position_upper_limits()[0]], TORSO_RANGES[name], atol=1e-12)
        previous_body = joint.child_body()
    assert previous_body.name() == "torso"
    assert plant.GetBodyByName("pelvis", instance).is_floating_base_body()


@pytest.mark.parametrize(
    "variant, weld_torso, nv, nu",
    [("lower_body", True, 20, 14), ("lower_body", False, 23, 17), ("25dof", False, 31, 25), ("25dof", True, 28, 22)],
)
def test_dimensions(variant, weld_torso, nv, nu):
    """nv and the number of actuators are exact for each variant; welds keep the total mass (1e-12)."""
    plant, instance, context = make_plant(variant, weld_torso)
    assert plant.num_velocities() == nv
    assert plant.num_positions() == nv + 1
    assert plant.num_actuators() == nu
    assert set(model.joint_names(variant, weld_torso)) == {
        plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices()}
    unwelded_plant, _, unwelded_context = make_plant(variant, weld_torso=False)
    assert abs(plant.CalcTotalMass(context) - unwelded_plant.CalcTotalMass(unwelded_context)) < 1e-12


def test_frames_exist():
    """Sole, F/T sensor frames and F/T fixed joints exist; soles sit 0.0512 m below the ankle (1e-12)."""
    plant, instance, context = make_plant()
    for prefix in ("l", "r"):
        assert plant.GetJointByName(f"{prefix}_ft_sensor_joint", instance).type_name() == "weld"
        plant.GetFrameByName(f"{prefix}_ft_sensor", instance)
        sole = plant.GetFrameByName(f"{prefix}_sole", instance)
        foot = plant.GetBodyByName(f"{prefix}_foot", instance).body_frame()
        np.testing.assert_allclose(sole.CalcPose(context, foot).translation(), [0, 0, -0.0512], atol=1e-12)


def test_unknown_variant_raises():
    """model_path rejects an unknown variant with a ModelError naming the valid ones."""
    with pytest.raises(ModelError, match="lower_body"):
        model.model_path("nonsense")


@pytest.mark.parametrize("upright", [False, True])
@pytest.mark.parametrize("variant, weld_torso", [("lower_body", True), ("lower_body", False), ("25dof", False)])
def test_standing_pose(variant, weld_torso, upright):
    """Standing pose (leaning or upright): soles at z = 0 (1e-6 m) with identity orientation
    (1e-6), feet at hip width, CoM ground projection inside both feet's support hull, all joints
    inside their limits, zero velocity, and the contact spheres' bottoms on the ground (1e-6 m)."""
    plant, instance, context = make_plant(variant, weld_torso)
    model.set_standing_pose(plant, context, upright=upright)
    soles = [plant.GetFrameByName(name, instance).CalcPoseInWorld(context) for name in model.SOLE_FRAMES]
    hull = []
    for sole, outward in zip(soles, (1.0, -1.0)):
        assert abs(sole.translation()[2]) < 1e-6
        np.testing.assert_allclose(sole.rotation().matrix(), np.eye(3), atol=1e-6)
        for x in (model.FOOT_HEEL_X, model.FOOT_METATARSAL_X):
            for y in (-outward * model.FOOT_INNER_HALF_WIDTH, outward * model.FOOT_OUTER_HALF_WIDTH):
                hull.append(sole.translation()[:2] + [x, y])
    np.testing.assert_allclose([sole.translation()[1] for sole in soles], [0.0889, -0.0889], atol=1e-6)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    hull = np.array(hull)
    # The support hull of two parallel, world-aligned rectangular feet is their bounding rectangle.
    assert hull[:, 0].min() < com[0] < hull[:, 0].max() and hull[:, 1].min() < com[1] < hull[:, 1].max()
    # Over the middle of the controller's CoP region [heel, heel + 0.145].
    assert abs(com[0] - soles[0].translation()[0] - model.STANDING_COM_X_IN_SOLE) < 1e-6
    q = plant.GetPositions(context, instance)
    assert np.all(q >= plant.GetPositionLowerLimits()) and np.all(q <= plant.GetPositionUpperLimits())
    assert np.all(plant.GetVelocities(context) == 0)
    inspector = make_plant.scene_graph.model_inspector()
    for body_name in model.SOLE_PLATE_LINKS:
        body = plant.GetBodyByName(body_name, instance)
        X_WB = body.EvalPoseInWorld(context)
        geometry_ids = plant.GetCollisionGeometriesForBody(body)
        assert len(geometry_ids) == 4
        for geometry_id in geometry_ids:
            radius = inspector.GetShape(geometry_id).radius()
            bottom = (X_WB @ inspector.GetPoseInFrame(geometry_id)).translation()[2] - radius
            assert abs(bottom) < 1e-6
    if upright:
        return
    nominal = model.nominal_joint_positions(variant)
    for name, value in nominal.items():
        if plant.HasJointNamed(name, instance) and plant.GetJointByName(name, instance).num_positions() == 1:
            assert abs(plant.GetJointByName(name, instance).get_angle(context) - value) < 1e-9


@pytest.mark.parametrize("variant", ["lower_body", "25dof"])
def test_upright_stance_has_a_level_pelvis_and_the_com_over_the_cop_region(variant):
    """The upright stance (issue 17 item 7): pelvis level (roll, pitch, yaw within 1e-9 rad,
    the criterion is 0.05), the CoM over the middle of the CoP region and between the feet
    (1e-9 m), checked against the bodies' masses and CoMs summed here; joint angles alone
    differ from the leaning stance (the same masses), the knees and hips' abduction kept."""
    plant, instance, context = make_plant(variant, weld_torso=False)
    model.set_standing_pose(plant, context, upright=True)
    rpy = plant.GetBodyByName(model.BASE_LINK, instance).EvalPoseInWorld(context).rotation()
    np.testing.assert_allclose(rpy.ToRollPitchYaw().vector(), 0.0, atol=1e-9)
    total, moment = 0.0, np.zeros(3)
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        X_WB = body.EvalPoseInWorld(context)
        total += body.default_mass()
        moment += body.default_mass() * (X_WB @ body.default_com())
    com = moment / total
    soles = [plant.GetFrameByName(name, instance).CalcPoseInWorld(context).translation()
             for name in model.SOLE_FRAMES]
    assert abs(com[0] - soles[0][0] - model.STANDING_COM_X_IN_SOLE) < 1e-9
    assert abs(com[1] - 0.5 * (soles[0][1] + soles[1][1])) < 1e-9
    leaning_plant, leaning_instance, leaning = make_plant(variant, weld_torso=False)
    model.set_standing_pose(leaning_plant, leaning, upright=False)
    hfe = plant.GetJointByName("L_HFE", instance).get_angle(context)
    assert hfe > model.NOMINAL_HFE  # the hips flex to bring the level pelvis back over the feet
    for side in model.SIDES:
        for joint in ("HAA", "HFR", "KFE", "AR", "AAA"):
            name = f"{side}_{joint}"
            assert plant.GetJointByName(name, instance).get_angle(context) == \
                leaning_plant.GetJointByName(name, leaning_instance).get_angle(leaning)
        afe = plant.GetJointByName(f"{side}_AFE", instance).get_angle(context)
        assert abs(afe - (model.NOMINAL_KFE - hfe)) < 1e-12
        assert -0.53 < afe < 0.69


def test_nominal_ankle_inside_range():
    """Nominal stance (HFE 0.12, KFE 0.7, feet flat) has AFE strictly inside [-0.53, 0.69]."""
    nominal = model.nominal_joint_positions()
    assert nominal["L_HFE"] == 0.12 and nominal["R_KFE"] == 0.7
    for side in model.SIDES:
        assert -0.53 < nominal[f"{side}_AFE"] < 0.69
    assert abs(nominal["L_AFE"] - (model.nominal_pelvis_pitch() + 0.7 - 0.12)) < 1e-9


def _drake_state_from_pinocchio(plant, instance, pin_model, q_pin):
    """Drake q for Pinocchio's q, and T with v_drake = T v_pin."""
    nv = plant.num_velocities()
    q = np.zeros(plant.num_positions())
    x, y, z, w = q_pin[3:7]
    rotation = Quaternion(w, x, y, z).rotation()
    pelvis = plant.GetBodyByName("pelvis", instance)
    T = np.zeros((nv, pin_model.nv))
    # Drake v_base = [w_W, v_W]; Pinocchio v_base = [v_B, w_B] (body frame, linear first).
    T[0:3, 3:6] = rotation
    T[3:6, 0:3] = rotation
    joint_positions = {}
    for joint_id in range(2, pin_model.njoints):
        joint = pin_model.joints[joint_id]
        name = pin_model.names[joint_id]
        joint_positions[name] = q_pin[joint.idx_q]
        drake_joint = plant.GetJointByName(name, instance)
        T[drake_joint.velocity_start(), joint.idx_v] = 1.0
    return rotation, q_pin[:3], joint_positions, T, pelvis


def test_mass_matrix_matches_pinocchio():
    """Drake's M equals Pinocchio's crba (with armature = reflected rotor inertia) as T^T M_drake T
    at 3 random configurations (seed 0), within 1e-8; CoM positions agree within 1e-12 m."""
    variant = "lower_body"
    plant, instance, context = make_plant(variant, weld_torso=False)
    pin_model = pinocchio_model(variant)
    for joint_id in range(2, pin_model.njoints):
        actuator = plant.GetJointActuatorByName(f"{pin_model.names[joint_id]}_actuator", instance)
        pin_model.armature[pin_model.joints[joint_id].idx_v] = (
            actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2)
    pin_data = pin_model.createData()
    random = np.random.default_rng(0)
    for _ in range(3):
        q_pin = pin.randomConfiguration(pin_model, -np.ones(pin_model.nq), np.ones(pin_model.nq))
        q_pin[7:] = random.uniform(pin_model.lowerPositionLimit[7:], pin_model.upperPositionLimit[7:])
        quaternion = random.normal(size=4)
        q_pin[3:7] = quaternion / np.linalg.norm(quaternion)
        q_pin[:3] = random.uniform(-1, 1, 3)
        rotation, position, joint_positions, T, pelvis = _drake_state_from_pinocchio(plant, instance, pin_model, q_pin)
        plant.SetFreeBodyPose(context, pelvis, RigidTransform(RotationMatrix(rotation), position))
        for name, value in joint_positions.items():
            plant.GetJointByName(name, instance).set_angle(context, value)
        M_drake = plant.CalcMassMatrix(context)
        M_pin = pin.crba(pin_model, pin_data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(T.T @ M_drake @ T, M_pin, atol=1e-8)
        np.testing.assert_allclose(
            plant.CalcCenterOfMassPositionInWorld(context), pin.centerOfMass(pin_model, pin_data, q_pin), atol=1e-12)
