"""The robot model: where its URDFs live, how to add it to a MultibodyPlant, names and the stance.

The models are in ``<repo>/models/sarcos_lower_body`` (a ROS-style package named
``sarcos_lower_body``; a wheel carries them as ``drake_hid/models``); their provenance is
documented in that folder's README.md. Frames: x forward, y left, z up; the floating base is the
link ``pelvis``.
"""

import functools
import os
import pathlib

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from drake_hid.errors import ModelError
from drake_hid.robot.description import RobotDescription, add_described_robot, load_description

PACKAGE_NAME = "sarcos_lower_body"


def _models_dir() -> pathlib.Path:
    """DRAKE_HID_MODELS_DIR if set; else the repository's models/ next to the package (a source
    checkout, an editable install); else the copy a wheel carries as drake_hid/models."""
    if "DRAKE_HID_MODELS_DIR" in os.environ:
        return pathlib.Path(os.environ["DRAKE_HID_MODELS_DIR"])
    package = pathlib.Path(__file__).resolve().parent.parent
    checkout = package.parent / "models"
    if (checkout / PACKAGE_NAME).is_dir():
        return checkout
    return package / "models"


MODELS_DIR = _models_dir()

VARIANT_FILES = {
    "lower_body": "sarcos_lower_body.urdf",
    "25dof": "sarcos_25dof.urdf",
}
# Each variant's robot description, beside its URDF.
VARIANT_DESCRIPTIONS = {
    "lower_body": "lower_body.yaml",
    "25dof": "25dof.yaml",
}

# Joint names without the side prefix, pelvis to foot.
LEG_JOINTS = ("HAA", "HFE", "HFR", "KFE", "AR", "AFE", "AAA")
# Torso chain, pelvis to torso.
TORSO_JOINTS = ("B_TR", "B_TAA", "B_TFE")
# Arm chain of the 25-DoF variant, torso to forearm (names without the side prefix).
ARM_JOINTS = ("SFE", "SAA", "HR", "EB")
SIDES = ("L", "R")
LEFT_LEG_JOINTS = tuple(f"L_{name}" for name in LEG_JOINTS)
RIGHT_LEG_JOINTS = tuple(f"R_{name}" for name in LEG_JOINTS)

BASE_LINK = "pelvis"
TORSO_LINK = "torso"
# Ankle axis projected on the sole, axes aligned with the foot (x forward).
SOLE_FRAMES = ("l_sole", "r_sole")
# Hand frames at the forearms' tips (25-DoF variant only), left first.
HAND_FRAMES = ("l_hand", "r_hand")
# Frames at the F/T sensors; the sensor is the fixed joint between foot and sole plate.
FT_SENSOR_FRAMES = ("l_ft_sensor", "r_ft_sensor")
FT_SENSOR_JOINTS = ("l_ft_sensor_joint", "r_ft_sensor_joint")
SOLE_PLATE_LINKS = ("l_sole_plate", "r_sole_plate")

# Foot outline in the sole frame [m] (REFERENCE section 1, [cfg]).
FOOT_HEEL_X = -0.065
FOOT_METATARSAL_X = 0.14
# Half-widths towards the body's midline (inner) and away from it (outer).
FOOT_INNER_HALF_WIDTH = 0.04
FOOT_OUTER_HALF_WIDTH = 0.06
# The foot is not rigid past the metatarsal: the controller keeps the CoP in the rear part of
# the heel-to-metatarsal length [cfg].
COP_REGION_LENGTH = 0.145
# Shrink factor applied to the CoP region by the controller (0.75-0.8 [cfg]).
COP_SHRINK_FACTOR = 0.8
# Sphere radius of the 4 contact points per foot, bottoms on the sole plane [est].
CONTACT_SPHERE_RADIUS = 0.01

# Nominal stance [cfg]: HFE 0.12, KFE 0.7, feet flat (AFE follows the pelvis pitch), rest 0.
NOMINAL_HFE = 0.12
NOMINAL_KFE = 0.7
# Elbows slightly bent so that the nominal pose is strictly inside the elbow range [est].
NOMINAL_EB = 0.3
# Standing: the CoM is placed over the middle of [heel, heel + CoP region] of the feet, in x of
# the sole frames (= (-0.065 + 0.08) / 2).
STANDING_COM_X_IN_SOLE = FOOT_HEEL_X + COP_REGION_LENGTH / 2
# Pelvis pitch search bracket [rad] (about world y, positive = leaning forward).
_PITCH_BRACKET = (-0.6, 0.1)
# The upright stance's hip-flexion search bracket [rad] (inside HFE's range [-0.49, 1.59]).
_HFE_BRACKET = (-0.4, 1.0)


