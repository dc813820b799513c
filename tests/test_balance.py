"""Scenario tier: the momentum-based balance experiment of the seed (issue 2 acceptance).

Each test runs the real diagram (discrete MultibodyPlant with SAP point contact, the hierarchical
controller on its own plant, OSQP through MathematicalProgram) and checks measured criteria.
"""

import numpy as np
import pytest

from drake_hid.sim.experiments import paper_tables
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

SCENARIOS = "diagrams/scenarios.yaml"

# The paper's momentum-based balance table, level by level: (equality rows, inequality rows)
# (diagrams/tables/paper.yaml).
#   1: Newton-Euler 6 eq, torque limits 2x14, contact 2x6 eq, CoP 2x4, friction 2x4, joint acc 2x14
#   2: momentum 6 eq, posture 14+6 eq, force regulariser 2x6 eq
SEED_TABLE_MOMENTUM_BALANCE = [
    tuple(level)
    for level in paper_tables()["hierarchies"]["momentum_balance"]["double_support"]]


def check_every_tick(result):
    """Every tick: Newton-Euler residual <= 1e-6, forces in the friction pyramids and CoPs in the
    feet (within 1e-6 N and 1e-6 m, the solver's tolerance on unit-scaled rows), no failed tick."""
    summary = result.summary
    assert summary["newton_euler_residual_max"] <= 1e-6
    assert summary["friction_violation_max_n"] <= 1e-6 * 450
    assert summary["cop_violation_max_m"] <= 1e-6
    assert summary["failed_ticks"] == 0


@pytest.fixture(scope="module")
def standing():
    scenario = load_scenario(SCENARIOS, "momentum_balance", "{duration_s: 10.0}")
    return run_scenario(scenario)


def test_momentum_balance_stands_10_s(standing):
    """momentum_balance stands 10 s without pushes: no fall and CoM drift below 5 mm (the CoM
    computed from the simulated plant's state, against the constant reference)."""
    summary = standing.summary
    assert not summary["fell"]
    assert summary["duration_s"] == pytest.approx(10.0, abs=1e-9)
    assert summary["com_error_max_m"] < 5e-3


def test_momentum_balance_every_tick_consistent(standing):
    check_every_tick(standing)


def test_momentum_balance_levels_match_seed_table(standing):
    """The summary's per-level row counts equal the seed's table row for row."""
    rows = [(level["eq_rows"], level["ineq_rows"]) for level in standing.summary["levels"]]
    assert rows == SEED_TABLE_MOMENTUM_BALANCE


PUSHES = {"front": [-50.0, 0.0, 0.0], "back": [50.0, 0.0, 0.0], "left": [0.0, -50.0, 0.0],
          "right": [0.0, 50.0, 0.0]}


@pytest.mark.parametrize("side", sorted(PUSHES))
def test_push_recovery_5_ns(side):
    """A 5 Ns push (50 N for 0.1 s) at the pelvis from each side: no fall, and the CoM is back
    within 1 cm of its reference within 2 s of the push's end (and stays there)."""
    force = PUSHES[side]
    text = (f"{{duration_s: 3.5, pushes: [{{body: pelvis, start_s: 1.0, duration_s: 0.1, "
            f"force_W: {force}}}]}}")
    result = run_scenario(load_scenario(SCENARIOS, "push_recovery", text))
    summary = result.summary
    assert not summary["fell"], summary["fall_reason"]
    (push,) = summary["pushes"]
    assert push["impulse_ns"] == pytest.approx(5.0, abs=1e-9)
    assert push["recovery_time_s"] is not None and push["recovery_time_s"] <= 2.0
    check_every_tick(result)
