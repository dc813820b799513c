# The seed's optimal contact-force distribution experiment (Righetti 2013; REFERENCE sections 3, 4):
# the ground tilted by 0.25 rad about World x (the fall line runs along World y, uphill +y), static
# friction 0.4. The robot stands across the fall line (left foot uphill), feet flat on the slope,
# pelvis upright (robot/stance.py place_on_slope), and sways its CoM up and down the slope.
# `drake-hid run diagrams/slope.yaml --scenario_name slope_optimal`; examples/slope.py runs all three.

slope_optimal:
  description: "0.25 rad slope, mu 0.4: orthogonal decomposition, optimal force distribution"
  duration_s: 5.5
  ground: { slope_rad: 0.25, friction_coefficient: 0.4 }
  references: &sway
    # CoM 4 cm up the slope, hold, 4 cm down the slope, hold, back (quintic blends of 1 s).
    keyframes:
      - { time_s: 0.5 }
      - { time_s: 1.5, com_offset_m: [0.0, 0.04, 0.0] }
      - { time_s: 2.0, com_offset_m: [0.0, 0.04, 0.0] }
      - { time_s: 3.0, com_offset_m: [0.0, -0.04, 0.0] }
      - { time_s: 3.5, com_offset_m: [0.0, -0.04, 0.0] }
      - { time_s: 4.5 }
  controller: !Orthogonal
    distribution: optimal
    # A margin below the plant's 0.4: torques reach the plant one tick late.
    friction: { coefficient: 0.35 }

slope_min_torque:
  description: "0.25 rad slope, mu 0.4: orthogonal decomposition, minimum-torque distribution"
  duration_s: 5.5
  ground: { slope_rad: 0.25, friction_coefficient: 0.4 }
  references: *sway
  controller: !Orthogonal
    distribution: min_torque

# The hierarchy on the same slope and sway: its friction rows assume mu 0.35 as well.
# CoP and friction rows in the slope's frame (`frame: ground`, tasks/surface.py): in the soles'
# measured frames the constraint level needed slack (6.5e-2 on 0.3 % of ticks, CoP 0.2 mm out).
slope_hierarchical:
  description: "0.25 rad slope, mu 0.4: hierarchical inverse dynamics (momentum-based balance)"
  duration_s: 5.5
  ground: { slope_rad: 0.25, friction_coefficient: 0.4 }
  references: *sway
  controller: !Hierarchical
    levels:
      - name: constraints
        tasks:
          - !NewtonEuler { weight: 1000.0 }
          - !TorqueLimits {}
          - !Contact { weight: 100.0 }
          - !CenterOfPressure { frame: ground }
          - !Friction { coefficient: 0.35, frame: ground }
          - !JointAccelerationLimits {}
      - name: motion
        tasks:
          - !Momentum {}
          - !Posture { weight: 0.1 }
          - !ForceRegularizer { weight: 0.001 }
