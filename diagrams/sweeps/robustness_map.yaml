# Robustness map: the 9.5 Ns pushes of the push table (7 points, PD momentum gains, ideal
# actuators on the true state) on 32 robots whose every link's mass (and inertia) is off by a
# factor drawn uniformly from [0.9, 1.1], seeded per sample, on ground of friction 0.3, 0.5 and
# 0.8 (the controller's friction task keeps its 0.8, and its model the nominal masses):
# 3 x 7 x 32 = 672 runs of push_recovery (4 s each).
#
#   drake-hid sweep diagrams/sweeps/robustness_map.yaml --out results/robustness_map
#   drake-hid sweep-plot results/robustness_map/results.csv --x point \
#       --y ground.friction_coefficient --value fell --out docs/results/robustness_map.png
#
# The plot gives each cell's survival fraction over its 32 samples (and writes the cells to
# docs/results/robustness_map.json); `--value pushes.0.com_excursion_m --stat max` maps the
# excursion instead. The same 32 robots (sample k's masses) appear in every cell.
description: "robustness map: link masses x0.9-1.1 (32 samples) x plant friction x 7 push points at 9.5 Ns"

scenario:
  file: ../experiments.yaml
  name: push_recovery

grid:
  ground.friction_coefficient: [0.3, 0.5, 0.8]

runs:
  - labels: {point: "torso front", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-287.8788, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, 287.8788, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.8788, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [0.0000, -287.8788, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso back, high", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [287.8788, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "pelvis front", impulse_ns: 9.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033, force_W: [-287.8788, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "torso front-left", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033, force_W: [-203.5610, -203.5610, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}

samples:
  count: 32
  seed: 18
  uniform:
    model_error.link_mass_scale: { low: 0.9, high: 1.1, per_link: true }
