# The push recovery table (docs/results/push_table.md): 7 push points x 4 strengths up to the journal's
# 9.5 Ns, one 33 ms constant force at t = 1 s, with the momentum task's PD gains and with its
# LQR gains: 56 runs of push_recovery (diagrams/experiments.yaml, 4 s each).
#
#   drake-hid sweep diagrams/sweeps/push_table.yaml --out results/push_table_sweep
#   python examples/push_table.py --results results/push_table_sweep   # the markdown table
#
# `feedback` restates each scenario's hierarchy (pd: push_recovery's, lqr: push_recovery_lqr's;
# a labelled axis sets whole lists), which tests/test_sweep.py holds equal to the scenarios of
# diagrams/experiments.yaml. The forces are examples/push_table.py's: impulse / 0.033 s along
# the push direction, to 4 decimals.
description: "push recovery table: 7 points x 4 impulses, PD and LQR momentum gains"

_constraints: &constraints
  name: constraints
  tasks:
    - !NewtonEuler {}
    - !TorqueLimits {}
    - !Contact {}
    - !CenterOfPressure { frame: ground }
    - !Friction { coefficient: 0.8, frame: ground }
    - !JointAccelerationLimits {}

scenario:
  file: ../experiments.yaml
  name: push_recovery

grid:
  feedback:
    pd:
      controller: !Hierarchical
        levels:
          - *constraints
          - name: motion
            tasks:
              - !Momentum { angular_weight: 0.1, position_integral_gain: [10, 10, 40] }
              - !Posture { weight: 0.1 }
              - !ForceRegularizer { weight: 0.01 }
    lqr:
      controller: !Hierarchical
        levels:
          - *constraints
          - name: motion
            tasks:
              - !Momentum { feedback: lqr, angular_weight: 0.1,
                            position_integral_gain: [10, 10, 40] }
              - !Posture { weight: 0.1 }
              - !ForceRegularizer { weight: 0.01 }

# A run per push point and impulse [N s]: the table's columns as labels, the push as overrides.
runs:
  - labels: {point: "torso front", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-75.7576, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso front", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-151.5152, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso front", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-227.2727, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso front", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-287.8788, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, 75.7576, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, 151.5152, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, 227.2727, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, 287.8788, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [75.7576, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [151.5152, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [227.2727, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.8788, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, -75.7576, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, -151.5152, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, -227.2727, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, -287.8788, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso back, high", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [75.7576, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "torso back, high", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [151.5152, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "torso back, high", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [227.2727, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "torso back, high", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.8788, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "pelvis front", impulse_ns: 2.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033, force_W: [-75.7576, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "pelvis front", impulse_ns: 5.0}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033, force_W: [-151.5152, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "pelvis front", impulse_ns: 7.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033, force_W: [-227.2727, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "pelvis front", impulse_ns: 9.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033, force_W: [-287.8788, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "torso front-left", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-53.5687, -53.5687, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
  - labels: {point: "torso front-left", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-107.1374, -107.1374, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
  - labels: {point: "torso front-left", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-160.7061, -160.7061, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
  - labels: {point: "torso front-left", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-203.5610, -203.5610, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
