# The paper's experiments (REFERENCE sections 3 and 4): `drake-hid run diagrams/experiments.yaml
# --scenario_name NAME`. Each scenario's levels reproduce the paper's table row for row
# (diagrams/tables/paper.yaml, which tests/test_experiments.py checks them against); the row
# counts are printed in the summary (`levels`). Results and the commands behind them:
# docs/experiments.md and a page per experiment in docs/results/.

# Squatting, 14 DoF (seed table: max 0.9 ms). 1) Newton-Euler 6 eq, torque limits 2x14;
# 2) contact 2x6 eq, CoP 2x4, friction 2x4, joint acceleration limits 2x14; 3) CoG PD 3 eq;
# 4) posture 14+6 eq; 5) force regulariser 2x6 eq. The CoM follows a vertical sine
# z(t) = z0 + A (cos(2 pi f t) - 1): here A = 6 cm at 0.25 Hz (12 cm peak to peak).
squat_high:
  description: "squatting, 0.25 Hz, 6 cm amplitude (seed table: max 0.9 ms)"
  duration_s: 13.5
  # The CoM first rises 3 cm (straighter knees), so the 12 cm sine ends 9 cm below the nominal
  # stance: a squat to 12 cm below it drives the ankle flexion into its acceleration barrier.
  references:
    keyframes:
      - { time_s: 0.2 }
      - { time_s: 1.2, com_offset_m: [0.0, 0.0, 0.03] }
    com_sine: { amplitude_m: [0.0, 0.0, 0.06], frequency_hz: 0.25, start_s: 1.5 }
  controller: !Hierarchical
    levels:
      - name: dynamics
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
      - name: constraints
        tasks:
          - !Contact {}
          - !CenterOfPressure {}
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: center_of_mass
        tasks:
          - !CenterOfMass {}
      - name: posture
        tasks:
          - !Posture {}
      - name: forces
        tasks:
          - !ForceRegularizer {}

# The same hierarchy, 0.3 Hz and 2.5 cm amplitude (5 cm peak to peak).
squat_low:
  description: "squatting, 0.3 Hz, 2.5 cm amplitude (seed table: max 0.9 ms)"
  duration_s: 10.5
  references:
    com_sine: { amplitude_m: [0.0, 0.0, 0.025], frequency_hz: 0.3, start_s: 0.5 }
  controller: !Hierarchical
    levels:
      - name: dynamics
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
      - name: constraints
        tasks:
          - !Contact {}
          - !CenterOfPressure {}
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: center_of_mass
        tasks:
          - !CenterOfMass {}
      - name: posture
        tasks:
          - !Posture {}
      - name: forces
        tasks:
          - !ForceRegularizer {}

# Balance in single support, 14 DoF (seed table: max 1.05 ms). 1) Newton-Euler 6 eq, torque
# limits 2x14; 2) CoP 2x4, friction 2x4, joint acceleration limits 2x14; 3) momentum 6 eq,
# contact 12/6 eq, swing foot 0/6 eq, posture 14 eq; 4) force regulariser 2x6/1x6 eq. Contact
# and swing rows share level 3, so lifting the right foot turns its 6 contact rows into 6 swing
# rows without reordering the hierarchy. Sequence: shift the CoM over the left sole (1-3 s),
# unload the right foot by ramping its force share to 0 while it still touches (3-4.5 s), lift
# it by 5 cm (5-6 s), stand on one foot (6-11 s) and take a 5 Ns push at the front of the hip
# at 8.5 s, put the foot down (11-12 s), reload it (12.3-13.8 s), CoM back to the middle.
# Posture weight 0.3: with the seed's base rows left out, the joint posture is all that holds
# the pelvis orientation in the momentum's null space; at 0.1 the hydraulic actuators' torque
# errors let the pelvis pitch 0.1 rad back in the first second and 0.37 rad by the end of the
# weight shift (and with the estimator in the loop the robot fell at 2.8 s).
single_support:
  description: "single-support balance with contact switches (seed table: max 1.05 ms)"
  duration_s: 17.0
  pushes:
    - { body: pelvis, start_s: 8.5, duration_s: 0.1, force_W: [-50.0, 0.0, 0.0],
        p_BoBq_B: [0.1, 0.0, 0.0] }
  references:
    keyframes:
      - { time_s: 1.0 }
      - { time_s: 3.0, com_offset_m: [0.0, 0.09, 0.0] }
      - { time_s: 4.5, com_offset_m: [0.0, 0.09, 0.0], force_share: [1.0, 0.0] }
      - { time_s: 5.0, com_offset_m: [0.0, 0.09, 0.0], force_share: [1.0, 0.0],
          contact: [true, false] }
      - { time_s: 6.0, com_offset_m: [0.0, 0.09, 0.0], force_share: [1.0, 0.0],
          contact: [true, false], right_foot_offset_m: [0.0, 0.0, 0.05] }
      - { time_s: 11.0, com_offset_m: [0.0, 0.09, 0.0], force_share: [1.0, 0.0],
          contact: [true, false], right_foot_offset_m: [0.0, 0.0, 0.05] }
      - { time_s: 12.0, com_offset_m: [0.0, 0.09, 0.0], force_share: [1.0, 0.0],
          contact: [true, false] }
      - { time_s: 12.3, com_offset_m: [0.0, 0.09, 0.0], force_share: [1.0, 0.0] }
      - { time_s: 13.8, com_offset_m: [0.0, 0.09, 0.0] }
      - { time_s: 15.8 }
  controller: !Hierarchical
    levels:
      - name: dynamics
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
      - name: constraints
        tasks:
          - !CenterOfPressure {}
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !Momentum {}
          - !Contact { weight: 10.0 }
          - !SwingFoot { weight: 10.0 }
          - !Posture { include_base: false, weight: 0.3 }
      - name: forces
        tasks:
          - !ForceRegularizer {}

