"""A humanoid as data: what the controller needs to know about a robot that its URDF does not say.

A `RobotDescription` is read from a YAML file (`load_description`): the URDF (a path relative to
the YAML file, or a `package://` URL resolved through `packages`), the floating base link, the two
feet (sole frames, their contact rectangles, the bodies that touch the ground, F/T sensors), the
torso, hand and IMU frames, which joints are actuated and their torque limits, which joints are
welded, and how the nominal stance is found. `add_described_robot` parses the robot into a
MultibodyPlant; nothing else in the package names a link or joint of a particular robot.

The URDF is edited in memory before Drake parses it (welded joints become fixed joints, collision
geometry may be replaced by spheres at the soles' corners); the file on disk is never changed.
"""


import importlib.metadata
import math
import pathlib
import re
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.tree import FixedOffsetFrame, WeldJoint

from drake_hid.errors import ModelError
from drake_hid.robot.meshes import obj_of_stl

STANCE_METHODS = ("optimize", "sarcos_pitch_search", "sarcos_upright")


@dataclass
class PackagePath:
    """Where a `package://NAME/...` URL of the URDF resolves.

    Attributes:
        path: A directory: relative to the description file, or, with `distribution`, relative to
            that installed distribution's root (its site-packages directory).
        distribution: The name of an installed Python distribution (pip's name) that carries the
            package's files, e.g. `example-robot-data`; empty for a directory of this repository.
    """

    path: str = ""
    distribution: str = ""


@dataclass
class FootDescription:
    """One foot: the sole frame the controller's contact rows are written in, and its contact.

    The sole frame S has z along the sole's outward normal flipped (pointing up, into the leg),
    x forward, its origin on the sole plane.

    Attributes:
        sole_frame: Name of the sole frame: a frame (or link) of the URDF, or, with `parent`,
            a frame added here.
        parent: A link to attach a new sole frame to (empty: `sole_frame` exists).
        xyz: Position of the new sole frame in `parent` [m].
        rpy: Its orientation in `parent`, roll-pitch-yaw [rad].
        contact_x_m: The sole's contact rectangle along x of S, [min, max] [m].
        contact_y_m: The same along y of S [m].
        contact_body: The body whose contact with the ground is this foot's (empty: the body of
            the sole frame).
        force_torque_joint: The fixed joint whose reaction wrench the foot's F/T sensor reads
            (empty: the foot has none).
        force_torque_frame: The frame of that sensor.
    """

    sole_frame: str = ""
    parent: str = ""
    xyz: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    contact_x_m: List[float] = field(default_factory=lambda: [-0.05, 0.05])
    contact_y_m: List[float] = field(default_factory=lambda: [-0.05, 0.05])
    contact_body: str = ""
    force_torque_joint: str = ""
    force_torque_frame: str = ""

    def rectangle(self) -> np.ndarray:
        """[x_min, x_max, y_min, y_max] of the contact rectangle in the sole frame [m]."""
        return np.array([*self.contact_x_m, *self.contact_y_m], dtype=float)


@dataclass
class ContactGeometry:
    """How the feet touch the ground in simulation.

    Attributes:
        replace_collision_geometry: Drop every collision element of the URDF and put a sphere at
            each corner of each sole's contact rectangle instead (bottoms on the sole plane).
            False keeps the URDF's collision geometry (which must then give the feet their
            contact).
        sphere_radius: Radius of those spheres [m].
    """

    replace_collision_geometry: bool = False
    sphere_radius: float = 0.01


