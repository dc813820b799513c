"""The 25-DoF full stack without the torque substitution (issue 4 point 4).

`full_stack_25dof_unsubstituted` solves over y = [qdd; tau; lambda] with an equations-of-motion
level first; `full_stack_25dof` over y = [qdd; lambda] with tau substituted out. Both are the same
lexicographic problem: the EoM's joint rows define tau, its base rows are the Newton-Euler rows,
and the torque limits on tau are the torque limits on the substituted expression.
"""

import numpy as np
import pytest

from drake_hid.sim.builder import build_diagram
from drake_hid.sim.experiments import EXPERIMENTS_FILE, paper_tables
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

SUBSTITUTED = "full_stack_25dof"
UNSUBSTITUTED = "full_stack_25dof_unsubstituted"
# Torques [N m] and wrenches [N, N m] of the two hierarchies agree to CLOSED_FORM_TOLERANCE where
# every level is closed form (measured: about 1e-12, rounding). Where a level is an OSQP QP both
# answers are OSQP's at its eps (1e-6, unit-scaled rows: a torque-limit row is tau / tau_max, a
# CoP row is divided by 0.1 m g), i.e. about eps times rows' scale of 1e2 to 1e3: QP_TOLERANCE
# (measured 3e-4 at eps 1e-6, 3e-6 at eps 1e-8).
CLOSED_FORM_TOLERANCE = 1e-8
QP_TOLERANCE = 1e-2
# The EoM rows are hard and every later level moves in their null space (SVD basis).
EOM_TOLERANCE = 1e-8
# The CoM reference's offset ahead [m] that makes the CoM and posture levels need QPs: a
# desired CoM acceleration of 0.4 m/s^2 at the stacks' kp of 100 / s^2 (and at 1 cm with the
# task's default 40, where the tolerances above were measured). At 1 cm with kp 100 the hip
# abduction and rotation torques reach their limits (107 and 42 N m) and the two hierarchies'
# torques differ by up to 1.5 N m at eps 1e-6 and 2.7e-3 N m at eps 1e-8 (still the solver's
# accuracy, shrinking with eps; at 4 mm: 7.3e-5 and 6.2e-11 N m).
COM_OFFSET_M = 0.004


def _controller(name, text="{duration_s: 0.3}"):
    return build_diagram(load_scenario(EXPERIMENTS_FILE, name, text)).controller


@pytest.fixture(scope="module")
def recorded():
    """States and references of a 0.3 s substituted run."""
    scenario = load_scenario(EXPERIMENTS_FILE, SUBSTITUTED, "{duration_s: 0.3}")
    built = build_diagram(scenario)
    ticks = []
    original = built.controller.compute

    def recording(x, refs):
        ticks.append((np.array(x), np.array(refs)))
        return original(x, refs)

    built.controller.compute = recording
    run_scenario(scenario, built=built)
    return ticks


@pytest.fixture(scope="module")
def controllers():
    substituted, unsubstituted = _controller(SUBSTITUTED), _controller(UNSUBSTITUTED)
    solutions = []
    solve = unsubstituted.solver.solve

    def capturing(levels):
        solution = solve(levels)
        solutions.append(solution)
        return solution

    unsubstituted.solver.solve = capturing
    return substituted, unsubstituted, solutions


def _compare(controllers, x, refs):
    c0, c1, solutions = controllers
    # compute returns its own buffers: copy before the next call.
    tau0, d0 = (a.copy() for a in c0.compute(x, refs))
    tau1, d1 = (a.copy() for a in c1.compute(x, refs))
    w0 = d0[c0.diagnostics_layout.wrenches]
    w1 = d1[c1.diagnostics_layout.wrenches]
    statuses = [d1[c1.diagnostics_layout.level(k, "status")]
                for k in range(c1.diagnostics_layout.num_levels)]
    return tau0, tau1, w0, w1, statuses, solutions[-1]


def test_layouts():
    """Substituted: y = [qdd (31); lambda (12)]; unsubstituted: [qdd (31); tau (25); lambda (12)]
    (exact)."""
    c0, c1 = _controller(SUBSTITUTED), _controller(UNSUBSTITUTED)
    assert (c0.layout.num_variables, c0.layout.wrenches) == (43, slice(31, 43))
    assert c1.layout.num_variables == 68
    assert (c1.layout.torques, c1.layout.wrenches) == (slice(31, 56), slice(56, 68))
    assert c1.layout.wrench(1) == slice(62, 68)


def test_same_torques_and_wrenches(recorded, controllers):
    """At the same states and references (every 10th tick of a 0.3 s run) both hierarchies give
    the same torques and wrenches to CLOSED_FORM_TOLERANCE (all levels closed form there), and
    the EoM rows hold to EOM_TOLERANCE in the unsubstituted solution."""
    c1 = controllers[1]
    for x, refs in recorded[::10]:
        tau0, tau1, w0, w1, statuses, solution = _compare(controllers, x, refs)
        assert np.max(np.abs(tau0 - tau1)) < CLOSED_FORM_TOLERANCE
        assert np.max(np.abs(w0 - w1)) < CLOSED_FORM_TOLERANCE
        _check_eom(c1, solution.y)


