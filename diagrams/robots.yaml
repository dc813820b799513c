# Other humanoids than the Sarcos lower body, each from its robot description (models/<robot>/),
# with the momentum_balance hierarchy of diagrams/scenarios.yaml. The models come from the
# optional extra: pip install -e '.[robots]'.
#
#   drake-hid run diagrams/robots.yaml --scenario_name talos_standing

talos_standing: &talos_standing
  description: "Talos (example-robot-data), momentum-based balance, standing"
  duration_s: 10.0
  robot: { description: models/talos/talos.yaml, weld_torso: true }
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          # Talos's sole rectangle (models/talos/talos.yaml), shrunk by the default 0.8.
          - !CenterOfPressure { x_range_m: [-0.11, 0.10], inner_half_width_m: 0.065,
                                outer_half_width_m: 0.065 }
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !Momentum { position_integral_gain: [10, 10, 40] }
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.01 }

talos_com_sine:
  <<: *talos_standing
  description: "Talos, momentum-based balance, CoM sine of 2 cm at 0.3 Hz along y"
  references:
    com_sine: { amplitude_m: [0.0, 0.02, 0.0], frequency_hz: 0.3, start_s: 0.5 }

talos_push:
  <<: *talos_standing
  description: "Talos, momentum-based balance, one 5 Ns push at the pelvis"
  duration_s: 4.0
  pushes:
    - { body: base_link, start_s: 1.0, duration_s: 0.1, force_W: [50.0, 0.0, 0.0] }

icub_standing: &icub_standing
  description: "iCub (icub-models), momentum-based balance, standing"
  duration_s: 10.0
  robot: { description: models/icub/icub.yaml, weld_torso: true }
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler {}
          - !TorqueLimits {}
          - !Contact {}
          # iCub's sole rectangle (models/icub/icub.yaml), shrunk by the default 0.8.
          - !CenterOfPressure { x_range_m: [-0.05, 0.11], inner_half_width_m: 0.035,
                                outer_half_width_m: 0.035 }
          - !Friction { coefficient: 0.8 }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !Momentum { position_integral_gain: [10, 10, 40] }
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.01 }

icub_com_sine:
  <<: *icub_standing
  description: "iCub, momentum-based balance, CoM sine of 2 cm at 0.3 Hz along y"
  references:
    com_sine: { amplitude_m: [0.0, 0.02, 0.0], frequency_hz: 0.3, start_s: 0.5 }

icub_push:
  <<: *icub_standing
  description: "iCub, momentum-based balance, one 5 Ns push at the pelvis"
  duration_s: 4.0
  pushes:
    - { body: root_link, start_s: 1.0, duration_s: 0.1, force_W: [50.0, 0.0, 0.0] }
