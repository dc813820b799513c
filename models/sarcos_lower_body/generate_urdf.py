"""Writes sarcos_lower_body.urdf (17 DoF) and sarcos_25dof.urdf (plus two 4-DoF arms) from one table.

Run from anywhere: ``python models/sarcos_lower_body/generate_urdf.py``. The URDFs are committed;
rerun this script after changing a number here and commit both outputs. Every number is tagged
with its source as in /work/shared/REFERENCE.md: [cfg] robot configuration, [seed] slides,
[paper] journal paper, [est] an engineering estimate (see README.md).

Frames: x forward, y left, z up. Each link frame sits on the joint that moves it. At zero joint
angles the legs hang straight down and the torso is upright.

Sign conventions (checked numerically by tests/test_model.py):
  HFE + = hip flexion (thigh forward): axis -y.
  KFE + = knee flexion (shank backward): axis +y.
  AFE + = ankle dorsiflexion (toes up): axis -y.
  HAA, AAA, TAA: axis +x. HFR, AR, TR: axis +z. TFE + = bend forward: axis +y.
  The same axes are used on both legs; asymmetric ranges of the left leg are the right leg's
  ranges mirrored ([lo, hi] -> [-hi, -lo]).
"""

import math
import pathlib

HERE = pathlib.Path(__file__).resolve().parent

# ---------------------------------------------------------------------------------------------
# Geometry [cfg] unless tagged.
HIP_HALF_SEPARATION = 0.0889  # [cfg] HAA/HFE point lateral of the pelvis centre.
THIGH_LENGTH = 0.392  # [cfg] hip to knee.
SHANK_LENGTH = 0.384  # [cfg] knee (AR) to ankle (AFE/AAA).
ANKLE_HEIGHT = 0.0512  # [cfg] ankle axis above the sole.
TORSO_JOINT_HEIGHT = 0.176  # [cfg] torso joints above the pelvis origin.
# [cfg] offset of the F/T sensor from the ankle, right foot. Interpreted with z pointing DOWN
# (sensor between foot and sole plate, 0.0079 m above the sole); y mirrored for the left foot.
FT_OFFSET_RIGHT = (0.0102, 0.0148, -0.0433)
# Foot outline in the sole frame [cfg].
HEEL_X = -0.065
METATARSAL_X = 0.14
TOE_X = 0.18
INNER_HALF_WIDTH = 0.04
OUTER_HALF_WIDTH = 0.06
CONTACT_SPHERE_RADIUS = 0.01  # [est]
SOLE_PLATE_THICKNESS = 0.008  # [est]
SOLE_PLATE_MASS = 0.15  # [est] taken from the foot's 1.694 kg.

# Masses [cfg]; the torso gives 2 x 0.01 kg to the two tiny links between its joints [est].
LEG_MASSES = {
    "HAA": 1.584,
    "HFE": 3.189,
    "HFR": 2.487,
    "KFE": 1.391,
    "AR": 3.469,
    "AFE": 0.341,
    "AAA": 1.694 - SOLE_PLATE_MASS,
}
PELVIS_MASS = 7.14
TORSO_MASS = 9.46
TORSO_INTERMEDIATE_MASS = 0.01

# name: (effort [N m], lower, upper [rad]) for the RIGHT leg [cfg].
LEG_LIMITS = {
    "HAA": (107.0, -0.51, 0.25),
    "HFE": (226.0, -0.49, 1.59),
    "HFR": (42.0, -0.44, 0.44),
    "KFE": (293.0, 0.01, 2.08),
    "AR": (74.0, -0.26, 0.26),
    "AFE": (202.0, -0.53, 0.69),
    "AAA": (167.0, -0.27, 0.26),
}
MIRRORED = {"HAA", "HFR", "AR", "AAA"}
# Torso ranges [cfg]; torso efforts [est] (not in the configuration data read).
TORSO_LIMITS = {
    "B_TR": (100.0, -0.31, 0.31),
    "B_TAA": (150.0, -0.48, 0.48),
    "B_TFE": (200.0, -0.17, 0.61),
}
VELOCITY_LIMIT = 6.0  # [est] rad/s; urdfdom requires one, Drake does not enforce it.