# Push recovery in double support with the seed's momentum-based balance, 14 DoF (seed table:
# max 0.4 ms). 1) Newton-Euler 6 eq, torque limits 2x14, contact 2x6 eq, CoP 2x4, friction 2x4,
# joint acceleration limits 2x14; 2) momentum PD 6 eq, posture 14+6 eq, force regulariser
# 2x6 eq. One push, set by `pushes`: here the table's strongest, 9.5 Ns (288 N for 33 ms) at the
# back of the torso above the hip. examples/push_table.py runs it for 7 points x 4 strengths.
# The CoP and friction rows are written in the ground's frame (`frame: ground`, tasks/surface.py):
# in the soles' measured frames, tilted by ~5e-4 rad, free internal forces bought CoP margin once
# the CoP saturated, twisted the legs to their torque limits and spun the feet (docs/results/push_table.md).
# The force regulariser weighs 1e-2: at 1e-3 (a curvature of 1e-6 per N^2) the motion level spent
# +-172 N of opposite fore-aft forces and 16 N m yaw moments per foot for a 1e-3 N gain in its
# momentum rows once the CoP saturated (tests/test_robustness.py).
# The capture planner (drake_hid/control/capture.py) replans the CoM x, z every 20 ms on a planar model
# within the first level's limits; without it the torso-front and torso-back-high 9.5 Ns pushes
# fall. The momentum task's angular rows weigh 0.1 so as not to damp the momentum its plans use.
push_recovery:
  description: "momentum-based balance, one 9.5 Ns push on the torso (seed table: max 0.4 ms)"
  duration_s: 4.0
  pushes:
    - { body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.9, 0.0, 0.0],
        p_BoBq_B: [-0.12, 0.0, 0.1] }
  capture_planner: { enabled: true }
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          - !CenterOfPressure { frame: ground }
          - !Friction { coefficient: 0.8, frame: ground }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !Momentum { angular_weight: 0.1, position_integral_gain: [10, 10, 40] }
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.01 }

# The momentum task's integral term (I 10, 10, 40 /s^3, within 2 cm of the reference) removes the
# steady CoM error a model error leaves (docs/results/robustness.md, tests/test_hardening.py).

# The same with the momentum task's linear gains from an LQR on the CoM double integrator
# (tasks/momentum.py: Bryson costs 2 cm, 0.2 m/s, 0.73 m/s^2 horizontally) instead of the
# robot's PD gains.
push_recovery_lqr:
  description: "momentum-based balance with LQR momentum gains, one 9.5 Ns push on the torso"
  duration_s: 4.0
  pushes:
    - { body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.9, 0.0, 0.0],
        p_BoBq_B: [-0.12, 0.0, 0.1] }
  capture_planner: { enabled: true }
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          - !CenterOfPressure { frame: ground }
          - !Friction { coefficient: 0.8, frame: ground }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !Momentum { feedback: lqr, angular_weight: 0.1,
                        position_integral_gain: [10, 10, 40] }
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.01 }

# The full stack on the 25-DoF model (legs 14, torso 3, arms 8), seed table max 3 ms with the
# torque substitution (5 ms without). Level 1 of the seed's table (the 25 equations of motion)
# disappears with the substitution: 1) Newton-Euler 6 eq, torque limits 2x25, contact c x 6 eq,
# CoP c x 4, friction c x 4, joint acceleration limits 2x25; 2) CoM PD 3 eq, swing foot
# (2 - c) x 6 eq; 3) posture 25+6 eq; 4) force regulariser c x 6 eq. Balance while the CoM
# moves: a 3 cm sideways shift and back, then a vertical sine of 2 cm at 0.3 Hz.
# The three 25-DoF stacks share two choices (docs/results/full_stack.md, "The CoM's gains"): the
# CoM's PD gains 100 / 20 [1/s^2, 1/s] (critically damped at 10 rad/s; the task's defaults are 40 /
# 12), so that on the seed's loop the force loops' tracking error moves the reaching stack's CoM by
# 0.75-0.91 mm (noise seeds 0-3, before the loop's stance correction of the joint velocities;
# 0.59 mm with it, seed 0) instead of 1.25-1.42; and, where an estimator runs, the invariant
# EKF (`estimator.enabled` stays false: the ideal loop reads the true state): the complementary
# filter's pelvis velocity keeps the soles still, which hands the encoders' noise to the CoM
# velocity with the body's lever arm, and at these gains its loop fails from the first ticks.
full_stack_25dof:
  description: "full stack, 25 DoF, torques substituted (seed table: max 3 ms)"
  duration_s: 8.0
  robot: { variant: 25dof, weld_torso: false }
  estimator: { kind: ekf }
  references:
    keyframes:
      - { time_s: 0.5 }
      - { time_s: 2.0, com_offset_m: [0.0, 0.03, 0.0] }
      - { time_s: 3.5 }
    com_sine: { amplitude_m: [0.0, 0.0, 0.02], frequency_hz: 0.3, start_s: 4.0 }
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          - !CenterOfPressure {}
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !CenterOfMass { kp: [100, 100, 100], kd: [20, 20, 20] }
          - !SwingFoot {}
      - name: posture
        tasks:
          - !Posture {}
      - name: forces
        tasks:
          - !ForceRegularizer {}