@dataclass
class StanceDescription:
    """How the nominal standing pose is found.

    `optimize`: an inverse-kinematics program (`drake_hid.robot.stance.find_stance`): both soles flat
    on the ground, `foot_separation_m` apart along World y (their nominal separation when 0), the
    CoM over the middle of the two contact rectangles, joints as near `joint_positions` as that
    allows and `margin_rad` inside their ranges. `sarcos_pitch_search`: the Sarcos lower body's
    1-D search over the pelvis pitch (`drake_hid.robot.model.set_standing_pose`; the pelvis
    leans back about 0.24 rad). `sarcos_upright`: the same robot with the pelvis level, the
    hips' flexion searched instead.

    Attributes:
        method: One of STANCE_METHODS.
        joint_positions: Nominal joint angles [rad] by joint name (others: 0, or the middle of
            their range if 0 lies outside it).
        foot_separation_m: Distance between the soles' origins along World y [m] (0: as the
            nominal joint angles put them).
        margin_rad: How far inside its range every joint stays [rad].
    """

    method: str = "optimize"
    joint_positions: Dict[str, float] = field(default_factory=dict)
    foot_separation_m: float = 0.0
    margin_rad: float = 0.02


@dataclass
class RobotDescription:
    """A humanoid for drake-hid (see the module docstring). Feet are listed left first.

    Attributes:
        name: Shown in summaries and messages.
        urdf: The URDF: a path relative to the description file, or `package://NAME/...`.
        packages: Where each `package://` name resolves.
        model_name: The name of the robot's model instance in the plant.
        base_link: The floating base (the controller's base body; the IMU's default body).
        feet: Left foot, then right foot.
        torso_link: The torso (pushes and plots name it; empty if there is none).
        hand_frames: The hands' frames, left first (empty: no hand tasks).
        imu_body: The body carrying the IMU (empty: the base link).
        actuated_joints: The actuated joints, in actuator order. Empty: the URDF's transmissions.
            A listed joint without a transmission gets an actuator with the URDF's effort limit.
        torque_limits: Torque limits [N m] by joint name, over the URDF's effort limits.
        weld_joints: Joints replaced by fixed joints at the given angle [rad] before Drake parses
            the URDF (grippers, heads, arms that do not take part in balancing).
        weld_mimic_joints: Weld every joint that mimics another (Drake does not model a mimic
            joint of 0 DoF), at its mimicked joint's welded angle times its multiplier plus its
            offset.
        torso_joints: The joints `robot.weld_torso` welds at 0 (after parsing, actuators
            removed).
        rotor_inertia: Reflected rotor inertia given to every actuator [kg m^2] (0: none). It
            keeps light distal links from chattering under a delayed torque command.
        contact: The feet's contact geometry.
        stance: How the nominal stance is found.
    """

    name: str = ""
    urdf: str = ""
    packages: Dict[str, PackagePath] = field(default_factory=dict)
    model_name: str = "robot"
    base_link: str = ""
    feet: List[FootDescription] = field(default_factory=list)
    torso_link: str = ""
    hand_frames: List[str] = field(default_factory=list)
    imu_body: str = ""
    actuated_joints: List[str] = field(default_factory=list)
    torque_limits: Dict[str, float] = field(default_factory=dict)
    weld_joints: Dict[str, float] = field(default_factory=dict)
    weld_mimic_joints: bool = False
    torso_joints: List[str] = field(default_factory=list)
    rotor_inertia: float = 0.0
    contact: ContactGeometry = field(default_factory=ContactGeometry)
    stance: StanceDescription = field(default_factory=StanceDescription)
    # The description file this was read from (filled by load_description; not a YAML key).
    source: str = ""

    @property
    def sole_frames(self) -> tuple:
        return tuple(foot.sole_frame for foot in self.feet)

    @property
    def imu(self) -> str:
        return self.imu_body or self.base_link

    def has_force_torque_sensors(self) -> bool:
        return bool(self.feet) and all(foot.force_torque_joint for foot in self.feet)

    def where(self) -> str:
        return f"robot description {self.source or self.name!r}"


