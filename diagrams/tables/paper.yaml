# The paper's tables (Herzog et al., IROS 2014; REFERENCE section 3) as data: for each of its
# hierarchies, the rows per level and the largest controller solve time per tick it reports.
# In a folder of its own, not beside the scenario files (every diagrams/*.yaml is one). Read by
# drake_hid/sim/experiments.py (`paper_tables`, `SOLVE_TIME_MAXIMA_MS`: the examples' timing
# rows and benchmarks/bench_controller.py) and by the tests of the hierarchies' row counts
# (tests/test_experiments.py, test_balance.py, test_controller.py, test_unsubstituted.py).
#
# Each level is [equality rows, inequality rows], levels in priority order, rows as this project
# formulates them (torques substituted out unless the name says otherwise). `double_support`
# has both feet in contact (c = 2), `one_foot` one (c = 1). Solve times: i7-2600, C++ [ms].

hierarchies:
  squat:
    solve_time_max_ms: 0.9
    double_support:
      - [6, 28]    # Newton-Euler 6; torque limits 2 x 14
      - [12, 44]   # contact 2 x 6; CoP 2 x 4, friction 2 x 4, joint acceleration limits 2 x 14
      - [3, 0]     # CoM 3
      - [20, 0]    # posture 14 + 6
      - [12, 0]    # force regulariser 2 x 6

  momentum_balance:
    solve_time_max_ms: 0.4
    double_support:
      # Newton-Euler 6, contact 2 x 6; torque limits 2 x 14, CoP 2 x 4, friction 2 x 4,
      # joint acceleration limits 2 x 14
      - [18, 72]
      - [38, 0]    # momentum 6, posture 14 + 6, force regulariser 2 x 6

  single_support:
    solve_time_max_ms: 1.05
    double_support:
      - [6, 28]    # Newton-Euler 6; torque limits 2 x 14
      - [0, 44]    # CoP 2 x 4, friction 2 x 4, joint acceleration limits 2 x 14
      - [32, 0]    # momentum 6, contact 2 x 6, swing foot 0, posture 14
      - [12, 0]    # force regulariser 2 x 6
    one_foot:
      - [6, 28]
      - [0, 44]
      - [32, 0]    # momentum 6, contact 6, swing foot 6, posture 14
      - [6, 0]     # force regulariser 1 x 6

  # The 25-DoF full stack as the paper writes it, torques kept as variables.
  full_stack_25dof_unsubstituted:
    solve_time_max_ms: 5.0
    double_support:
      - [31, 0]    # equations of motion: nv = 25 + 6 rows (the paper counts the 25 joints')
      # Newton-Euler 6, contact 2 x 6; torque limits 2 x 25, CoP 2 x 4, friction 2 x 4,
      # joint acceleration limits 2 x 25
      - [18, 116]
      - [3, 0]     # CoM 3, swing foot 0
      - [31, 0]    # posture 25 + 6
      - [12, 0]    # force regulariser 2 x 6
    one_foot:
      - [31, 0]
      # contact 1 x 6; the CoP and friction rows stay 2 x 4 (a swing foot's zero wrench meets them)
      - [12, 116]
      - [9, 0]     # CoM 3, swing foot 6
      - [31, 0]
      - [6, 0]     # force regulariser 1 x 6

  # The same stack with the torques substituted out: the equations of motion are not formulated.
  full_stack_25dof:
    solve_time_max_ms: 3.0
    double_support:
      - [18, 116]
      - [3, 0]
      - [31, 0]
      - [12, 0]

# The paper's hierarchy of each scenario of diagrams/experiments.yaml that has one.
scenarios:
  squat_high: squat
  squat_low: squat
  single_support: single_support
  push_recovery: momentum_balance
  push_recovery_lqr: momentum_balance
  full_stack_25dof: full_stack_25dof
  full_stack_25dof_unsubstituted: full_stack_25dof_unsubstituted