# Reflected actuator inertia [est], kg m^2, written as rotor_inertia with gear_ratio 1. It stands
# for piston, oil column and linkage inertia, and keeps light distal links stable under 1 kHz
# torque held over each step (one tick late through the hydraulic actuators' own update).
ROTOR_INERTIA = {
    "HAA": 0.05, "HFE": 0.05, "HFR": 0.03, "KFE": 0.05, "AR": 0.02, "AFE": 0.03, "AAA": 0.02,
    "B_TR": 0.05, "B_TAA": 0.05, "B_TFE": 0.05,
    "SFE": 0.02, "SAA": 0.02, "HR": 0.01, "EB": 0.01,
}

# Arms of the 25-DoF variant: everything [est].
SHOULDER_POSITION = (0.0, 0.21, 0.36)  # left shoulder in the torso frame; y mirrored for right.
UPPER_ARM_LENGTH = 0.28
FOREARM_LENGTH = 0.30
ARM_MASSES = {"SFE": 0.8, "SAA": 0.6, "HR": 1.8, "EB": 1.3}
# RIGHT arm; SFE + = arm forward (axis -y), SAA axis +x, HR axis +z, EB + = flexion (axis -y).
ARM_LIMITS = {
    "SFE": (120.0, -1.0, 2.8),
    "SAA": (120.0, -1.6, 0.2),
    "HR": (60.0, -1.0, 1.0),
    "EB": (80.0, 0.0, 2.4),
}
ARM_MIRRORED = {"SAA", "HR"}

COLORS = {
    "pelvis": "0.35 0.35 0.38 1",
    "torso": "0.15 0.25 0.55 1",
    "joint": "0.2 0.2 0.2 1",
    "limb": "0.85 0.55 0.15 1",
    "foot": "0.1 0.1 0.1 1",
    "plate": "0.7 0.1 0.1 1",
    "arm": "0.55 0.6 0.7 1",
}


# ---------------------------------------------------------------------------------------------
def box_inertia(m, sx, sy, sz):
    return (m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12)


def cylinder_inertia(m, r, length, axis):
    axial = m * r**2 / 2
    transverse = m * (3 * r**2 + length**2) / 12
    return tuple(axial if a == axis else transverse for a in "xyz")


def fmt(values):
    return " ".join(f"{v:.10g}" if abs(v) > 1e-12 else "0" for v in values)


AXIS_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


class Shape:
    """A primitive: kind 'box' (size) or 'cylinder' (radius, length, axis) at xyz in the link."""

    def __init__(self, kind, xyz, size=None, radius=None, length=None, axis="z"):
        self.kind, self.xyz, self.size = kind, xyz, size
        self.radius, self.length, self.axis = radius, length, axis

    def inertia(self, m):
        if self.kind == "box":
            return box_inertia(m, *self.size)
        return cylinder_inertia(m, self.radius, self.length, self.axis)

    def xml(self):
        if self.kind == "box":
            return f'<origin xyz="{fmt(self.xyz)}"/><geometry><box size="{fmt(self.size)}"/></geometry>'
        return (f'<origin xyz="{fmt(self.xyz)}" rpy="{fmt(AXIS_RPY[self.axis])}"/>'
                f'<geometry><cylinder radius="{self.radius:.6g}" length="{self.length:.6g}"/></geometry>')


