# IIT's iCub (iCubGazeboV2_7/model.urdf of the icub-models distribution, which
# `pip install -e '.[robots]'` installs): drake-hid's robot description
# (drake_hid/robot/description.py). Every number's source is in README.md beside this file.
name: iCub
urdf: package://iCub/robots/iCubGazeboV2_7/model.urdf
packages:
  iCub:
    distribution: icub-models
    path: ../../../share/iCub
model_name: icub
base_link: root_link
# The URDF's sole frames (z up, x forward, on the sole plane); the contact rectangle is the
# sole skin's taxel outline (x -0.052 to 0.116, y +-0.037 in the foot frame) rounded inwards.
feet:
  - sole_frame: l_sole
    contact_x_m: [-0.05, 0.11]
    contact_y_m: [-0.035, 0.035]
  - sole_frame: r_sole
    contact_x_m: [-0.05, 0.11]
    contact_y_m: [-0.035, 0.035]
torso_link: chest
imu_body: root_link
# Balancing uses the legs (and the torso when it is not welded): arms and neck are welded,
# the arms a little away from the body with the elbows bent (inside their ranges).
weld_joints:
  neck_pitch: 0.0
  neck_roll: 0.0
  neck_yaw: 0.0
  l_shoulder_pitch: -0.3
  l_shoulder_roll: 0.3
  l_shoulder_yaw: 0.0
  l_elbow: 0.6
  l_wrist_prosup: 0.0
  l_wrist_pitch: 0.0
  l_wrist_yaw: 0.0
  r_shoulder_pitch: -0.3
  r_shoulder_roll: 0.3
  r_shoulder_yaw: 0.0
  r_elbow: 0.6
  r_wrist_prosup: 0.0
  r_wrist_pitch: 0.0
  r_wrist_yaw: 0.0
torso_joints: [torso_pitch, torso_roll, torso_yaw]
# The URDF has no transmissions: the actuators are listed. Legs: the URDF's effort limits.
# Torso: the URDF's 50000 N m is a placeholder; 30 N m is an estimate.
actuated_joints: [l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll,
                  r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll,
                  torso_pitch, torso_roll, torso_yaw]
torque_limits: { torso_pitch: 30.0, torso_roll: 30.0, torso_yaw: 30.0 }
contact:
  replace_collision_geometry: true
  sphere_radius: 0.005
# A bent-knee starting guess for the optimiser.
stance:
  method: optimize
  joint_positions:
    l_hip_pitch: 0.3
    l_knee: -0.6
    l_ankle_pitch: -0.3
    r_hip_pitch: 0.3
    r_knee: -0.6
    r_ankle_pitch: -0.3
