"""Inverse dynamics by orthogonal decomposition with a contact-force distribution QP over torques.

The seed's first controller (Mistry 2010, Righetti 2013). With the stance feet's stacked
Jacobian transpose decomposed as ``Jc^T = [Qc Qu] [R; 0]`` (QR, complete), the equations of motion
``M qdd + h = S^T tau + Jc^T lambda`` split into

* the constraint-free rows ``Qu^T (M qdd + h) = Qu^T S^T tau`` (nv - 6 c rows), in which no contact
  force appears, and
* the contact forces as a function of the torques,
  ``lambda(tau) = R^-1 Qc^T (M qdd + h - S^T tau)``.

Each tick the controller

1. computes desired accelerations ``qdd_d`` from the same motion tasks as the hierarchy (CoM or
   momentum PD, posture PD) by weighted least squares subject to ``Jc qdd + Jdot v = 0``, in
   closed form through the same QR: ``Jc = R^T Qc^T``, so ``qdd = -Qc R^-T Jdot_v + Qu z`` and
   ``z`` is the least-squares solution of the stacked task rows;
2. solves one QP over tau only (nu variables whatever the number of contacts), built once and
   updated in place::
       min_tau  1/2 tau^T W_tau tau + 1/2 lambda(tau)^T W_lambda lambda(tau)     (optimal)
       s.t.     Qu^T S^T tau = Qu^T (M qdd_d + h)
                -tau_max <= tau <= tau_max
                C lambda(tau) <= d   i.e.  -C R^-1 Qc^T S^T tau <= d - C R^-1 Qc^T (M qdd_d + h)

   where ``C lambda <= d`` are each stance foot's friction pyramid, CoP rectangle and minimum
   normal force (in the sole frame). The minimum-torque distribution keeps the torque term only
   and drops the contact-force rows (the seed's struck-out variant);
3. projects the QP's torques onto the equality rows exactly (the QP solver meets them only to its
   tolerance), so the torques and the implied contact forces satisfy the full equations of motion
   to rounding.

As in the hierarchical controller, what a tick leaves for the next (the held torques, which also
start the QP, and the failed ticks) lives in the Context; the program kept in the system has its
coefficients written before every solve, and `last` reports the tick last computed.
"""

import time
from dataclasses import dataclass, field
from typing import List, Union

import numpy as np
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions

from drake_hid import tasks as T
from drake_hid.control.controller import (
    LEVEL_STATUS_CODES, BalanceControllerSystem, DiagnosticsLayout, NominalPose,
    center_of_pressure)
from drake_hid.control.hierarchy import check_task_config, make_task
from drake_hid.errors import ScenarioError, SignalError
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.tasks import References, TaskInputs, VariableLayout, support_rectangle
from drake_hid.tasks.base import ReferenceLayout
from drake_hid.validation import check_integer, check_number

DISTRIBUTIONS = ("optimal", "min_torque")
MotionTaskConfig = Union[T.CenterOfMass, T.Momentum, T.Posture]
# Rows of the contact-force constraints per stance foot: friction 4, CoP 4, minimum normal 1.
CONTACT_ROWS_PER_FOOT = 9