def _check(description: RobotDescription) -> None:
    """The checks that need no URDF; raises ModelError naming the key."""
    where = description.where()
    for key in ("urdf", "base_link"):
        if not getattr(description, key):
            raise ModelError(f"{where}: `{key}` is empty; name the robot's {key.replace('_', ' ')}")
    if len(description.feet) != 2:
        raise ModelError(f"{where}: `feet` must list two feet (left, right), got "
                         f"{len(description.feet)}")
    for k, foot in enumerate(description.feet):
        if not foot.sole_frame:
            raise ModelError(f"{where}: feet[{k}].sole_frame is empty")
        for key in ("contact_x_m", "contact_y_m"):
            low_high = getattr(foot, key)
            if len(low_high) != 2 or not low_high[0] < low_high[1]:
                raise ModelError(f"{where}: feet[{k}].{key} must be [min, max] with min < max, "
                                 f"got {low_high}")
        if bool(foot.force_torque_joint) != bool(foot.force_torque_frame):
            raise ModelError(f"{where}: feet[{k}] names one of force_torque_joint and "
                             "force_torque_frame without the other")
    if description.stance.method not in STANCE_METHODS:
        raise ModelError(f"{where}: stance.method must be one of {list(STANCE_METHODS)}, got "
                         f"{description.stance.method!r}")
    if not description.contact.sphere_radius > 0:
        raise ModelError(f"{where}: contact.sphere_radius must be > 0, got "
                         f"{description.contact.sphere_radius}")
    for name, limit in description.torque_limits.items():
        if not (math.isfinite(limit) and limit > 0):
            raise ModelError(f"{where}: torque_limits[{name!r}] must be > 0, got {limit}")


def _load(path: str) -> RobotDescription:
    try:
        description = yaml_load_typed(schema=RobotDescription, filename=path,
                                      defaults=RobotDescription())
    except (RuntimeError, FileNotFoundError) as error:
        raise ModelError(f"robot description {path}: {error}") from None
    description.source = path
    _check(description)
    return description


def load_description(path) -> RobotDescription:
    """Reads and checks a robot description file."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ModelError(f"robot description {str(path)!r} not found")
    return _load(str(path.resolve()))


def package_directories(description: RobotDescription) -> Dict[str, pathlib.Path]:
    """Each `packages` entry's directory; raises ModelError for one that is not installed."""
    base = pathlib.Path(description.source).parent if description.source else pathlib.Path()
    directories = {}
    for name, package in description.packages.items():
        if package.distribution:
            try:
                root = pathlib.Path(importlib.metadata.distribution(
                    package.distribution).locate_file(""))
            except importlib.metadata.PackageNotFoundError:
                raise ModelError(
                    f"{description.where()}: package {name!r} comes from the Python distribution "
                    f"{package.distribution!r}, which is not installed (pip install "
                    f"{package.distribution}, or pip install -e '.[robots]')") from None
            directory = root / package.path
        else:
            directory = base / package.path
        if not directory.is_dir():
            raise ModelError(f"{description.where()}: package {name!r} resolves to "
                             f"{directory}, which is not a directory")
        directories[name] = directory.resolve()
    return directories


def urdf_path(description: RobotDescription) -> pathlib.Path:
    """The URDF file of a description (a `package://` URL resolved through `packages`)."""
    match = re.fullmatch(r"package://([^/]+)/(.*)", description.urdf)
    if match:
        directories = package_directories(description)
        if match.group(1) not in directories:
            raise ModelError(f"{description.where()}: urdf {description.urdf!r} names package "
                             f"{match.group(1)!r}, which `packages` does not list")
        path = directories[match.group(1)] / match.group(2)
    else:
        base = pathlib.Path(description.source).parent if description.source else pathlib.Path()
        path = base / description.urdf
    if not path.is_file():
        raise ModelError(f"{description.where()}: URDF {path} not found")
    return path


def _joint_elements(root):
    return {joint.get("name"): joint for joint in root.findall("joint")}


