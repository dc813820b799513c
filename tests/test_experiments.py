"""Scenario tier: the seed's experiments of `diagrams/experiments.yaml` (issue 4).

Default tier: every scenario of the file runs briefly (1.5 s simulated) without a fall, and its
levels have exactly the seed table's row counts (REFERENCE section 3). Experiment tier
(`pytest -m experiment`): the acceptance figures measured on full runs.
"""

import sys
import pathlib

import pytest

from drake_hid.sim.experiments import SOLVE_TIME_MAXIMA_MS, paper_tables
from drake_hid.sim.scenario import load_scenario, scenario_names
from drake_hid.sim.simulation import run_scenario

REPO = pathlib.Path(__file__).resolve().parent.parent
EXPERIMENTS = REPO / "diagrams" / "experiments.yaml"
sys.path.insert(0, str(REPO / "examples"))

# (eq, ineq) rows per level in double support, from the paper's tables with 2 stance feet
# (c = 2, diagrams/tables/paper.yaml), and for full_stack_25dof_reach, which is not a table of
# the paper: full_stack_25dof with a reach level (2 hands x 3 rows) under the CoM.
PAPER_TABLES = paper_tables()
SEED_TABLES = {
    name: [tuple(level) for level in PAPER_TABLES["hierarchies"][hierarchy]["double_support"]]
    for name, hierarchy in PAPER_TABLES["scenarios"].items()}
SEED_TABLES["full_stack_25dof_reach"] = [(6 + 12, 50 + 8 + 8 + 50), (3 + 0, 0), (2 * 3, 0),
                                         (25 + 6, 0), (12, 0)]
# The single-support table on one foot: contact 6, swing foot 6, regulariser 1 x 6.
SINGLE_SUPPORT_ONE_FOOT = [
    tuple(level) for level in PAPER_TABLES["hierarchies"]["single_support"]["one_foot"]]
# The largest joint-torque change per 1 ms tick allowed across a contact switch [N m]: the
# slope of the seed's torque-tracking benchmark (a 5 N m sine at 15 Hz, 2 pi 15 5 = 471 N m/s),
# i.e. a step the hydraulic torque loop follows within one tick.
TORQUE_JUMP_BOUND_NM = 2 * 3.141592653589793 * 15 * 5 * 1e-3


def rows(levels):
    return [(level["eq_rows"], level["ineq_rows"]) for level in levels]


def test_every_scenario_has_a_seed_table():
    """Every scenario of experiments.yaml is checked against a seed table below (exact)."""
    assert sorted(scenario_names(EXPERIMENTS)) == sorted(SEED_TABLES)


def test_every_scenario_with_a_paper_table_has_its_solve_time_maximum():
    """Each scenario of diagrams/tables/paper.yaml is a scenario of experiments.yaml, and
    experiments.SOLVE_TIME_MAXIMA_MS gives it its hierarchy's maximum (exact): 5 ms for the
    unsubstituted 25-DoF stack, 3 ms substituted (REFERENCE section 3)."""
    names = scenario_names(EXPERIMENTS)
    assert set(PAPER_TABLES["scenarios"]) <= set(names)
    assert sorted(SOLVE_TIME_MAXIMA_MS) == sorted(PAPER_TABLES["scenarios"])
    assert SOLVE_TIME_MAXIMA_MS["full_stack_25dof_unsubstituted"] == 5.0
    assert SOLVE_TIME_MAXIMA_MS["full_stack_25dof"] == 3.0


@pytest.fixture(scope="module", params=sorted(SEED_TABLES))
def short_run(request):
    scenario = load_scenario(EXPERIMENTS, request.param, "{duration_s: 1.5}")
    return request.param, run_scenario(scenario).summary


def test_short_run_stands(short_run):
    """A 1.5 s run of each experiment scenario does not fall and no tick fails (exact)."""
    name, summary = short_run
    assert not summary["fell"], f"{name}: {summary['fall_reason']}"
    assert summary["failed_ticks"] == 0, name


def test_single_support_weight_shift_has_no_failed_tick():
    """Through the weight shift onto the left foot (3 s): no tick fails (exact). 392 ticks
    between 2.3 and 2.8 s failed, holding the last torques, until the cascade moved an
    inherited bound that the entry point exceeded by OSQP's accuracy (1e-9) to that point."""
    summary = run_scenario(load_scenario(EXPERIMENTS, "single_support", "{duration_s: 3.0}")).summary
    assert not summary["fell"]
    assert summary["failed_ticks"] == 0


def test_levels_match_seed_table(short_run):
    """Each scenario's per-level equality/inequality row counts equal the seed's table (exact);
    for single support also on one foot."""
    name, summary = short_run
    assert rows(summary["levels"]) == SEED_TABLES[name], name
    if name == "single_support":
        assert rows(summary["levels_single_support"]) == SINGLE_SUPPORT_ONE_FOOT


# ------------------------------------------------------------------------------------------------
# Experiment tier: the acceptance figures on full runs.