class Writer:
    def __init__(self, name):
        self.lines = [
            '<?xml version="1.0"?>',
            "<!-- Generated by generate_urdf.py: edit the numbers there, not here. -->",
            "<!-- Provenance of every number: README.md in this folder. -->",
            f'<robot name="{name}" xmlns:drake="http://drake.mit.edu">',
        ]
        self.links = []
        self.actuated = []
        for material, rgba in COLORS.items():
            self.lines.append(f'  <material name="{material}"><color rgba="{rgba}"/></material>')

    def link(self, name, mass, shape=None, color="limb", collision=None, extra_visuals=()):
        self.links.append(name)
        out = [f'  <link name="{name}">']
        if mass > 0:
            com = shape.xyz
            ixx, iyy, izz = shape.inertia(mass)
            out.append(f'    <inertial><origin xyz="{fmt(com)}"/><mass value="{mass:.6g}"/>'
                       f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>'
                       "</inertial>")
        for vis in ([shape] if shape is not None else []) + list(extra_visuals):
            out.append(f'    <visual>{vis.xml()}<material name="{color}"/></visual>')
        for col in collision or []:
            out.append(f"    <collision>{col}</collision>")
        out.append("  </link>")
        self.lines += out

    def joint(self, name, kind, parent, child, xyz, axis=None, limits=None):
        out = [f'  <joint name="{name}" type="{kind}">', f'    <parent link="{parent}"/><child link="{child}"/>',
               f'    <origin xyz="{fmt(xyz)}" rpy="0 0 0"/>']
        if axis is not None:
            out.append(f'    <axis xyz="{fmt(axis)}"/>')
        if limits is not None:
            effort, lo, hi = limits
            out.append(f'    <limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{effort:.6g}" velocity="{VELOCITY_LIMIT:.6g}"/>')
            self.actuated.append(name)
        out.append("  </joint>")
        self.lines += out

    def finish(self):
        for name in self.actuated:
            rotor = ROTOR_INERTIA.get(name, ROTOR_INERTIA.get(name.split("_", 1)[1]))
            self.lines += [
                f'  <transmission name="{name}_transmission">',
                "    <type>transmission_interface/SimpleTransmission</type>",
                f'    <joint name="{name}"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>',
                f'    <actuator name="{name}_actuator">',
                f'      <drake:rotor_inertia value="{rotor:.6g}"/>',
                '      <drake:gear_ratio value="1"/>',
                "    </actuator>",
                "  </transmission>",
            ]
        # The robot never collides with itself (keeps the contact problem to robot-ground).
        self.lines.append('  <drake:collision_filter_group name="robot">')
        self.lines += [f'    <drake:member link="{name}"/>' for name in self.links]
        self.lines.append('    <drake:ignored_collision_filter_group name="robot"/>')
        self.lines.append("  </drake:collision_filter_group>")
        self.lines.append("</robot>")
        return "\n".join(self.lines) + "\n"


def collision(shape):
    return shape.xml()


def mirror_range(lo, hi):
    return -hi, -lo