def _weld_in_text(joint, angle: float) -> None:
    """Turns a URDF <joint> element into a fixed joint at `angle` (revolute) or 0 (others)."""
    origin = joint.find("origin")
    xyz = [float(s) for s in (origin.get("xyz", "0 0 0") if origin is not None
                              else "0 0 0").split()]
    rpy = [float(s) for s in (origin.get("rpy", "0 0 0") if origin is not None
                              else "0 0 0").split()]
    axis_element = joint.find("axis")
    axis = np.array([float(s) for s in axis_element.get("xyz").split()]) \
        if axis_element is not None else np.array([1.0, 0.0, 0.0])
    X_PJ = RigidTransform(RollPitchYaw(rpy), xyz)
    if joint.get("type") in ("revolute", "continuous") and angle != 0.0:
        from pydrake.common.eigen_geometry import AngleAxis

        R = RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis)))
        X_PJ = X_PJ @ RigidTransform(R)
    elif joint.get("type") == "prismatic" and angle != 0.0:
        X_PJ = X_PJ @ RigidTransform(angle * axis / np.linalg.norm(axis))
    for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
        for child in joint.findall(tag):
            joint.remove(child)
    if origin is None:
        origin = ElementTree.SubElement(joint, "origin")
    origin.set("xyz", " ".join(repr(float(x)) for x in X_PJ.translation()))
    origin.set("rpy", " ".join(repr(float(x)) for x in RollPitchYaw(X_PJ.rotation()).vector()))
    joint.set("type", "fixed")


def _mesh_file(filename: str, urdf: pathlib.Path, packages) -> pathlib.Path | None:
    """The file a URDF mesh's `filename` names (package://, file:// or relative to the URDF),
    or None when it cannot be told."""
    match = re.fullmatch(r"package://([^/]+)/(.*)", filename)
    if match:
        directory = packages.get(match.group(1))
        return None if directory is None else directory / match.group(2)
    if filename.startswith("file://"):
        return pathlib.Path(filename[len("file://"):])
    return urdf.parent / filename


def _visual_stl_as_obj(root, urdf: pathlib.Path, packages) -> bool:
    """Points every visual `.stl` mesh at its OBJ (`meshes.obj_of_stl`: Drake's Meshcat does not
    draw STL); returns whether any was."""

    changed = False
    for mesh in root.iterfind("link/visual/geometry/mesh"):
        filename = mesh.get("filename", "")
        if not filename.lower().endswith(".stl"):
            continue
        path = _mesh_file(filename, urdf, packages)
        if path is None or not path.is_file():
            continue
        # a file:// URI: Drake refuses a bare path in a URDF parsed from a string
        mesh.set("filename", obj_of_stl(path).as_uri())
        changed = True
    return changed


def urdf_text(description: RobotDescription):
    """The URDF of a description as Drake parses it: welded and mimic joints made fixed, their
    transmissions dropped, collision geometry dropped when the feet get spheres instead, and
    visual STL meshes drawn from OBJ copies (`drake_hid.robot.meshes`).

    Returns:
        (path, text): the URDF file, and the edited text, or None when nothing is edited (then
        the file is parsed as it is).
    """
    path = urdf_path(description)
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        raise ModelError(f"{description.where()}: URDF {path} is not valid XML: {error}") \
            from None
    joints = _joint_elements(root)
    welds = dict(description.weld_joints)
    for name in welds:
        if name not in joints:
            raise ModelError(f"{description.where()}: weld_joints names {name!r}, which is not a "
                             f"joint of {path.name}")
    if description.weld_mimic_joints:
        for name, joint in joints.items():
            mimic = joint.find("mimic")
            if mimic is not None and name not in welds:
                welds[name] = (float(mimic.get("multiplier", "1")) *
                               welds.get(mimic.get("joint"), 0.0) +
                               float(mimic.get("offset", "0")))
    for name, angle in welds.items():
        _weld_in_text(joints[name], float(angle))
    if welds:
        for transmission in root.findall("transmission"):
            for joint in transmission.findall("joint"):
                if joint.get("name") in welds:
                    transmission.remove(joint)
            if not transmission.findall("joint"):
                root.remove(transmission)
    if description.contact.replace_collision_geometry:
        for link in root.findall("link"):
            for collision in link.findall("collision"):
                link.remove(collision)
    converted = _visual_stl_as_obj(root, path, package_directories(description))
    if not welds and not description.contact.replace_collision_geometry and not converted:
        return path, None
    return path, ElementTree.tostring(root, encoding="unicode")