@dataclass
class Orthogonal:
    """The orthogonal-decomposition controller's settings, a scenario's
    `controller: !Orthogonal {...}`.

    Attributes:
        period_s: Control period [s] (1 kHz on the robot).
        distribution: `optimal` (torque and contact-force costs, friction, CoP and minimum normal
            force constraints) or `min_torque` (torque cost only, no contact-force constraints).
        tasks: Motion tasks that define the desired accelerations, each a tagged entry
            (`!CenterOfMass {}`, `!Momentum {}`, `!Posture {}`); their weights weigh the
            least squares.
        torque_weight: W_tau = torque_weight * I [1/(N m)^2].
        wrench_weight: Diagonal of each foot's W_lambda in its sole frame,
            [moment x, y, z, force x, y, z] [1/(N m)^2, 1/N^2].
        friction: Friction pyramid the optimal distribution enforces (mu the controller assumes).
        center_of_pressure: CoP rectangle the optimal distribution enforces.
        min_normal_force_n: Smallest normal force of a stance foot [N] (optimal distribution).
        eps_abs: OSQP absolute tolerance. eps_rel: OSQP relative tolerance.
        max_iter: OSQP iteration cap (an int).
    """

    period_s: float = 1e-3
    distribution: str = "optimal"
    tasks: List[MotionTaskConfig] = field(
        default_factory=lambda: [T.CenterOfMass(), T.Posture(weight=0.1)])
    torque_weight: float = 1e-3
    # Tangential forces cost most: they are what makes a foot slip.
    wrench_weight: List[float] = field(
        default_factory=lambda: [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-5])
    friction: T.Friction = field(default_factory=lambda: T.Friction(coefficient=0.8))
    center_of_pressure: T.CenterOfPressure = field(default_factory=T.CenterOfPressure)
    min_normal_force_n: float = 10.0
    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 4000
    # OSQP's polishing prints a line whenever it finds no active set; off by default.
    polishing: bool = False


def validate_orthogonal_config(config: Orthogonal,
                               key: str = "controller") -> None:
    """Raises ScenarioError naming the key, the value and what is valid for a bad setting."""
    check_number(f"{key}.period_s", config.period_s, 0.0, strict=True)
    if config.distribution not in DISTRIBUTIONS:
        raise ScenarioError(f"{key}.distribution must be one of {list(DISTRIBUTIONS)}, "
                            f"got {config.distribution!r}")
    if not config.tasks:
        raise ScenarioError(f"{key}.tasks is empty: list motion tasks such as !CenterOfMass {{}} "
                            f"and !Posture {{}}")
    for j, task in enumerate(config.tasks):
        if not isinstance(task, (T.CenterOfMass, T.Momentum, T.Posture)):
            raise ScenarioError(f"{key}.tasks[{j}] must be !CenterOfMass, !Momentum or !Posture, "
                                f"got {task!r}")
        check_task_config(task, f"{key}.tasks[{j}]")
    if not any(isinstance(task, T.Posture) for task in config.tasks):
        # Without a task on every DoF the least squares for qdd_d is not unique.
        raise ScenarioError(f"{key}.tasks must include a !Posture entry, got {config.tasks}")
    check_number(f"{key}.torque_weight", config.torque_weight, 0.0, strict=True)
    weights = list(config.wrench_weight)
    if len(weights) != 6:
        raise ScenarioError(f"{key}.wrench_weight must be 6 numbers >= 0 "
                            f"[moment x, y, z, force x, y, z], got {weights}")
    for j, w in enumerate(weights):
        check_number(f"{key}.wrench_weight[{j}]", w, 0.0)
    check_number(f"{key}.friction.coefficient", config.friction.coefficient, 0.0, strict=True)
    cop = config.center_of_pressure
    if len(cop.x_range_m) != 2 or not cop.x_range_m[0] < cop.x_range_m[1]:
        raise ScenarioError(f"{key}.center_of_pressure.x_range_m must be [min, max] with "
                            f"min < max, got {cop.x_range_m}")
    check_number(f"{key}.center_of_pressure.inner_half_width_m", cop.inner_half_width_m, 0.0)
    check_number(f"{key}.center_of_pressure.outer_half_width_m", cop.outer_half_width_m, 0.0)
    check_number(f"{key}.center_of_pressure.shrink", cop.shrink, 0.0, strict=True)
    if cop.shrink > 1:
        raise ScenarioError(f"{key}.center_of_pressure.shrink must be in (0, 1], got {cop.shrink}")
    check_number(f"{key}.min_normal_force_n", config.min_normal_force_n, 0.0)
    check_number(f"{key}.eps_abs", config.eps_abs, 0.0, strict=True)
    check_number(f"{key}.eps_rel", config.eps_rel, 0.0)
    check_integer(f"{key}.max_iter", config.max_iter)