# The full stack with an arm reaching task (an extension of the seed's table): the hands'
# positions (3 rows each) get their own level under the CoM and swing foot, so balance is never
# traded for reach; posture and force regulariser as in full_stack_25dof. Both hands reach
# forward and up, hold, then the left hand goes 0.6 m forward, further than the arm reaches
# from where the shoulder starts (0.84 m away, arm 0.58 m): the reach level, with the joints
# the CoM leaves free, flexes the hips and the torso and turns the torso towards it.
# References are offsets of each hand from its initial position. Keep targets within reach of
# arm, torso and hips: an unreachable one makes the strict reach level recruit every joint the
# CoM leaves free (hip and shank rotations too) until they hit their limits, and the robot
# falls (docs/results/full_stack.md).
full_stack_25dof_reach:
  description: "full stack, 25 DoF, with two hands reaching (seed table plus 2 x 3 hand rows)"
  duration_s: 9.0
  robot: { variant: 25dof, weld_torso: false }
  estimator: { kind: ekf }
  references:
    keyframes:
      - { time_s: 0.5 }
      - { time_s: 2.0, left_hand_offset_m: [0.25, 0.04, 0.28], right_hand_offset_m: [0.2, 0.06, 0.18] }
      - { time_s: 4.0, left_hand_offset_m: [0.25, 0.04, 0.28], right_hand_offset_m: [0.2, 0.06, 0.18] }
      - { time_s: 5.5, left_hand_offset_m: [0.6, 0.0, 0.3] }
      - { time_s: 7.0, left_hand_offset_m: [0.6, 0.0, 0.3] }
      - { time_s: 8.5 }
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          - !CenterOfPressure {}
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !CenterOfMass { kp: [100, 100, 100], kd: [20, 20, 20] }
          - !SwingFoot {}
      - name: reach
        tasks:
          - !HandPosition {}
      - name: posture
        tasks:
          - !Posture {}
      - name: forces
        tasks:
          - !ForceRegularizer {}

# The same stack without the torque substitution (seed table max 5 ms): y = [qdd; tau; lambda]
# (31 + 25 + 12 variables in double support) and the seed's 5-level table. 1) equations of
# motion M qdd + h - S^T tau - Jc^T lambda = 0: the seed counts 25 rows for its 25 DoF; with the
# floating base there are nv = 25 + 6 = 31 (the 6 base rows, where S^T tau is zero, are the
# Newton-Euler rows; the 25 joint rows define tau); 2) Newton-Euler 6 eq (implied by level 1, kept
# as in the table), torque limits 2x25 ineq (bounds on the tau columns), contact c x 6 eq, CoP
# c x 4, friction c x 4, joint acceleration limits 2x25; 3) CoM PD 3 eq, swing foot (2 - c) x 6;
# 4) posture 25+6 eq; 5) force regulariser c x 6 eq. Same references as full_stack_25dof.
full_stack_25dof_unsubstituted:
  description: "full stack, 25 DoF, torques in the decision vector (seed table: max 5 ms)"
  duration_s: 8.0
  robot: { variant: 25dof, weld_torso: false }
  estimator: { kind: ekf }
  references:
    keyframes:
      - { time_s: 0.5 }
      - { time_s: 2.0, com_offset_m: [0.0, 0.03, 0.0] }
      - { time_s: 3.5 }
    com_sine: { amplitude_m: [0.0, 0.0, 0.02], frequency_hz: 0.3, start_s: 4.0 }
  controller: !Hierarchical
    substitute_torques: false
    levels:
      - name: dynamics
        tasks:
          - !EquationsOfMotion {}
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          - !CenterOfPressure {}
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !CenterOfMass { kp: [100, 100, 100], kd: [20, 20, 20] }
          - !SwingFoot {}
      - name: posture
        tasks:
          - !Posture {}
      - name: forces
        tasks:
          - !ForceRegularizer {}
