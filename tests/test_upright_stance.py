"""The upright stance (`robot.stance_method: sarcos_upright`, issue 17 item 7) in a closed loop."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.common.eigen_geometry import Quaternion

from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

SCENARIOS = "diagrams/scenarios.yaml"


@pytest.fixture(scope="module")
def upright_run():
    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{duration_s: 1.5, robot: {stance_method: sarcos_upright}}")
    return run_scenario(scenario)


def pelvis_pitch(state):
    w, x, y, z = state[:4]  # the floating base's quaternion comes first in Drake's q
    return RotationMatrix(Quaternion(w, x, y, z)).ToRollPitchYaw().pitch_angle()


def test_the_upright_stance_balances_with_its_pelvis_level(upright_run):
    """Momentum balance from the upright stance stands 1.5 s with the CoM within 1 mm of its
    reference, and the pelvis stays within 0.05 rad of level (issue 17's criterion) at every
    logged state, where the leaning stance holds it near -0.24 rad."""
    summary, logs = upright_run.summary, upright_run.logs
    assert not summary["fell"]
    assert summary["com_error_max_m"] <= 1e-3
    pitches = np.array([pelvis_pitch(state) for state in logs["state"]])
    assert np.max(np.abs(pitches)) < 0.05
    leaning = run_scenario(load_scenario(SCENARIOS, "momentum_balance", "{duration_s: 0.01}"))
    assert pelvis_pitch(leaning.logs["state"][0]) < -0.2
