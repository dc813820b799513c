# The capture planner's settings at the pushes it does not save: the ideal loop's two falls of
# the 10.5 Ns row (torso front, torso back high; examples/push_limit.py) and the seed's loop's
# two falls of the push table (the same points at 9.5 Ns; examples/push_table.py --variant
# seed), under push_recovery's planner (diagrams/experiments.yaml; drake_hid/control/capture.py's
# CapturePlannerConfig) and with one of its settings (or a pair: the knots with their interval,
# the two posture weights) changed: 48 runs of 4 s, 160-200 s on 2 workers
# (docs/results/push_recovery.md, "The planner's settings at the falls"). The seed's loop is as it
# was then, with the encoders' joint velocities uncorrected (`estimator: {joint_velocities:
# encoders}`; with the loop's stance correction, which came after, torso front 9.5 Ns stands).
#
#   drake-hid sweep diagrams/sweeps/planner_settings.yaml --out results/planner_settings
#   drake-hid sweep-plot results/planner_settings/results.csv --x case --y planner --value fell
#
# The forces are examples/push_table.py's: impulse / 0.033 s, to 4 decimals.
description: "capture planner settings, one (or a pair) changed, at the four falling pushes (ideal 10.5 Ns, seed 9.5 Ns)"

scenario:
  file: ../experiments.yaml
  name: push_recovery

grid:
  case:
    "ideal, torso front 10.5 Ns": {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-318.1818, 0.0, 0.0], p_BoBq_B: [0.12, 0, 0.1]}]}
    "ideal, torso back high 10.5 Ns": {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [318.1818, 0.0, 0.0], p_BoBq_B: [-0.12, 0, 0.3]}]}
    "seed, torso front 9.5 Ns": {loop: seed, estimator: {joint_velocities: encoders}, pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-287.8788, 0.0, 0.0], p_BoBq_B: [0.12, 0, 0.1]}]}
    "seed, torso back high 9.5 Ns": {loop: seed, estimator: {joint_velocities: encoders}, pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.8788, 0.0, 0.0], p_BoBq_B: [-0.12, 0, 0.3]}]}

runs:
  - labels: {planner: "defaults"}
    overrides: {capture_planner: {enabled: true}}
  - labels: {planner: "period_s 0.01"}
    overrides: {capture_planner: {enabled: true, period_s: 0.01}}
  - labels: {planner: "knots 40 (1.6 s)"}
    overrides: {capture_planner: {enabled: true, knots: 40}}
  - labels: {planner: "knots 40 x 0.03 s"}
    overrides: {capture_planner: {enabled: true, knots: 40, knot_interval_s: 0.03}}
  - labels: {planner: "cop_margin_m 0.003"}
    overrides: {capture_planner: {enabled: true, cop_margin_m: 0.003}}
  - labels: {planner: "cop_margin_m 0"}
    overrides: {capture_planner: {enabled: true, cop_margin_m: 0.0}}
  - labels: {planner: "posture weights 0.1"}
    overrides: {capture_planner: {enabled: true, posture_weight: 0.1, terminal_posture_weight: 0.1}}
  - labels: {planner: "posture_weight 10"}
    overrides: {capture_planner: {enabled: true, posture_weight: 10.0}}
  - labels: {planner: "terminal_velocity_weight 100"}
    overrides: {capture_planner: {enabled: true, terminal_velocity_weight: 100.0}}
  - labels: {planner: "velocity_weight 1"}
    overrides: {capture_planner: {enabled: true, velocity_weight: 1.0}}
  - labels: {planner: "velocity_weight 0.01"}
    overrides: {capture_planner: {enabled: true, velocity_weight: 0.01}}
  - labels: {planner: "acceleration_weight 1e-3"}
    overrides: {capture_planner: {enabled: true, acceleration_weight: 0.001}}
