"""Balance in closed loop on the state estimator's output (sensors with default noise and the
robot's 50 Hz joint-velocity filter).

Root cause these guard: the pelvis linear velocity used to be computed from the unfiltered gyro
plus the 50 Hz-filtered joint velocities; the two disagree by the filter's delay, which puts an
error of about (pelvis height) x (angular acceleration) x (4.5 ms) on the pelvis and CoM
velocity, and momentum balance fell after a 5 Ns push (level 1 slack ~40). The estimator now
takes all six pelvis velocities from the stance legs' kinematics, consistently lagged.
"""

import pytest

from drake_hid.scenario import load_scenario
from drake_hid.simulation import run_scenario

ESTIMATED = "sensors: {enabled: true}, estimator: {enabled: true}"


def run(extra=""):
    scenario = load_scenario("diagrams/scenarios.yaml", "push_recovery",
                             "{" + ESTIMATED + extra + "}")
    return run_scenario(scenario).summary


def test_push_recovery_on_the_estimate():
    """Rigid actuators: no fall through the 5 Ns push and the 4 s run, hard constraints need
    no slack (< 1e-3), and the CoM ends within 20 mm of its reference (measured 11.6 mm: the
    residual is a steady tilt of the orientation estimate from the gyro-bias calibration, not
    yet removed; 1 cm is the goal)."""
    summary = run()
    assert not summary["fell"]
    assert summary["levels"][0]["max_slack"] < 1e-3
    assert summary["com_error_final_m"] < 0.020


@pytest.mark.experiment
def test_push_recovery_on_the_estimate_hydraulic():
    """Hydraulic actuators: no fall through the push and the 4 s run (measured final CoM error
    42 mm: not recovered to 1 cm)."""
    summary = run(", actuator: hydraulic")
    assert not summary["fell"]
    assert summary["com_error_final_m"] < 0.060
