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
