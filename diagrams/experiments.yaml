# The seed's experiments (REFERENCE sections 3 and 4): `drake-hid run diagrams/experiments.yaml
# --scenario_name NAME`. Each scenario's levels reproduce the seed's table row for row; the row
# counts are printed in the summary (`levels`). Results and the commands behind them:
# docs/experiments.md.

# Squatting, 14 DoF (seed table: max 0.9 ms). 1) Newton-Euler 6 eq, torque limits 2x14;
# 2) contact 2x6 eq, CoP 2x4, friction 2x4, joint acceleration limits 2x14; 3) CoG PD 3 eq;
# 4) posture 14+6 eq; 5) force regulariser 2x6 eq. The CoM follows a vertical sine
# z(t) = z0 + A (cos(2 pi f t) - 1): here A = 6 cm at 0.25 Hz (12 cm peak to peak).
squat_high:
  description: "squatting, 0.25 Hz, 6 cm amplitude (seed table: max 0.9 ms)"
  duration_s: 12.5
  references:
    com_sine: { amplitude_m: [0.0, 0.0, 0.06], frequency_hz: 0.25, start_s: 0.5 }
  hierarchical_controller:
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
  hierarchical_controller:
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
  hierarchical_controller:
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
          - !Posture { include_base: false, weight: 0.1 }
      - name: forces
        tasks:
          - !ForceRegularizer {}
