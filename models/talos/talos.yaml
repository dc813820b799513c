# PAL Robotics' Talos (talos_reduced.urdf of the example-robot-data distribution, which
# `pip install -e '.[robots]'` installs): drake-hid's robot description
# (drake_hid/robot/description.py). Every number's source is in README.md beside this file.
name: Talos
urdf: package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf
packages:
  example-robot-data:
    distribution: example-robot-data
    path: cmeel.prefix/share/example-robot-data
model_name: talos
base_link: base_link
# The URDF's sole links sit 0.107 m below the ankles, on the soles' plane; the contact
# rectangles are the foot meshes' outline (x -0.116 to 0.105, y +-0.067) rounded inwards.
feet:
  - sole_frame: left_sole_link
    contact_x_m: [-0.11, 0.10]
    contact_y_m: [-0.065, 0.065]
  - sole_frame: right_sole_link
    contact_x_m: [-0.11, 0.10]
    contact_y_m: [-0.065, 0.065]
torso_link: torso_2_link
imu_body: imu_link
# Balancing uses the legs and the torso: the arms stay at the half-sitting pose of talos.srdf,
# the head and the grippers at 0, the gripper fingers' mimic joints with them.
weld_joints:
  arm_left_1_joint: 0.25847
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -0.525366
  arm_left_5_joint: 0.0
  arm_left_6_joint: 0.0
  arm_left_7_joint: 0.1
  arm_right_1_joint: -0.25847
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -0.525366
  arm_right_5_joint: 0.0
  arm_right_6_joint: 0.0
  arm_right_7_joint: 0.1
  head_1_joint: 0.0
  head_2_joint: 0.0
  gripper_left_joint: 0.0
  gripper_right_joint: 0.0
weld_mimic_joints: true
torso_joints: [torso_1_joint, torso_2_joint]
# Drake ignores the torso's two-joint transmission (not a SimpleTransmission): the actuators
# are listed, with the URDF's effort limits.
actuated_joints: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint,
                  leg_left_5_joint, leg_left_6_joint, leg_right_1_joint, leg_right_2_joint,
                  leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint,
                  torso_1_joint, torso_2_joint]
# The URDF's collision meshes are replaced by four spheres per sole (point contact).
contact:
  replace_collision_geometry: true
  sphere_radius: 0.01
# The optimiser starts from talos.srdf's half-sitting legs.
stance:
  method: optimize
  joint_positions:
    leg_left_3_joint: -0.411354
    leg_left_4_joint: 0.859395
    leg_left_5_joint: -0.448041
    leg_right_3_joint: -0.411354
    leg_right_4_joint: 0.859395
    leg_right_5_joint: -0.448041