@dataclass
class Decomposition:
    """The QR split of one tick's stance-foot Jacobians.

    Attributes:
        Qc: Columns of Q spanning range(Jc^T), shape (nv, 6 c).
        Qu: Columns spanning its orthogonal complement (the constraint-free rows), (nv, nv - 6 c).
        R: Upper-triangular factor, shape (6 c, 6 c).
        active: Indices of the stance feet.
    """

    Qc: np.ndarray
    Qu: np.ndarray
    R: np.ndarray
    active: list


def decompose(Jc_T: np.ndarray, active) -> Decomposition:
    """QR of the stacked stance-foot Jacobian transpose Jc^T (nv, 6 c) = [Qc Qu] [R; 0]."""
    Q, R = np.linalg.qr(Jc_T, mode="complete")
    k = Jc_T.shape[1]
    return Decomposition(Qc=Q[:, :k], Qu=Q[:, k:], R=R[:k], active=list(active))


class OrthogonalDecompositionController(BalanceControllerSystem):
    """Orthogonal-decomposition inverse dynamics with a QP over torques for the contact forces.

    Input ports:
        estimated_state: [q; v] in the controller plant's layout.
        references: the `ReferenceLayout` vector (CoM, contact schedule, ...).
    Output ports:
        actuation: joint torques in actuator order [N m], held between ticks.
        diagnostics: the `DiagnosticsLayout` vector with one pseudo-level, "distribution QP"
            (max slack = largest contact-force constraint violation of the implied lambda [N],
            max residual = largest EoM residual, solve time, status, OSQP iterations).

    Args:
        plant: The controller's own finalized MultibodyPlant of the robot.
        config: `Orthogonal`.
        nominal: The stance the posture task returns to.
        foot_frames: Sole frame names, left first. foot_is_left: which feet are left feet.
        base_body: The floating base body (None: the plant's one floating body).
    """

    def __init__(self, plant, config: Orthogonal, nominal: NominalPose,
                 foot_frames, foot_is_left=(True, False), base_body=None):
        super().__init__()
        validate_orthogonal_config(config)
        self.config = config
        self.optimal = config.distribution == "optimal"
        self.robot = RobotQuantities(plant, foot_frames, base_body)
        robot = self.robot
        nv, nu = robot.nv, plant.num_actuators()
        self.nv, self.num_actuators = nv, nu
        self.num_feet = len(foot_frames)
        self.layout = VariableLayout(nv, self.num_feet)
        self.references = References(self.num_feet)
        self.inputs = TaskInputs(robot, self.layout, self.references)
        self.inputs.set_nominal(nominal)
        gravity = -plant.gravity_field().gravity_vector()[2]
        # The motion tasks write rows B y + b = 0 on y = [qdd; lambda]; only the qdd columns
        # are non-zero for these tasks.
        self.motion_tasks = [make_task(c, self.layout, robot, foot_is_left, gravity)
                             for c in config.tasks]
        num_rows = sum(task.num_eq for task in self.motion_tasks)
        self._B = np.zeros((num_rows, self.layout.num_variables))
        self._b = np.zeros(num_rows)
        row = 0
        for task in self.motion_tasks:
            rows = slice(row, row + task.num_eq)
            task.bind(self._B[rows], self._b[rows], np.zeros((0, self.layout.num_variables)),
                      np.zeros(0))
            row += task.num_eq

        # S^T: actuator torques into generalized forces.
        self.S_T = np.zeros((nv, nu))
        self.S_T[robot.actuated_v, np.arange(nu)] = 1.0
        self.mu = config.friction.coefficient / (np.sqrt(2.0) if config.friction.inner else 1.0)
        # The overlays and checks read these, as on the hierarchical controller.
        self.check_mu = self.mu
        self.rectangles = [support_rectangle(config.center_of_pressure, left)
                           for left in foot_is_left]
        # Contact-force rows on the sole-frame wrench [n_x, n_y, n_z, f_x, f_y, f_z] <= d.
        self._C_S = []
        for x_min, x_max, y_min, y_max in self.rectangles:
            C = np.zeros((CONTACT_ROWS_PER_FOOT, 6))
            mu = self.mu
            C[0, 3], C[0, 5] = 1.0, -mu
            C[1, 3], C[1, 5] = -1.0, -mu
            C[2, 4], C[2, 5] = 1.0, -mu
            C[3, 4], C[3, 5] = -1.0, -mu
            C[4, 1], C[4, 5] = -1.0, -x_max
            C[5, 1], C[5, 5] = 1.0, x_min
            C[6, 0], C[6, 5] = 1.0, -y_max
            C[7, 0], C[7, 5] = -1.0, y_min
            C[8, 5] = -1.0
            self._C_S.append(C)
        self._d = np.zeros(CONTACT_ROWS_PER_FOOT)
        self._d[8] = -config.min_normal_force_n
        self._wrench_weight = np.asarray(config.wrench_weight, dtype=float)

        self._build_program()

        self.last = {}
        self.diagnostics_layout = DiagnosticsLayout(1, self.num_feet)
        self._diagnostics = np.zeros(self.diagnostics_layout.size)
        self.reference_layout = ReferenceLayout(self.num_feet)
        self._declare_controller_ports(robot.nq + nv, self.reference_layout.size, nu,
                                       self.diagnostics_layout.size, config.period_s)

    def _build_program(self):
        """The QP over tau, of fixed size: nv - 6 equality rows (a single stance foot's count;
        unused rows are 0 = 0), 9 contact rows per foot (optimal only; inactive feet's rows are
        unbounded) and the torque box."""
        nv, nu, config = self.nv, self.num_actuators, self.config
        prog = MathematicalProgram()
        self.tau = prog.NewContinuousVariables(nu, "tau")
        self.cost = prog.AddQuadraticCost(
            config.torque_weight * np.eye(nu), np.zeros(nu), self.tau, is_convex=True)
        self.num_eq_rows = nv - 6
        self.equality = prog.AddLinearEqualityConstraint(
            np.zeros((self.num_eq_rows, nu)), np.zeros(self.num_eq_rows), self.tau)
        self.contact_constraint = None
        if self.optimal:
            rows = CONTACT_ROWS_PER_FOOT * self.num_feet
            self.contact_constraint = prog.AddLinearConstraint(
                np.zeros((rows, nu)), np.full(rows, -np.inf), np.full(rows, np.inf), self.tau)
        limits = self.robot.torque_limits
        prog.AddBoundingBoxConstraint(-limits, limits, self.tau)
        self.prog = prog
        self.solver = OsqpSolver()
        self.options = SolverOptions()
        solver_id = OsqpSolver.id()
        self.options.SetOption(solver_id, "eps_abs", float(config.eps_abs))
        self.options.SetOption(solver_id, "eps_rel", float(config.eps_rel))
        self.options.SetOption(solver_id, "max_iter", int(config.max_iter))
        self.options.SetOption(solver_id, "polishing", int(bool(config.polishing)))
        self.options.SetOption(solver_id, "verbose", 0)
        self._A_eq = np.zeros((self.num_eq_rows, nu))
        self._b_eq = np.zeros(self.num_eq_rows)
        self._A_contact = np.zeros((CONTACT_ROWS_PER_FOOT * self.num_feet, nu))
        self._ub_contact = np.full(CONTACT_ROWS_PER_FOOT * self.num_feet, np.inf)
        self._lb_contact = np.full(CONTACT_ROWS_PER_FOOT * self.num_feet, -np.inf)

    # ----------------------------------------------------------------------------------------
    def stance_jacobian_transpose(self):
        """Returns (Jc^T of the stance feet (nv, 6 c), their indices) at the current state."""
        active = [i for i in range(self.num_feet) if self.inputs.in_contact[i]]
        Jc_T = np.hstack([self.robot.feet[i].J.T for i in active])
        return Jc_T, active

    def desired_accelerations(self, decomposition: Decomposition) -> np.ndarray:
        """qdd_d: least squares of the motion tasks over {qdd : Jc qdd + Jdot v = 0}."""
        d = decomposition
        Jdot_v = np.concatenate([self.robot.feet[i].Jdot_v for i in d.active])
        # Jc = R^T Qc^T: its pseudo-inverse is Qc R^-T, its null space range(Qu).
        qdd_0 = -d.Qc @ np.linalg.solve(d.R.T, Jdot_v)
        B = self._B[:, :self.nv]
        residual = B @ qdd_0 + self._b
        z = np.linalg.lstsq(B @ d.Qu, -residual, rcond=None)[0]
        return qdd_0 + d.Qu @ z

    def compute(self, x: np.ndarray, refs: np.ndarray):
        """One control tick: returns (torques, diagnostics) for state x and references refs.

        Also leaves the tick's intermediate quantities in `self.last` (qdd_d, the unclipped
        torques, the implied wrenches, the decomposition) for tests and plots.

        Raises:
            SignalError: x or refs is not finite or has the wrong size.
        """
        start = time.perf_counter()
        robot, inputs, nv = self.robot, self.inputs, self.nv
        if refs.shape != (self.reference_layout.size,) or not np.all(np.isfinite(refs)):
            raise SignalError(
                f"references must be {self.reference_layout.size} finite numbers, got {refs}")
        robot.update(x)
        self.references.set(refs)
        inputs.update_contacts()
        t_quantities = time.perf_counter()

        for task in self.motion_tasks:
            task.write(inputs)
        Jc_T, active = self.stance_jacobian_transpose()
        dec = decompose(Jc_T, active)
        qdd_d = self.desired_accelerations(dec)
        generalized = robot.M @ qdd_d + robot.h
        # lambda(tau) = L0 - Lt tau.
        QcT = dec.Qc.T
        L0 = np.linalg.solve(dec.R, QcT @ generalized)
        Lt = np.linalg.solve(dec.R, QcT @ self.S_T)
        num_free = dec.Qu.shape[1]
        A_eq, b_eq = self._A_eq, self._b_eq
        A_eq[:] = 0.0
        b_eq[:] = 0.0
        A_eq[:num_free] = dec.Qu.T @ self.S_T
        b_eq[:num_free] = dec.Qu.T @ generalized
        self.equality.evaluator().UpdateCoefficients(A_eq, b_eq)
        rotations = []
        for i in active:
            R_WS = robot.feet[i].R_WS
            rotations.append(R_WS)
        if self.optimal:
            W = np.zeros((6 * len(active), 6 * len(active)))
            C_W = np.zeros((CONTACT_ROWS_PER_FOOT * len(active), 6 * len(active)))
            for k, (i, R_WS) in enumerate(zip(active, rotations)):
                block = slice(6 * k, 6 * k + 6)
                W[block, block][:3, :3] = R_WS @ np.diag(self._wrench_weight[:3]) @ R_WS.T
                W[block, block][3:, 3:] = R_WS @ np.diag(self._wrench_weight[3:]) @ R_WS.T
                rows = slice(CONTACT_ROWS_PER_FOOT * k, CONTACT_ROWS_PER_FOOT * (k + 1))
                C_W[rows, block][:, :3] = self._C_S[i][:, :3] @ R_WS.T
                C_W[rows, block][:, 3:] = self._C_S[i][:, 3:] @ R_WS.T
            H = self.config.torque_weight * np.eye(self.num_actuators) + Lt.T @ W @ Lt
            g = -Lt.T @ (W @ L0)
            self.cost.evaluator().UpdateCoefficients(0.5 * (H + H.T), g, 0.0, is_convex=True)
            A_c, ub_c = self._A_contact, self._ub_contact
            A_c[:] = 0.0
            ub_c[:] = np.inf
            for k, i in enumerate(active):
                rows_k = slice(CONTACT_ROWS_PER_FOOT * k, CONTACT_ROWS_PER_FOOT * (k + 1))
                rows_i = slice(CONTACT_ROWS_PER_FOOT * i, CONTACT_ROWS_PER_FOOT * (i + 1))
                A_c[rows_i] = -C_W[rows_k] @ Lt
                ub_c[rows_i] = self._d - C_W[rows_k] @ L0
            self.contact_constraint.evaluator().UpdateCoefficients(A_c, self._lb_contact, ub_c)
        t_assembly = time.perf_counter()

        result = self.solver.Solve(self.prog, self._torques, self.options)
        details = result.get_solver_details()
        failed = not result.is_success()
        if failed:
            self._failures += 1
            # Fall back on the minimum-norm torques that meet the equality rows (clipped below).
            tau = np.linalg.lstsq(A_eq[:num_free], b_eq[:num_free], rcond=None)[0]
        else:
            tau = result.GetSolution(self.tau)
            # Exact dynamic consistency: the smallest correction onto the equality rows.
            correction = np.linalg.lstsq(
                A_eq[:num_free], b_eq[:num_free] - A_eq[:num_free] @ tau, rcond=None)[0]
            tau = tau + correction
        t_solve = time.perf_counter()
        if np.all(np.isfinite(tau)):
            np.clip(tau, -robot.torque_limits, robot.torque_limits, out=self._torques)
        else:
            self._failures += 1

        lambda_active = L0 - Lt @ tau
        wrenches = np.zeros(6 * self.num_feet)
        for k, i in enumerate(active):
            wrenches[6 * i:6 * i + 6] = lambda_active[6 * k:6 * k + 6]
        residual = generalized - self.S_T @ tau - Jc_T @ lambda_active
        self.last = {"qdd": qdd_d, "tau": tau, "wrenches": wrenches, "decomposition": dec,
                     "Jc_T": Jc_T, "lambda": lambda_active, "failed": failed}
        d, lay = self._diagnostics, self.diagnostics_layout
        d[lay.level(0, "max_residual")] = float(np.max(np.abs(residual)))
        d[lay.level(0, "solve_time")] = t_solve - t_assembly
        d[lay.level(0, "status")] = LEVEL_STATUS_CODES["failed" if failed else "qp"]
        d[lay.level(0, "iterations")] = getattr(details, "iter", 0)
        self._write_contact_diagnostics(wrenches, residual)
        end = time.perf_counter()
        d[lay.timing] = (t_quantities - start, t_assembly - t_quantities, t_solve - t_assembly,
                         end - start)
        return self._torques, d

    def _write_contact_diagnostics(self, wrenches, residual):
        robot, d, lay = self.robot, self._diagnostics, self.diagnostics_layout
        d[lay.wrenches] = wrenches
        d[lay.newton_euler_residual] = float(np.max(np.abs(residual[:6])))
        max_slack = friction_violation = cop_violation = 0.0
        cops = d[lay.cops]
        for i, foot in enumerate(robot.feet):
            R_SW = foot.R_WS.T
            wrench = wrenches[6 * i:6 * i + 6]
            n_S, f_S = R_SW @ wrench[:3], R_SW @ wrench[3:]
            if not self.inputs.in_contact[i]:
                cops[3 * i:3 * i + 3] = foot.p_WS
                continue
            violation = self._C_S[i] @ np.concatenate([n_S, f_S]) - self._d
            max_slack = max(max_slack, float(np.max(violation)))
            friction_violation = max(friction_violation, float(np.max(violation[:4])))
            if f_S[2] <= 1e-9:
                cops[3 * i:3 * i + 3] = foot.p_WS
                continue
            cop_S, violation = center_of_pressure(n_S, f_S, self.rectangles[i])
            cop_violation = max(cop_violation, violation)
            cops[3 * i:3 * i + 3] = foot.p_WS + foot.R_WS @ cop_S
        d[lay.level(0, "max_slack")] = max(max_slack, 0.0)
        self._write_common_diagnostics(friction_violation, cop_violation)

    def level_row_counts(self, in_contact=(True, True)):
        """Returns [(name, equality rows, inequality rows)] of the distribution QP for a contact
        state: nv - 6 c constraint-free rows; 9 c contact rows (optimal only) plus the torque box.
        """
        c = int(sum(bool(flag) for flag in in_contact))
        ineq = 2 * self.num_actuators + (CONTACT_ROWS_PER_FOOT * c if self.optimal else 0)
        return [("distribution QP", self.nv - 6 * c, ineq)]