_MIMIC_MESSAGE = re.compile(r"Joint '([^']+)' which has 0 DOF cannot mimic joint '([^']+)'")


def _parse(parser, description, path, text):
    try:
        if text is None:
            return parser.AddModels(str(path))
        return parser.AddModelsFromString(text, "urdf")
    except RuntimeError as error:
        message = str(error)
        match = _MIMIC_MESSAGE.search(message)
        if match:
            raise ModelError(
                f"{description.where()}: Drake cannot parse {description.urdf}: joint "
                f"{match.group(1)!r} mimics joint {match.group(2)!r}, and Drake does not model "
                f"a mimic joint of 0 DoF. Weld the mimic joints (weld_mimic_joints: true) or list "
                f"{match.group(1)!r} under weld_joints (and {match.group(2)!r} too if it is a "
                f"gripper that balancing does not need)") from None
        raise ModelError(f"{description.where()}: Drake cannot parse {description.urdf}: "
                         f"{message}") from None


def _urdf_effort_limits(text: str) -> Dict[str, float]:
    limits = {}
    for joint in ElementTree.fromstring(text).findall("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            limits[joint.get("name")] = float(limit.get("effort"))
    return limits


def _remove_actuators_of(plant, joint) -> None:
    # (The per-instance overload of GetJointActuatorIndices is empty before Finalize.)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        if actuator.joint().index() == joint.index():
            plant.RemoveJointActuator(actuator)


def _set_actuators(plant, instance, description, text) -> None:
    """Makes the plant's actuators those of `actuated_joints`, in that order, with their limits."""
    where = description.where()
    efforts = _urdf_effort_limits(text)
    for name in description.actuated_joints:
        if not plant.HasJointNamed(name, instance):
            raise ModelError(f"{where}: actuated_joints names {name!r}, which is not a joint of "
                             "the model (or was welded)")
        if plant.GetJointByName(name, instance).num_velocities() != 1:
            raise ModelError(f"{where}: actuated joint {name!r} must have one DoF")
    for index in list(plant.GetJointActuatorIndices()):
        plant.RemoveJointActuator(plant.get_joint_actuator(index))
    for name in description.actuated_joints:
        limit = description.torque_limits.get(name, efforts.get(name, 0.0))
        if not limit > 0:
            raise ModelError(f"{where}: joint {name!r} has no effort limit in the URDF; give it "
                             "one under torque_limits")
        plant.AddJointActuator(name, plant.GetJointByName(name, instance), limit)


def _add_sole_frames_and_spheres(plant, instance, description) -> None:
    from pydrake.geometry import Sphere
    from pydrake.multibody.plant import CoulombFriction

    for k, foot in enumerate(description.feet):
        if foot.parent:
            if not plant.HasBodyNamed(foot.parent, instance):
                raise ModelError(f"{description.where()}: feet[{k}].parent {foot.parent!r} is "
                                 "not a link of the model")
            parent = plant.GetBodyByName(foot.parent, instance).body_frame()
            plant.AddFrame(FixedOffsetFrame(foot.sole_frame, parent,
                                            RigidTransform(RollPitchYaw(foot.rpy), foot.xyz)))
        elif not plant.HasFrameNamed(foot.sole_frame, instance):
            raise ModelError(
                f"{description.where()}: sole frame {foot.sole_frame!r} (feet[{k}].sole_frame) "
                f"is not a frame of the model; name an existing frame or link, or give "
                f"feet[{k}].parent and its pose to add it")
        if description.contact.replace_collision_geometry and plant.geometry_source_is_registered():
            frame = plant.GetFrameByName(foot.sole_frame, instance)
            body = frame.body()
            radius = description.contact.sphere_radius
            x_min, x_max, y_min, y_max = foot.rectangle()
            X_BS = frame.GetFixedPoseInBodyFrame()
            for j, (x, y) in enumerate([(x_min, y_min), (x_min, y_max), (x_max, y_min),
                                        (x_max, y_max)]):
                plant.RegisterCollisionGeometry(
                    body, X_BS @ RigidTransform([x, y, radius]), Sphere(radius),
                    f"{foot.sole_frame}_contact_{j}", CoulombFriction(1.0, 1.0))


def add_described_robot(plant, description: RobotDescription, weld_torso: bool = False):
    """Parses a described robot into a plant that is not finalized yet.

    Args:
        plant: MultibodyPlant, not finalized; its SceneGraph (if registered) receives geometry.
        description: The robot.
        weld_torso: Replace `description.torso_joints` (and their actuators) by welds at 0.

    Returns:
        The ModelInstanceIndex of the robot.

    Raises:
        ModelError: the URDF cannot be found or parsed, or names in the description are not in it.
    """
    if plant.is_finalized():
        raise ModelError("add_described_robot needs a plant that is not finalized yet")
    where = description.where()
    path, text = urdf_text(description)
    parser = Parser(plant)
    package_map = parser.package_map()
    for name, directory in package_directories(description).items():
        if not package_map.Contains(name):
            package_map.Add(name, str(directory))
    instances = _parse(parser, description, path, text)
    if len(instances) != 1:
        raise ModelError(f"{where}: {description.urdf} holds {len(instances)} models, not one")
    (instance,) = instances
    if description.model_name:
        plant.RenameModelInstance(instance, description.model_name)
    if not plant.HasBodyNamed(description.base_link, instance):
        raise ModelError(f"{where}: base_link {description.base_link!r} is not a link of the model")
    if description.actuated_joints:
        _set_actuators(plant, instance, description,
                       text if text is not None else path.read_text())
    elif description.torque_limits:
        raise ModelError(f"{where}: torque_limits needs actuated_joints (the URDF's own "
                         "actuators keep their effort limits)")
    if weld_torso:
        for name in description.torso_joints:
            joint = plant.GetJointByName(name, instance)
            _remove_actuators_of(plant, joint)
            parent_frame, child_frame = joint.frame_on_parent(), joint.frame_on_child()
            plant.RemoveJoint(joint)
            # A revolute joint at angle 0 has coincident parent and child frames.
            plant.AddJoint(WeldJoint(f"{name}_weld", parent_frame, child_frame, RigidTransform()))
    if not list(plant.GetJointActuatorIndices()):
        raise ModelError(
            f"{where}: the model has no actuated joints ({description.urdf} has no "
            "<transmission> for them): list them under actuated_joints")
    if description.rotor_inertia > 0:
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            actuator.set_default_rotor_inertia(description.rotor_inertia)
            actuator.set_default_gear_ratio(1.0)
    _add_sole_frames_and_spheres(plant, instance, description)
    for label, names in (("torso_link", [description.torso_link]),
                         ("imu_body", [description.imu]),
                         ("feet[].contact_body", [f.contact_body for f in description.feet])):
        for name in names:
            if name and not plant.HasBodyNamed(name, instance):
                raise ModelError(f"{where}: {label} {name!r} is not a link of the model")
    for foot in description.feet:
        if foot.force_torque_joint and not plant.HasJointNamed(foot.force_torque_joint, instance):
            raise ModelError(f"{where}: force_torque_joint {foot.force_torque_joint!r} is not a "
                             "joint of the model")
    return instance


def contact_bodies(plant, instance, description: RobotDescription) -> list:
    """Each foot's body that touches the ground (left first)."""
    return [plant.GetBodyByName(foot.contact_body, instance) if foot.contact_body
            else plant.GetFrameByName(foot.sole_frame, instance).body()
            for foot in description.feet]