def model_path(variant="lower_body"):
    """Path of a variant's URDF.

    Args:
        variant: "lower_body" (17 DoF: legs and torso) or "25dof" (plus two 4-DoF arms).

    Returns:
        pathlib.Path of the URDF file.

    Raises:
        ModelError: unknown variant, or the models directory is missing.
    """
    if variant not in VARIANT_FILES:
        raise ModelError(f"unknown model variant {variant!r}; valid variants: {sorted(VARIANT_FILES)}")
    path = MODELS_DIR / PACKAGE_NAME / VARIANT_FILES[variant]
    if not path.is_file():
        raise ModelError(
            f"robot model {path} not found: drake_hid reads the repository's models/ next to the "
            "package (a source checkout or `pip install -e .`) or the copy a wheel installs as "
            "drake_hid/models; DRAKE_HID_MODELS_DIR can point at another copy"
        )
    return path


def joint_names(variant="lower_body", weld_torso=False):
    """Actuated joint names of a variant: left leg, right leg, torso (unless welded), arms."""
    if variant not in VARIANT_FILES:
        raise ModelError(f"unknown model variant {variant!r}; valid variants: {sorted(VARIANT_FILES)}")
    names = list(LEFT_LEG_JOINTS + RIGHT_LEG_JOINTS)
    if not weld_torso:
        names += TORSO_JOINTS
    if variant == "25dof":
        names += [f"{side}_{joint}" for side in SIDES for joint in ARM_JOINTS]
    return tuple(names)


# The stance methods of the Sarcos variants (`set_standing_pose`).
SARCOS_STANCES = ("sarcos_pitch_search", "sarcos_upright")


def variant_description(variant="lower_body"):
    """The `RobotDescription` of a Sarcos variant (models/sarcos_lower_body/<variant>.yaml)."""
    model_path(variant)  # a clear error for an unknown variant or a missing models directory
    return load_description(MODELS_DIR / PACKAGE_NAME / VARIANT_DESCRIPTIONS[variant])


def robot_description(robot_config):
    """The `RobotDescription` a scenario's `robot` names: its `description` file (a path
    relative to the working directory or to the repository's root), else its Sarcos `variant`;
    with its `stance_method` where one is given."""
    description = _named_description(robot_config)
    if robot_config.stance_method:
        description.stance.method = robot_config.stance_method
    return description


def _named_description(robot_config):
    if not robot_config.description:
        return variant_description(robot_config.variant)
    path = pathlib.Path(robot_config.description)
    if not path.is_absolute() and not path.is_file() and (MODELS_DIR.parent / path).is_file():
        path = MODELS_DIR.parent / path
    if not path.is_file():
        raise ModelError(f"robot description {robot_config.description!r} not found (scenario "
                         "key robot.description; a path relative to the working directory or to "
                         "the repository's root)")
    return load_description(path)


def add_robot(plant, variant="lower_body", weld_torso=True, model_name="sarcos"):
    """Parses a Sarcos variant into a plant that is not finalized yet.

    With ``weld_torso`` the three torso joints and their actuators are replaced by welds at their
    nominal angle 0, as in the paper's 14-DoF experiments (the lower body then has nv = 6 + 14 and
    14 actuators; unwelded 6 + 17 and 17; the 25-DoF variant 6 + 25 and 25, or 6 + 22 welded).

    Args:
        plant: MultibodyPlant, not finalized; its SceneGraph (if registered) receives geometry.
        variant: "lower_body" or "25dof", or a `RobotDescription` of another robot.
        weld_torso: Weld the torso joints at 0.
        model_name: Name given to the model instance (a Sarcos variant's only).

    Returns:
        The ModelInstanceIndex of the robot.
    """
    if isinstance(variant, RobotDescription):
        return add_described_robot(plant, variant, weld_torso)
    description = variant_description(variant)
    description.model_name = model_name
    return add_described_robot(plant, description, weld_torso)


@functools.lru_cache(maxsize=None)
def link_names(variant="lower_body", massless=False) -> tuple:
    """The names of the robot's links, sorted: those with mass (what
    `model_error.link_mass_scale` scales), or with `massless` every body (what a push or a
    link's CoM offset may name). Welding the torso keeps its links, so the variant alone
    decides them."""
    plant = MultibodyPlant(0.0)
    instance = add_robot(plant, variant, weld_torso=False)
    bodies = [plant.get_body(index) for index in plant.GetBodyIndices(instance)]
    return tuple(sorted(body.name() for body in bodies if massless or body.default_mass() > 0))


def _robot_instance(plant, model_instance):
    if model_instance is not None:
        return model_instance
    instances = [
        ModelInstanceIndex(i) for i in range(plant.num_model_instances())
        if plant.HasBodyNamed(BASE_LINK, ModelInstanceIndex(i))
    ]
    if len(instances) != 1:
        raise ModelError(
            f"set_standing_pose: found {len(instances)} model instances with a body named {BASE_LINK!r}; "
            "pass model_instance"
        )
    return instances[0]


