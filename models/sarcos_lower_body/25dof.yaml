# The Sarcos lower body with two 4-DoF arms, 25 DoF (22 with the torso welded): drake-hid's
# robot description (drake_hid/robot/description.py).
name: Sarcos 25 DoF
urdf: sarcos_25dof.urdf

# The robot's own package: its URDFs and this file are in one folder.
packages:
  sarcos_lower_body: {path: .}
model_name: sarcos
base_link: pelvis
# Sole frames at the ankle axis projected on the sole, x forward; the foot outline (heel -0.065,
# metatarsal 0.14, half-widths 0.04 inner and 0.06 outer) from README.md section 1. The contact
# spheres and F/T sensors are in the URDF.
feet:
  - sole_frame: l_sole
    contact_x_m: [-0.065, 0.14]
    contact_y_m: [-0.04, 0.06]
    contact_body: l_sole_plate
    force_torque_joint: l_ft_sensor_joint
    force_torque_frame: l_ft_sensor
  - sole_frame: r_sole
    contact_x_m: [-0.065, 0.14]
    contact_y_m: [-0.06, 0.04]
    contact_body: r_sole_plate
    force_torque_joint: r_ft_sensor_joint
    force_torque_frame: r_ft_sensor
torso_link: torso
imu_body: pelvis
torso_joints: [B_TR, B_TAA, B_TFE]
# The URDF's transmissions give the actuators and their effort limits.
stance:
  method: sarcos_pitch_search
hand_frames: [l_hand, r_hand]
