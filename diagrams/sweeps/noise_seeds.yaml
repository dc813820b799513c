# The noise-seed study of docs/results/single_support.md: single support (diagrams/experiments.yaml) on the
# robot's loop (hydraulic actuators, sensors, state estimator with its 100 N stance threshold),
# the three hip pushes from the front (4.5, 5.0, 5.8 Ns over 0.1 s at 8.5 s) on each of the
# sensor noise seeds 0-7: 24 runs of 17 s. The forces are those of the docs' loop
# (`python -c "print(-$J / 0.1)"`: -57.99999999999999 N for 5.8 Ns).
#
#   drake-hid sweep diagrams/sweeps/noise_seeds.yaml --out results/noise_seeds
#   drake-hid sweep-plot results/noise_seeds/results.csv --x impulse_ns --y random_seed \
#       --value fell
#
# `random_seed: 0` keeps each sensor's own seed; N > 0 reseeds every noise source with N.
description: "single support on the hydraulic + sensors + estimator loop, noise seeds 0-7 x 3 hip pushes"

scenario:
  file: ../experiments.yaml
  name: single_support
  scenario_text: "{actuator: !Hydraulic {}, sensors: {enabled: true},
                   estimator: {enabled: true, stance_force_threshold_n: 100}}"

grid:
  random_seed: [0, 1, 2, 3, 4, 5, 6, 7]

runs:
  - labels: {impulse_ns: 4.5}
    overrides: {pushes: [{body: pelvis, start_s: 8.5, duration_s: 0.1, force_W: [-45.0, 0.0, 0.0],
                          p_BoBq_B: [0.1, 0.0, 0.0]}]}
  - labels: {impulse_ns: 5.0}
    overrides: {pushes: [{body: pelvis, start_s: 8.5, duration_s: 0.1, force_W: [-50.0, 0.0, 0.0],
                          p_BoBq_B: [0.1, 0.0, 0.0]}]}
  - labels: {impulse_ns: 5.8}
    overrides: {pushes: [{body: pelvis, start_s: 8.5, duration_s: 0.1,
                          force_W: [-57.99999999999999, 0.0, 0.0], p_BoBq_B: [0.1, 0.0, 0.0]}]}