def _set_pose(plant, context, instance, pitch, joint_values):
    """Sets joints and a pelvis pitched by `pitch`, shifted so the soles' mean sits at the origin."""
    for name, value in joint_values.items():
        if plant.HasJointNamed(name, instance):
            joint = plant.GetJointByName(name, instance)
            if joint.num_positions() == 1:
                joint.set_angle(context, value)
    for side in SIDES:
        ankle_flexion = pitch + joint_values[f"{side}_KFE"] - joint_values[f"{side}_HFE"]
        plant.GetJointByName(f"{side}_AFE", instance).set_angle(context, ankle_flexion)
    pelvis = plant.GetBodyByName(BASE_LINK, instance)
    rotation = RotationMatrix.MakeYRotation(pitch)
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(rotation, np.zeros(3)))
    soles = [plant.GetFrameByName(name, instance).CalcPoseInWorld(context).translation() for name in SOLE_FRAMES]
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(rotation, -np.mean(soles, axis=0)))


def _com_error(plant, context, instance, pitch, joint_values):
    _set_pose(plant, context, instance, pitch, joint_values)
    com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
    # The soles' mean is at the origin and the soles are world-aligned.
    return com[0] - STANDING_COM_X_IN_SOLE


def _base_joint_values(instance_joint_names):
    values = {}
    for name in instance_joint_names:
        joint = name.split("_", 1)[1] if name[:2] in ("L_", "R_") else name
        values[name] = {"HFE": NOMINAL_HFE, "KFE": NOMINAL_KFE, "EB": NOMINAL_EB}.get(joint, 0.0)
    return values


def set_standing_pose(plant, context, model_instance=None, upright=False):
    """Sets the nominal stance: feet flat at z = 0, CoM over the feet's CoP region, zero velocity.

    Joint angles are HFE 0.12, KFE 0.7, AFE so that the feet are flat, others 0 (elbows 0.3).
    The feet keep the hip width (soles at y = +-0.0889) and their mean is at the world origin.
    The pelvis pitch (about world y) is found by bisection so that the whole-body CoM lies at
    x = STANDING_COM_X_IN_SOLE in the soles' frames (the pelvis then leans back, about 0.24 rad).
    With `upright` the pelvis is level instead and the hips' flexion (HFE, both sides) is found
    by bisection for the same CoM. Deterministic.

    Args:
        plant: Finalized MultibodyPlant holding the robot (torso welded or not).
        context: The plant's context; modified.
        model_instance: The robot's instance; found by its `pelvis` body if None.
        upright: Level pelvis, the hips' flexion searched (else the pelvis pitch).

    Raises:
        ModelError: the CoM cannot be placed within the search's bracket.
    """
    instance = _robot_instance(plant, model_instance)
    names = [
        plant.get_joint(index).name()
        for index in plant.GetJointIndices(instance)
        if plant.get_joint(index).num_positions() == 1
    ]
    values = _base_joint_values(names)
    if upright:
        def pose(hfe):
            for side in SIDES:
                values[f"{side}_HFE"] = hfe
            return 0.0, values
        bracket, searched = _HFE_BRACKET, "hip flexion (HFE) with the pelvis level"
    else:
        def pose(pitch):
            return pitch, values
        bracket, searched = _PITCH_BRACKET, "pelvis pitch"

    def error(parameter):
        return _com_error(plant, context, instance, *pose(parameter))

    low, high = bracket
    error_low, error_high = error(low), error(high)
    if error_low * error_high > 0:
        raise ModelError(
            f"set_standing_pose: no {searched} in {bracket} rad puts the CoM at x = "
            f"{STANDING_COM_X_IN_SOLE} m in the sole frames (errors {error_low:.3f}, "
            f"{error_high:.3f} m)")
    for _ in range(60):
        middle = 0.5 * (low + high)
        error_middle = error(middle)
        if (error_middle > 0) == (error_low > 0):
            low, error_low = middle, error_middle
        else:
            high = middle
    _set_pose(plant, context, instance, *pose(0.5 * (low + high)))
    plant.SetVelocities(context, instance, np.zeros(plant.num_velocities(instance)))


@functools.lru_cache(maxsize=None)
def _standing_solution(variant):
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    instance = add_robot(plant, variant, weld_torso=False)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    set_standing_pose(plant, context, instance)
    angles = {name: plant.GetJointByName(name, instance).get_angle(context) for name in joint_names(variant)}
    X_WP = plant.GetBodyByName(BASE_LINK, instance).EvalPoseInWorld(context)
    pitch = X_WP.rotation().ToRollPitchYaw().pitch_angle()
    return angles, pitch


def nominal_joint_positions(variant="lower_body"):
    """Joint angles of the nominal stance [rad], by joint name (all joints, torso included).

    HFE 0.12, KFE 0.7, AFE such that the feet are flat with the pelvis pitch of
    `set_standing_pose`, others 0 (elbows 0.3 in the 25-DoF variant).
    """
    return dict(_standing_solution(variant)[0])


def nominal_pelvis_pitch(variant="lower_body"):
    """Pelvis pitch of the standing pose [rad] about world y (negative = leaning back)."""
    return _standing_solution(variant)[1]
