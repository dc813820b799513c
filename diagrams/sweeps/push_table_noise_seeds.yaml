# The seed's-loop push table over sensor-noise draws: examples/push_table.py's 28 pushes (7 points x
# 4 impulses to 9.5 Ns, a 33 ms push at 1 s) with the PD momentum gains (push_recovery of
# diagrams/experiments.yaml, the capture planner on) on `loop: seed`, on noise seeds 1-8: 224
# runs of 4 s. The push table itself is one draw (seed 0, each sensor's own seed); this is how
# often each push falls over eight others (docs/results/seed_loop.md).
#
#   drake-hid sweep diagrams/sweeps/push_table_noise_seeds.yaml --out results/push_table_noise
#   drake-hid sweep-plot results/push_table_noise/results.csv --x point --y impulse_ns \
#       --value fell --out docs/results/push_table_seed_noise.png
#
# The forces are examples/push_table.py's (impulse / 0.033 s along the push direction, to 4
# decimals): tests/test_sweep.py holds every run's scenario equal to push_table.py's.
description: "the seed's-loop push table (PD) over noise seeds 1-8: 7 points x 4 impulses x 8 draws"

scenario:
  file: ../experiments.yaml
  name: push_recovery
  scenario_text: "{loop: seed}"

grid:
  random_seed: [1, 2, 3, 4, 5, 6, 7, 8]

runs:
  - labels: {point: "torso front", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-75.7576, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso front", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-151.5152, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso front", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-227.2727, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso front", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-287.8788, 0.0000, 0.0000], p_BoBq_B: [0.12, 0, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, 75.7576, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, 151.5152, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, 227.2727, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso right", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, 287.8788, 0.0000], p_BoBq_B: [0, -0.17, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [75.7576, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [151.5152, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [227.2727, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso back", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [287.8788, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, -75.7576, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, -151.5152, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, -227.2727, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso left", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [0.0000, -287.8788, 0.0000], p_BoBq_B: [0, 0.17, 0.1]}]}
  - labels: {point: "torso back, high", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [75.7576, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "torso back, high", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [151.5152, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "torso back, high", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [227.2727, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "torso back, high", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [287.8788, 0.0000, 0.0000], p_BoBq_B: [-0.12, 0, 0.3]}]}
  - labels: {point: "pelvis front", impulse_ns: 2.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033,
                          force_W: [-75.7576, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "pelvis front", impulse_ns: 5.0}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033,
                          force_W: [-151.5152, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "pelvis front", impulse_ns: 7.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033,
                          force_W: [-227.2727, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "pelvis front", impulse_ns: 9.5}
    overrides: {pushes: [{body: pelvis, start_s: 1.0, duration_s: 0.033,
                          force_W: [-287.8788, 0.0000, 0.0000], p_BoBq_B: [0.11, 0, 0.06]}]}
  - labels: {point: "torso front-left", impulse_ns: 2.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-53.5687, -53.5687, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
  - labels: {point: "torso front-left", impulse_ns: 5.0}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-107.1374, -107.1374, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
  - labels: {point: "torso front-left", impulse_ns: 7.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-160.7061, -160.7061, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
  - labels: {point: "torso front-left", impulse_ns: 9.5}
    overrides: {pushes: [{body: torso, start_s: 1.0, duration_s: 0.033,
                          force_W: [-203.5610, -203.5610, 0.0000], p_BoBq_B: [0.085, 0.12, 0.1]}]}
