# The seed's-loop push table's falls over sensor-noise seeds: push_recovery
# (diagrams/experiments.yaml, the PD momentum gains and the capture planner) on `loop: seed`,
# the torso-front and the torso-back-high push at 9.5 Ns (examples/push_table.py's points, a
# 33 ms push at 1 s), on noise seeds 1-8, with the invariant EKF's stance-sole noise at 0.01
# (its default until 2026-12-24) and at 0.001 (the default since): 32 runs of 4 s
# (docs/results/estimators.md). It is the seed's loop as it was then, with the encoders' joint
# velocities uncorrected (`estimator: {joint_velocities: encoders}`; the loop's stance correction
# came after, docs/experiments.md), so that it reproduces that page.
#
#   drake-hid sweep diagrams/sweeps/push_noise_seeds.yaml --out results/push_noise_seeds
#   drake-hid sweep-plot results/push_noise_seeds/results.csv --x point --y foot_velocity_noise \
#       --value fell
#
# `random_seed: 0` keeps each sensor's own seed (the push table's draw); N > 0 reseeds every noise
# source with N.
description: "the seed's-loop push falls over noise seeds 1-8, EKF stance-sole noise 0.01 and 0.001"

scenario:
  file: ../experiments.yaml
  name: push_recovery
  scenario_text: "{loop: seed, estimator: {joint_velocities: encoders}}"

grid:
  random_seed: [1, 2, 3, 4, 5, 6, 7, 8]
  foot_velocity_noise:
    "0.01": {estimator: {ekf: {foot_velocity_noise: 0.01}}}
    "0.001": {estimator: {ekf: {foot_velocity_noise: 0.001}}}

runs:
  - labels: {point: torso front}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-287.8788, 0.0, 0.0], p_BoBq_B: [0.12, 0.0, 0.1]}]}
  - labels: {point: "torso back, high"}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [287.8788, 0.0, 0.0], p_BoBq_B: [-0.12, 0.0, 0.3]}]}
