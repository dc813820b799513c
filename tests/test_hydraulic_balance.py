"""Scenario tier: momentum_balance on hydraulic actuators with sensor noise (issue 3 acceptance).

The controller's torques go to the hydraulic force loops and the plant receives the pistons'
torques; the sensors (joints, load cells, foot F/T, IMU) run with their default noise. The
controller's state input is still the true state (no estimator yet). Criteria as the ideal
actuators' tests in tests/test_balance.py: stands 10 s with the CoM within 5 mm of its
reference, and survives each of the four 5 Ns pelvis pushes with the CoM back within 1 cm within
2 s of the push's end.

Measured 2026-12-13 (2 shared cores): stand 10 s, CoM error max 2.5 mm; pushes back/front/
left/right: CoM excursion 16.9/9.2/11.2/11.1 mm, back within 1 cm after 0.59/0.00/0.32/0.32 s.
The module takes about 48 s of wall time (RTF about 0.55), so it stays in the default tier.
"""

import numpy as np
import pytest

from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

SCENARIOS = "diagrams/scenarios.yaml"
HYDRAULIC = "actuator: !Hydraulic {}, sensors: {enabled: true}"
# The foundation issue's four pushes (as tests/test_balance.py).
PUSHES = {"front": [-50.0, 0.0, 0.0], "back": [50.0, 0.0, 0.0], "left": [0.0, -50.0, 0.0],
          "right": [0.0, 50.0, 0.0]}


def check_every_tick(result, cop_tolerance_m=1e-6):
    """As tests/test_balance.py: every tick the controller's plan has a Newton-Euler residual
    <= 1e-6, forces in the friction pyramids and CoPs in the feet (within 1e-6 N and
    `cop_tolerance_m`), and no failed tick."""
    summary = result.summary
    assert summary["newton_euler_residual_max"] <= 1e-6
    assert summary["friction_violation_max_n"] <= 1e-6 * 450
    assert summary["cop_violation_max_m"] <= cop_tolerance_m
    assert summary["failed_ticks"] == 0


@pytest.fixture(scope="module")
def standing():
    scenario = load_scenario(SCENARIOS, "momentum_balance", f"{{{HYDRAULIC}, duration_s: 10.0}}")
    return run_scenario(scenario)


def test_hydraulic_momentum_balance_stands_10_s(standing):
    """Stands 10 s on hydraulic actuators with sensors on: no fall, CoM error max < 5 mm (the CoM
    from the simulated plant's state, against the constant reference)."""
    summary = standing.summary
    print(f"\nhydraulic stand: fell {summary['fell']}, CoM error max "
          f"{1e3 * summary['com_error_max_m']:.2f} mm, final "
          f"{1e3 * summary['com_error_final_m']:.2f} mm, RTF {summary['realtime_factor']:.2f}")
    assert not summary["fell"], summary["fall_reason"]
    assert summary["duration_s"] == pytest.approx(10.0, abs=1e-9)
    assert summary["com_error_max_m"] < 5e-3


def test_hydraulic_standing_delivers_the_commanded_torques(standing):
    """Issue 17 item 2 on the robot: standing, every joint commanded more than 1 N m gets it from
    its piston within 0.5 % (the plant's applied actuation against the controller's command,
    means over the last 5 s). Measured 2026-12-23: within 1e-5 on every such joint; before the
    force loops' integral term, 1.6-4.1 % short."""
    logs = standing.logs
    late = logs["actuation_time"] > 5.0
    command = logs["actuation"][late].mean(axis=0)
    applied = logs["applied_torque"][late].mean(axis=0)
    held = np.abs(command) > 1.0
    assert held.sum() >= 4
    ratio = applied[held] / command[held]
    print(f"\nstanding: delivered / commanded {ratio.round(5)}")
    np.testing.assert_allclose(ratio, 1.0, atol=5e-3)


def test_hydraulic_momentum_balance_every_tick_consistent(standing):
    """The controller's own plan stays consistent (its Newton-Euler rows, friction, CoP) while
    the plant receives the pistons' torques instead of the plan's."""
    check_every_tick(standing)


@pytest.mark.parametrize("side", sorted(PUSHES))
def test_hydraulic_push_recovery_5_ns(side):
    """A 5 Ns push (50 N for 0.1 s at 1.0 s) at the pelvis from each side, 3.5 s runs: no fall,
    and the CoM back within 1 cm of its reference within 2 s of the push's end."""
    force = PUSHES[side]
    text = (f"{{{HYDRAULIC}, duration_s: 3.5, pushes: [{{body: pelvis, start_s: 1.0, "
            f"duration_s: 0.1, force_W: {force}}}]}}")
    result = run_scenario(load_scenario(SCENARIOS, "momentum_balance", text))
    summary = result.summary
    (push,) = summary["pushes"]
    recovery = push["recovery_time_s"]
    print(f"\nhydraulic push {side}: fell {summary['fell']}, CoM excursion "
          f"{1e3 * push['com_excursion_m']:.1f} mm, recovery "
          f"{'none' if recovery is None else f'{recovery:.2f} s'}, "
          f"RTF {summary['realtime_factor']:.2f}")
    assert not summary["fell"], summary["fall_reason"]
    assert push["impulse_ns"] == pytest.approx(5.0, abs=1e-9)
    assert recovery is not None and recovery <= 2.0
    # The plan's consistency. Under the back push the constraint level goes infeasible for a
    # few ticks with the pistons' torques (ideal actuators: never), and the cascade resolves it
    # by slack: Newton-Euler rows are hard and stay exact, no tick fails, and the friction rows
    # (scaled by 1 / (m g), m g < 450 N) are broken by no more than the slack the level reports;
    # the plan's CoP stays within 1 cm of its region (measured up to 8 mm, 2026-12-13).
    assert summary["newton_euler_residual_max"] <= 1e-6
    assert summary["failed_ticks"] == 0
    slack = max(1e-6, summary["levels"][0]["max_slack"])
    assert summary["friction_violation_max_n"] <= slack * 450
    assert summary["cop_violation_max_m"] <= 1e-2


def test_hydraulic_run_logs_applied_torques_and_sensor_readings(standing):
    """The run's logs carry the torques the plant applied and the sensors' readings.

    Independent check: the load cells (noise 0.3 N m, filtered at 50 Hz) read, on average over
    the last 9 s, the plant's net actuation to within 0.05 N m per joint. (What the pistons
    deliver against the command: test_hydraulic_standing_delivers_the_commanded_torques.)
    """
    logs = standing.logs
    for key in ("applied_torque", "sensor_load_cells", "sensor_joint_state",
                "sensor_l_ft_sensor", "sensor_r_ft_sensor", "sensor_imu_orientation"):
        assert key in logs and len(logs[key]) == len(logs[key + "_time"]) > 0, key
    late = logs["applied_torque_time"] > 1.0
    applied = logs["applied_torque"][late].mean(axis=0)
    cells = logs["sensor_load_cells"][logs["sensor_load_cells_time"] > 1.0].mean(axis=0)
    print(f"\nload cells - applied, mean per joint: max {abs(cells - applied).max():.4f} N m")
    assert np.all(np.abs(cells - applied) <= 0.05)