def _check_eom(controller, y):
    robot, lay, inputs = controller.robot, controller.layout, controller.inputs
    generalized = robot.M @ y[:lay.nv] + robot.h - inputs.Jc_T @ y[lay.wrenches]
    generalized[robot.actuated_v] -= y[lay.torques]
    assert np.max(np.abs(generalized)) < EOM_TOLERANCE


@pytest.mark.parametrize("eps,tolerance", [(1e-6, QP_TOLERANCE), (1e-8, 1e-2 * QP_TOLERANCE)])
def test_same_answer_when_qps_are_solved(recorded, eps, tolerance):
    """With the CoM reference COM_OFFSET_M ahead (the CoM and posture levels need OSQP at every
    compared tick once equality deferral, which would spare them, is off), both hierarchies
    solve every tick and give the same torques [N m] and wrenches to `tolerance`; the
    difference shrinks with OSQP's eps (100x tighter at eps 1e-8), so it is the solver's
    accuracy and not a different problem. The EoM rows hold to EOM_TOLERANCE."""
    text = ("{controller: !Hierarchical {solver: {eps_abs: %g, eps_rel: %g, "
            "defer_equalities: false}}}" % (eps, eps))
    c0, c1 = _controller(SUBSTITUTED, text), _controller(UNSUBSTITUTED, text)
    solutions = []
    solve = c1.solver.solve
    c1.solver.solve = lambda levels: solutions.append(solve(levels)) or solutions[-1]
    qp_ticks = 0
    for x, refs in recorded[::10]:
        refs = refs.copy()
        refs[c0.reference_layout.com_position][0] += COM_OFFSET_M
        tau0, tau1, w0, w1, statuses, solution = _compare((c0, c1, solutions), x, refs)
        qp_ticks += 1 in statuses
        assert c0._failures == 0 and c1._failures == 0
        assert np.max(np.abs(tau0 - tau1)) < tolerance
        assert np.max(np.abs(w0 - w1)) < tolerance
        _check_eom(c1, solution.y)
    assert qp_ticks == len(recorded[::10]), "the offset reference should need a QP every tick"


def test_level_rows_match_seed_table():
    """The five levels have the paper's row counts (exact, diagrams/tables/paper.yaml), nv =
    25 + 6 EoM rows, in double support (c = 2); on one foot (c = 1) contact, swing foot and
    regulariser follow c, while the CoP and friction rows stay 2 x 4 (written for both feet, a
    swing foot's zero wrench meets them; the same count as the paper's single-support table)."""
    c1 = _controller(UNSUBSTITUTED)
    table = paper_tables()["hierarchies"][UNSUBSTITUTED]
    for support, in_contact in (("double_support", (True, True)), ("one_foot", (True, False))):
        expected = [tuple(level) for level in table[support]]
        assert [(e, i) for _, e, i in c1.level_row_counts(in_contact)] == expected


def test_short_run_stands():
    """A 1 s run of the unsubstituted stack does not fall and no tick fails (exact)."""
    summary = run_scenario(load_scenario(EXPERIMENTS_FILE, UNSUBSTITUTED,
                                         "{duration_s: 1.0}")).summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["failed_ticks"] == 0


def test_equality_deferral_gives_the_qp_answer_with_fewer_qps(recorded):
    """The same offset-reference ticks on the unsubstituted stack (which needs QPs there) with
    equality deferral on and off: the same torques [N m] and wrenches to QP_TOLERANCE (both are
    the lexicographic optimum; the difference is OSQP's accuracy), and with deferral fewer
    levels are solved as QPs (status 1) over the compared ticks."""
    off = _controller(UNSUBSTITUTED,
                      "{controller: !Hierarchical {solver: {defer_equalities: false}}}")
    on = _controller(UNSUBSTITUTED,
                     "{controller: !Hierarchical {solver: {defer_equalities: true}}}")
    qps = {"on": 0, "off": 0}
    for x, refs in recorded[::10]:
        refs = refs.copy()
        refs[on.reference_layout.com_position][0] += COM_OFFSET_M
        results = {}
        for key, controller in (("on", on), ("off", off)):
            tau, d = (a.copy() for a in controller.compute(x, refs))
            lay = controller.diagnostics_layout
            qps[key] += sum(d[lay.level(k, "status")] == 1 for k in range(lay.num_levels))
            results[key] = tau, d[lay.wrenches]
            assert controller._failures == 0
        assert np.max(np.abs(results["on"][0] - results["off"][0])) < QP_TOLERANCE
        assert np.max(np.abs(results["on"][1] - results["off"][1])) < QP_TOLERANCE
    print(f"\nlevels solved as QPs over {len(recorded[::10])} ticks: deferral on {qps['on']}, "
          f"off {qps['off']}")
    assert qps["on"] < qps["off"]
