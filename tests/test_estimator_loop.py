"""Balance in closed loop on the state estimator's output (sensors with default noise and the
robot's 50 Hz joint-velocity filter).

Root cause these guard: the pelvis linear velocity used to be computed from the unfiltered gyro
plus the 50 Hz-filtered joint velocities; the two disagree by the filter's delay, which puts an
error of about (pelvis height) x (angular acceleration) x (4.5 ms) on the pelvis and CoM
velocity, and momentum balance fell after a 5 Ns push (level 1 slack ~40). The estimator now
takes all six pelvis velocities from the stance legs' kinematics, consistently lagged.
"""

import pytest

from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

ESTIMATED = "sensors: {enabled: true}, estimator: {enabled: true}"


def run(extra=""):
    scenario = load_scenario("diagrams/scenarios.yaml", "push_recovery",
                             "{" + ESTIMATED + extra + "}")
    return run_scenario(scenario).summary


def test_push_recovery_on_the_estimate():
    """Rigid actuators: no fall through the 5 Ns push and the 4 s run, hard constraints need
    no slack (< 1e-3), and the CoM (of the simulated plant) is back within 1 cm of its
    reference within 2 s of the push (measured 0.36 s; final error 0.9 mm)."""
    summary = run()
    assert not summary["fell"]
    assert summary["levels"][0]["max_slack"] < 1e-3
    (push,) = summary["pushes"]
    assert push["recovery_time_s"] is not None and push["recovery_time_s"] <= 2.0


@pytest.mark.experiment
def test_momentum_balance_on_the_estimate_hydraulic():
    """Hydraulic actuators on the estimate: momentum_balance stands 10 s with the CoM within
    1 cm of its reference (measured 5.4 mm max)."""
    scenario = load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                             "{" + ESTIMATED + ", actuator: !Hydraulic {}}")
    summary = run_scenario(scenario).summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["com_error_max_m"] < 0.01


@pytest.mark.experiment
def test_push_recovery_on_the_estimate_hydraulic():
    """Hydraulic actuators on the estimate: no fall through the 5 Ns push and the 4 s run, and
    the CoM back within 1 cm of its reference within 2 s of the push. (It fell at 3.6 s while
    the force regulariser weighed 1e-3.)"""
    summary = run(", actuator: !Hydraulic {}")
    assert not summary["fell"], summary["fall_reason"]
    (push,) = summary["pushes"]
    assert push["recovery_time_s"] is not None and push["recovery_time_s"] <= 2.0
