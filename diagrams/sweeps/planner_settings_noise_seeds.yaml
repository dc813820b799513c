# The seed loop's torso-front 9.5 Ns push (the push table's; examples/push_table.py --variant
# seed) under push_recovery's planner and the eight settings of planner_settings.yaml under which
# it stood on the table's noise draw, each on noise seeds 1-8: 72 runs of 4 s, about 6 min on 2
# workers (docs/results/push_recovery.md, "The planner's settings at the falls"). The seed's loop
# as it was then, with the encoders' joint velocities uncorrected (`estimator: {joint_velocities:
# encoders}`; with the loop's stance correction, which came after, the push stands on all 8).
#
#   drake-hid sweep diagrams/sweeps/planner_settings_noise_seeds.yaml \
#       --out results/planner_settings_noise_seeds
#   drake-hid sweep-plot results/planner_settings_noise_seeds/results.csv --x random_seed \
#       --y planner --value fell
#
# `random_seed: N > 0` reseeds every noise source with N (0 is the table's draw).
description: "the seed loop's torso-front 9.5 Ns push: planner settings x noise seeds 1-8"

scenario:
  file: ../experiments.yaml
  name: push_recovery
  scenario_text: "{loop: seed, estimator: {joint_velocities: encoders}, pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-287.8788, 0.0, 0.0], p_BoBq_B: [0.12, 0, 0.1]}]}"

grid:
  random_seed: [1, 2, 3, 4, 5, 6, 7, 8]

runs:
  - labels: {planner: "defaults"}
    overrides: {capture_planner: {enabled: true}}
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