def add_leg(w, side):
    """side 'L' or 'R'."""
    s = 1.0 if side == "L" else -1.0  # +1 on the left
    p = side.lower()

    def limits(j):
        effort, lo, hi = LEG_LIMITS[j]
        if side == "L" and j in MIRRORED:
            lo, hi = mirror_range(lo, hi)
        return effort, lo, hi

    hip_aa = Shape("cylinder", (0, 0, 0), radius=0.045, length=0.12, axis="x")
    hip_fe = Shape("box", (0, 0, -0.05), size=(0.12, 0.10, 0.14))
    thigh = Shape("cylinder", (0, 0, -0.20), radius=0.05, length=0.30)
    knee = Shape("cylinder", (0, 0, 0), radius=0.05, length=0.10, axis="y")
    shank = Shape("cylinder", (0, 0, -0.17), radius=0.045, length=0.30)
    ankle = Shape("cylinder", (0, 0, 0), radius=0.03, length=0.08, axis="x")
    foot_height = ANKLE_HEIGHT - SOLE_PLATE_THICKNESS
    foot_y = s * (OUTER_HALF_WIDTH - INNER_HALF_WIDTH) / 2  # centre shifted outwards
    foot = Shape("box", ((HEEL_X - 0.01 + TOE_X) / 2, foot_y, -ANKLE_HEIGHT + SOLE_PLATE_THICKNESS + foot_height / 2),
                 size=(TOE_X - HEEL_X + 0.01, INNER_HALF_WIDTH + OUTER_HALF_WIDTH, foot_height))
    ft = (FT_OFFSET_RIGHT[0], -s * FT_OFFSET_RIGHT[1], FT_OFFSET_RIGHT[2])
    # Sole frame expressed in the sole plate (sensor) frame.
    sole_in_plate = (-ft[0], -ft[1], -ANKLE_HEIGHT - ft[2])
    plate = Shape("box", (sole_in_plate[0] + (HEEL_X - 0.01 + TOE_X) / 2, sole_in_plate[1] + foot_y,
                          sole_in_plate[2] + SOLE_PLATE_THICKNESS / 2),
                  size=(TOE_X - HEEL_X + 0.01, INNER_HALF_WIDTH + OUTER_HALF_WIDTH, SOLE_PLATE_THICKNESS))
    spheres = []
    for x in (HEEL_X, METATARSAL_X):
        for y in (-s * INNER_HALF_WIDTH, s * OUTER_HALF_WIDTH):
            c = (sole_in_plate[0] + x, sole_in_plate[1] + y, sole_in_plate[2] + CONTACT_SPHERE_RADIUS)
            spheres.append(f'<origin xyz="{fmt(c)}"/><geometry><sphere radius="{CONTACT_SPHERE_RADIUS:.6g}"/></geometry>')

    w.joint(f"{side}_HAA", "revolute", "pelvis", f"{p}_hip_aa", (0, s * HIP_HALF_SEPARATION, 0), (1, 0, 0), limits("HAA"))
    w.link(f"{p}_hip_aa", LEG_MASSES["HAA"], hip_aa, "joint")
    w.joint(f"{side}_HFE", "revolute", f"{p}_hip_aa", f"{p}_hip_fe", (0, 0, 0), (0, -1, 0), limits("HFE"))
    w.link(f"{p}_hip_fe", LEG_MASSES["HFE"], hip_fe, "limb", [collision(hip_fe)])
    w.joint(f"{side}_HFR", "revolute", f"{p}_hip_fe", f"{p}_thigh", (0, 0, 0), (0, 0, 1), limits("HFR"))
    w.link(f"{p}_thigh", LEG_MASSES["HFR"], thigh, "limb", [collision(thigh)])
    w.joint(f"{side}_KFE", "revolute", f"{p}_thigh", f"{p}_knee", (0, 0, -THIGH_LENGTH), (0, 1, 0), limits("KFE"))
    w.link(f"{p}_knee", LEG_MASSES["KFE"], knee, "joint", [collision(knee)])
    w.joint(f"{side}_AR", "revolute", f"{p}_knee", f"{p}_shank", (0, 0, 0), (0, 0, 1), limits("AR"))
    w.link(f"{p}_shank", LEG_MASSES["AR"], shank, "limb", [collision(shank)])
    w.joint(f"{side}_AFE", "revolute", f"{p}_shank", f"{p}_ankle", (0, 0, -SHANK_LENGTH), (0, -1, 0), limits("AFE"))
    w.link(f"{p}_ankle", LEG_MASSES["AFE"], ankle, "joint")
    w.joint(f"{side}_AAA", "revolute", f"{p}_ankle", f"{p}_foot", (0, 0, 0), (1, 0, 0), limits("AAA"))
    w.link(f"{p}_foot", LEG_MASSES["AAA"], foot, "foot")
    # The F/T sensor is the fixed joint between foot and sole plate; the plate's frame is on it.
    w.joint(f"{p}_ft_sensor_joint", "fixed", f"{p}_foot", f"{p}_sole_plate", ft)
    w.link(f"{p}_sole_plate", SOLE_PLATE_MASS, plate, "plate", spheres)
    w.joint(f"{p}_ft_sensor_frame_joint", "fixed", f"{p}_sole_plate", f"{p}_ft_sensor", (0, 0, 0))
    w.link(f"{p}_ft_sensor", 0.0)
    w.joint(f"{p}_sole_joint", "fixed", f"{p}_foot", f"{p}_sole", (0, 0, -ANKLE_HEIGHT))
    w.link(f"{p}_sole", 0.0)


