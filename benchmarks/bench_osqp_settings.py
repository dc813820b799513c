"""OSQP's settings on the cascade's own QPs (a benchmark, not a test).

Records every level QP the controller solves in a simulated run (its Hessian, gradient,
constraint matrix and bounds as `LevelProgram` holds them, and the warm start it was given),
then re-solves each with OSQP under several settings, alternated QP by QP, and compares with
Clarabel at 1e-11: iterations, time per Solve (median, p99, max), the largest constraint
violation and the optimality gap (OSQP's cost minus Clarabel's). `current` is what the cascade
uses (OSQP's own schedule at the tolerances of `control.controller.default_solver_options`);
the others name what they change from it.

    python benchmarks/bench_osqp_settings.py [--duration 3] [--max-qps 400]
        [--runs momentum_balance_pushes,single_support,push_recovery_seed]
"""

import argparse
import pathlib
import time

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolverOptions

from bench_controller import PUSHES, stats  # bench_controller's pushes and distribution line
from drake_hid.control.controller import default_solver_options
from drake_hid.hqp import program
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1]
RUNS = {
    "single_support": ("experiments.yaml", "single_support", "{}"),
    "push_recovery_seed": ("experiments.yaml", "push_recovery", "{loop: seed}"),
    "squat_high": ("experiments.yaml", "squat_high", "{}"),
    "momentum_balance_pushes": ("scenarios.yaml", "momentum_balance",
                                f"{{pushes: {PUSHES}}}"),
}
# The controller's OSQP settings, and variants of OSQP's schedule (Ruiz scaling passes, rho's
# adaptation interval) and tolerances.
SOLVER = default_solver_options()
CURRENT = {"eps_abs": SOLVER.eps_abs, "eps_rel": SOLVER.eps_rel, "max_iter": SOLVER.max_iter,
           "polishing": int(SOLVER.polishing), "verbose": 0}
TIGHTER = {"eps_abs": 5e-7, "eps_rel": 5e-7}
VARIANTS = {
    "current": CURRENT,
    "eps 5e-7": {**CURRENT, **TIGHTER},
    "scaling 0": {**CURRENT, "scaling": 0},
    "adaptive_rho_interval 25": {**CURRENT, "adaptive_rho_interval": 25},
    "scaling 0, interval 25": {**CURRENT, "scaling": 0, "adaptive_rho_interval": 25},
    "scaling 0, interval 25, eps 5e-7": {**CURRENT, **TIGHTER, "scaling": 0,
                                         "adaptive_rho_interval": 25},
    "scaling 1, interval 25, eps 5e-7": {**CURRENT, **TIGHTER, "scaling": 1,
                                         "adaptive_rho_interval": 25},
}


def record_qps(run, duration):
    """The level QPs of one run, in the order solved."""
    file, name, text = RUNS[run]
    qps = []
    solve = program.LevelProgram.solve

    def recording(self, solver, options, guess, fallback=None):
        qps.append((self._hessian.copy(), self._gradient.copy(), self._matrix.copy(),
                    self._lower.copy(), self._upper.copy(),
                    None if guess is None else np.array(guess, float)))
        return solve(self, solver, options, guess, fallback)

    program.LevelProgram.solve = recording
    try:
        run_scenario(load_scenario(ROOT / "diagrams" / file, name, text), duration_s=duration)
    finally:
        program.LevelProgram.solve = solve
    return qps


def as_program(qp):
    hessian, gradient, matrix, lower, upper, _ = qp
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(hessian.shape[0], "x")
    prog.AddQuadraticCost(hessian, gradient, 0.0, x, is_convex=True)
    if matrix.shape[0]:
        prog.AddLinearConstraint(matrix, lower, upper, x)
    return prog


def options_of(settings):
    options = SolverOptions()
    for name, value in settings.items():
        options.SetOption(OsqpSolver.id(), name, value)
    return options


def compare(qps):
    programs = [as_program(qp) for qp in qps]
    reference_options = SolverOptions()
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"):
        reference_options.SetOption(ClarabelSolver.id(), name, 1e-11)
    clarabel = ClarabelSolver()
    references = []
    for prog in programs:
        result = clarabel.Solve(prog, None, reference_options)
        references.append(result.get_x_val() if result.is_success() else None)
    osqp = OsqpSolver()
    options = {name: options_of(settings) for name, settings in VARIANTS.items()}
    figures = {name: {"iterations": [], "time": [], "violation": [], "gap": [], "undecided": 0}
               for name in VARIANTS}
    for qp, prog, reference in zip(qps, programs, references):
        hessian, gradient, matrix, _, upper, guess = qp
        for name in VARIANTS:  # alternated QP by QP
            start = time.perf_counter()
            result = osqp.Solve(prog, guess, options[name])
            elapsed = time.perf_counter() - start
            figure = figures[name]
            figure["time"].append(elapsed)
            details = result.get_solver_details()
            figure["iterations"].append(details.iter)
            if not result.is_success() or details.status_val == 2:
                figure["undecided"] += 1
                continue
            if reference is None:
                continue
            x = result.get_x_val()
            figure["violation"].append(max(0.0, float(np.max(matrix @ x - upper)))
                                       if matrix.shape[0] else 0.0)

            def cost(y):
                return 0.5 * y @ hessian @ y + gradient @ y
            figure["gap"].append(cost(x) - cost(reference))
    return figures, sum(reference is None for reference in references)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="momentum_balance_pushes,single_support,"
                                           "push_recovery_seed")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--max-qps", type=int, default=400)
    args = parser.parse_args()
    print(f"current: {CURRENT}")
    for run in args.runs.split(","):
        qps = record_qps(run, args.duration)
        if not qps:
            print(f"\n{run}: no QP in {args.duration:g} s (a longer --duration)")
            continue
        step = max(1, len(qps) // args.max_qps)
        figures, unreferenced = compare(qps[::step])
        print(f"\n{run}: {len(qps)} QPs in {args.duration:g} s, every {step}. "
              f"({unreferenced} that Clarabel did not solve are left out of violation and gap)")
        for name, figure in figures.items():
            iterations = np.array(figure["iterations"], float)
            print(f"  {name:<34} iterations median {np.median(iterations):5.0f} "
                  f"p90 {np.percentile(iterations, 90):5.0f}; undecided {figure['undecided']}; "
                  f"violation max {max(figure['violation']):.1e}; gap "
                  f"[{min(figure['gap']):.1e}, {max(figure['gap']):.1e}]")
            stats("time per Solve", 1e3 * np.array(figure["time"]))


if __name__ == "__main__":
    main()