@pytest.mark.experiment
@pytest.mark.parametrize("name", ["squat_high", "squat_low"])
def test_squat_tracking(name):
    """Squatting: the fitted CoM position amplitude ratio is within [0.9, 1.1] and the phase lag
    below 20 degrees, after the first period of the sine; no fall."""
    summary = run_scenario(load_scenario(EXPERIMENTS, name)).summary
    assert not summary["fell"]
    assert 0.9 <= summary["com_amplitude_ratio"] <= 1.1
    assert abs(summary["com_phase_lag_deg"]) < 20.0


@pytest.mark.experiment
@pytest.mark.parametrize("impulse_ns", [4.5, 5.0, 5.8])
def test_single_support_sequence_and_push(impulse_ns):
    """Single support: the whole sequence (shift, unload, lift-off, 5 s on one foot with a hip
    push from the front of `impulse_ns`, put down, double support) runs without a fall; every
    torque change per tick within 20 ms of a contact switch stays below TORQUE_JUMP_BOUND_NM
    (0.47 N m); the stance CoP stays inside the foot (issue 4): the controller's CoP region is
    the shrunk rear part of the foot (rear 0.145 m of heel to metatarsal, shrink 0.8), at least
    10 mm inside the foot's edges, so a CoP beyond that region by less than 10 mm is still on
    the foot. (Under the push the level's slack lets the planned CoP pass the region's heel
    edge by about 0.9 mm: the saturation near the heel the journal reports.)"""
    from single_support import push_text

    summary = run_scenario(load_scenario(EXPERIMENTS, "single_support",
                                         push_text(impulse_ns))).summary
    assert not summary["fell"], summary["fall_reason"]
    assert len(summary["torque_jumps"]) == 2
    assert summary["max_torque_jump_nm"] < TORQUE_JUMP_BOUND_NM
    assert summary["cop_violation_max_m"] < FOOT_MARGIN_OUTSIDE_COP_REGION_M


# The shrunk CoP region lies this far inside the foot at its closest edge (lateral: the foot's
# half-widths 0.04 / 0.06 m shrunk by 0.8 about their centre leave 0.010 m; the heel 0.0145 m).
FOOT_MARGIN_OUTSIDE_COP_REGION_M = 0.010


def _push_cases():
    from push_table import IMPULSES_NS, POINTS

    return [(point, impulse) for point in POINTS for impulse in IMPULSES_NS]


@pytest.mark.experiment
@pytest.mark.parametrize("point,impulse_ns", _push_cases())
def test_push_table_no_fall(point, impulse_ns):
    """Push recovery with the momentum PD task and the capture planner: no fall at any of the 28
    pushes (7 points x 4 strengths up to 9.5 Ns, 288 N peak), no failed tick, and the CoM is
    back within 1 cm of its reference by the end of the 4 s run. (Without the planner the
    torso-front and torso-back-high 9.5 Ns pushes fall: test_push_without_planner_falls.)"""
    from push_table import push_text

    summary = run_scenario(load_scenario(EXPERIMENTS, "push_recovery",
                                         push_text(point, impulse_ns))).summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["failed_ticks"] == 0
    assert summary["pushes"][0]["recovery_time_s"] is not None


@pytest.mark.experiment
@pytest.mark.parametrize("point", ["torso front", "torso back, high"])
def test_push_without_planner_falls(point):
    """The reason for the capture planner: with it off (and the momentum task's angular rows at
    full weight, as before it), the two hardest 9.5 Ns pushes fall."""
    from push_table import push_text

    text = push_text(point, 9.5)[:-1] + (
        ", capture_planner: {enabled: false}}")
    scenario = load_scenario(EXPERIMENTS, "push_recovery", text)
    for level in scenario.controller.levels:
        for task in level.tasks:
            if hasattr(task, "angular_weight"):
                task.angular_weight = 1.0
    assert run_scenario(scenario).summary["fell"]


@pytest.mark.experiment
def test_full_stack_25dof_reach_tracks_the_hands_under_the_com():
    """The reach level under the CoM: both hands follow their references (simulated plant's
    hand frames against initial position + offset) within 5 mm throughout and 0.1 mm at the
    keyframes where they hold (4.0 and 7.0 s), while the CoM stays within 0.1 mm of its
    reference, the left hand 0.6 m forward (past the arm's 0.58 m reach from the shoulder's
    start) included; no fall, no failed tick."""
    summary = run_scenario(load_scenario(EXPERIMENTS, "full_stack_25dof_reach")).summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["failed_ticks"] == 0
    assert summary["com_error_max_m"] < 1e-4
    assert max(summary["hand_error_max_m"]) < 5e-3
    holds = {row["time_s"]: row["error_m"] for row in summary["hand_error_at_keyframes_m"]}
    assert max(holds[4.0]) < 1e-4 and max(holds[7.0]) < 1e-4


@pytest.mark.experiment
def test_full_stack_25dof_balances():
    """The 25-DoF full stack balances through its CoM motion (8 s) without a fall or a failed
    tick, and the CoM stays within 1 cm of its reference."""
    summary = run_scenario(load_scenario(EXPERIMENTS, "full_stack_25dof")).summary
    assert not summary["fell"]
    assert summary["failed_ticks"] == 0
    assert summary["com_error_max_m"] < 0.01