def add_arm(w, side):
    s = 1.0 if side == "L" else -1.0
    p = side.lower()

    def limits(j):
        effort, lo, hi = ARM_LIMITS[j]
        if side == "L" and j in ARM_MIRRORED:
            lo, hi = mirror_range(lo, hi)
        return effort, lo, hi

    shoulder = (SHOULDER_POSITION[0], s * SHOULDER_POSITION[1], SHOULDER_POSITION[2])
    sfe = Shape("cylinder", (0, 0, 0), radius=0.045, length=0.09, axis="y")
    saa = Shape("cylinder", (0, 0, 0), radius=0.04, length=0.09, axis="x")
    upper = Shape("cylinder", (0, 0, -UPPER_ARM_LENGTH / 2), radius=0.04, length=UPPER_ARM_LENGTH)
    fore = Shape("cylinder", (0, 0, -FOREARM_LENGTH / 2), radius=0.035, length=FOREARM_LENGTH)
    w.joint(f"{side}_SFE", "revolute", "torso", f"{p}_shoulder_fe", shoulder, (0, -1, 0), limits("SFE"))
    w.link(f"{p}_shoulder_fe", ARM_MASSES["SFE"], sfe, "joint")
    w.joint(f"{side}_SAA", "revolute", f"{p}_shoulder_fe", f"{p}_shoulder_aa", (0, 0, 0), (1, 0, 0), limits("SAA"))
    w.link(f"{p}_shoulder_aa", ARM_MASSES["SAA"], saa, "joint")
    w.joint(f"{side}_HR", "revolute", f"{p}_shoulder_aa", f"{p}_upper_arm", (0, 0, 0), (0, 0, 1), limits("HR"))
    w.link(f"{p}_upper_arm", ARM_MASSES["HR"], upper, "arm", [collision(upper)])
    w.joint(f"{side}_EB", "revolute", f"{p}_upper_arm", f"{p}_forearm", (0, 0, -UPPER_ARM_LENGTH), (0, -1, 0), limits("EB"))
    w.link(f"{p}_forearm", ARM_MASSES["EB"], fore, "arm", [collision(fore)])
    # The hand frame (massless) at the forearm's tip: what a reaching task moves.
    w.joint(f"{p}_hand_joint", "fixed", f"{p}_forearm", f"{p}_hand", (0, 0, -FOREARM_LENGTH))
    w.link(f"{p}_hand", 0.0)


def build(with_arms):
    w = Writer("sarcos_25dof" if with_arms else "sarcos_lower_body")
    pelvis = Shape("box", (0, 0, 0.06), size=(0.22, 0.30, 0.16))
    w.link("pelvis", PELVIS_MASS, pelvis, "pelvis", [collision(pelvis)])
    torso_z = (0, 0, TORSO_JOINT_HEIGHT)
    tiny = Shape("cylinder", (0, 0, 0), radius=0.03, length=0.04, axis="z")
    w.joint("B_TR", "revolute", "pelvis", "torso_rotation", torso_z, (0, 0, 1), TORSO_LIMITS["B_TR"])
    w.link("torso_rotation", TORSO_INTERMEDIATE_MASS, tiny, "joint")
    w.joint("B_TAA", "revolute", "torso_rotation", "torso_adduction", (0, 0, 0), (1, 0, 0), TORSO_LIMITS["B_TAA"])
    w.link("torso_adduction", TORSO_INTERMEDIATE_MASS, tiny, "joint")
    w.joint("B_TFE", "revolute", "torso_adduction", "torso", (0, 0, 0), (0, 1, 0), TORSO_LIMITS["B_TFE"])
    torso = Shape("box", (0, 0, 0.20), size=(0.24, 0.34, 0.40))
    w.link("torso", TORSO_MASS - 2 * TORSO_INTERMEDIATE_MASS, torso, "torso", [collision(torso)])
    for side in ("L", "R"):
        add_leg(w, side)
    if with_arms:
        for side in ("L", "R"):
            add_arm(w, side)
    return w.finish()


def main():
    for filename, with_arms in (("sarcos_lower_body.urdf", False), ("sarcos_25dof.urdf", True)):
        path = HERE / filename
        path.write_text(build(with_arms))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
