# drake-hid scenarios. Each top-level key is a scenario; `drake-hid run diagrams/scenarios.yaml
# --scenario_name NAME`. Tasks are tagged entries (!Momentum {}, ...); unknown keys are errors.

# The seed's momentum-based balance (REFERENCE section 3): one level of hard constraints, one of
# weighted motion tasks. Level 1 is passed down unsolved; most ticks need no QP at all.
# The force regulariser weighs 1e-2: at 1e-3 the level priced internal wrenches so low that,
# once the CoP saturated, it bought 1e-3 N of momentum for 170 N of opposite foot forces
# (tests/test_robustness.py); with the hydraulic actuators on the estimate the 5 Ns push
# then fell. The momentum task's integral term removes the steady CoM error a model error leaves
# (10 % more mass in the plant sank the CoM 12 mm under the PD alone; docs/results/robustness.md).
momentum_balance:
  description: "momentum-based balance, 14 DoF (seed table: max 0.4 ms)"
  duration_s: 10.0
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
          - !Momentum { position_integral_gain: [10, 10, 40] }
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.01 }

# The same with one push: 50 N for 0.1 s (5 Ns) at the pelvis from behind.
# CoP and friction rows in the ground's frame, as in experiments.yaml push_recovery.
push_recovery:
  description: "momentum-based balance, one 5 Ns push at the pelvis"
  duration_s: 4.0
  pushes:
    - { body: pelvis, start_s: 1.0, duration_s: 0.1, force_W: [50.0, 0.0, 0.0] }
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
          - !Momentum { position_integral_gain: [10, 10, 40] }
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.01 }

# The seed's torque-tracking test (Boaventura et al. 2012): the knee of a fixed-base leg, shank
# and foot as load, commanded a 15 Hz sine of 5 N m through its hydraulic force loop. Turn
# velocity compensation off with
# --scenario_text "{actuator: !Hydraulic {velocity_compensation: false}}".
torque_tracking_15hz:
  description: "hydraulic knee, 15 Hz / 5 N m sine torque"
  duration_s: 1.0
  actuator: !Hydraulic {}
  run: !TorqueBench
    joint: L_KFE
    frequency_hz: 15.0
    amplitude_nm: 5.0
