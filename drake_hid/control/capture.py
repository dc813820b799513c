"""A capture planner: model-predictive CoM references for the momentum task.

The hierarchy decides tick by tick; after a strong push that is not enough. The push-capture
study (docs/studies/push_capture) found that the torso-front 9.5 Ns push, which the greedy
controller falls from, can be captured by a crouch and catch: the knees give, the hips extend to
their limit and a normal-force peak at the heel returns the angular momentum. This system plans
such motions online and passes them to the controller as its CoM references.

Every `period_s` it replans a motion of the planar (sagittal) 3-link model of `drake_hid.robot.planar`
(both legs merged, feet flat; every parameter from the URDF) over `knots` intervals of
`knot_interval_s`, from the measured state, by sequential quadratic programming: one QP per
replan (Clarabel through MathematicalProgram), linearised about the previous plan shifted in
time (real-time iteration). The plan keeps, at every knot, the limits the controller's first
level keeps: the CoP inside the `CenterOfPressure` task's shrunk heel-toe interval less
`cop_margin_m`, the `Friction` task's cone, a unilateral normal force, the torque limits, the
`JointAccelerationLimits` task's barrier, and the URDF's joint ranges (padded as the barrier
pads them) and speeds. Its cost draws the posture back to the initial stance and the motion to
rest at the horizon. The CoP, friction and normal-force rows are softened by one slack per knot
(weight 1e4), so that every QP has a solution; `diagnostics` reports the largest.

The output is the `references` input with the CoM position, velocity and acceleration in x and z
replaced by the plan's (y is left as it is): the planar CoM plus the offset between the plant's
CoM and the planar model's at the replan.

The QP (MathematicalProgram, buffers) lives in the system, not in its Context: a diagram with
this system must not be cloned or simulated twice at once.
"""

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_hid.control.controller import Hierarchical
from drake_hid.errors import ScenarioError, SignalError
from drake_hid.robot import model as hid_model
from drake_hid.robot import planar
from drake_hid.tasks import (CenterOfPressure, Friction, JointAccelerationLimits,
                             TorqueLimits)
from drake_hid.tasks.center_of_pressure import support_rectangle
from drake_hid.tasks.friction import pyramid_coefficient
from drake_hid.validation import check_number


@dataclass
class CapturePlannerConfig:
    """Scenario entry `capture_planner` (off unless `enabled`).

    Attributes:
        enabled: Insert the planner between `references` and the controller.
        period_s: Replanning period [s]; the plan is followed between replans.
        knots: Intervals of the plan.
        knot_interval_s: Length of each interval [s]; the horizon is knots x this.
        cop_margin_m: Margin kept inside the CoP interval at heel and toe [m].
        posture_weight: Weight of |q - q_stance|^2 integrated over the plan [1/(rad^2 s)].
        velocity_weight: Weight of |v|^2 integrated over the plan.
        acceleration_weight: Weight of |a|^2 integrated over the plan.
        terminal_posture_weight: Weight of |q - q_stance|^2 at the horizon.
        terminal_velocity_weight: Weight of |v|^2 at the horizon (rest at the end).
    """

    enabled: bool = False
    period_s: float = 0.02
    knots: int = 30
    knot_interval_s: float = 0.04
    cop_margin_m: float = 0.006
    posture_weight: float = 1.0
    velocity_weight: float = 0.1
    acceleration_weight: float = 1e-4
    terminal_posture_weight: float = 1.0
    terminal_velocity_weight: float = 1000.0


MAX_KNOTS = 200
POSITIVE_FIELDS = ("period_s", "knot_interval_s")
NONNEGATIVE_FIELDS = ("cop_margin_m", "posture_weight", "velocity_weight", "acceleration_weight",
                      "terminal_posture_weight", "terminal_velocity_weight")


def validate_capture_planner(scenario) -> None:
    """Raises ScenarioError naming the key if `scenario.capture_planner` cannot run."""
    config = scenario.capture_planner
    if not config.enabled:
        return
    for name in POSITIVE_FIELDS + NONNEGATIVE_FIELDS:
        check_number(f"capture_planner.{name}", getattr(config, name), 0.0,
                     strict=name in POSITIVE_FIELDS)
    if (not isinstance(config.knots, int) or isinstance(config.knots, bool)
            or not 2 <= config.knots <= MAX_KNOTS):
        raise ScenarioError(f"capture_planner.knots must be an integer from 2 to {MAX_KNOTS} "
                            f"(the QP's rows grow with its square), got {config.knots!r}")
    if config.period_s > config.knots * config.knot_interval_s:
        raise ScenarioError(
            f"capture_planner.period_s {config.period_s} is longer than the plan's horizon "
            f"(knots x knot_interval_s = {config.knots * config.knot_interval_s:g} s)")
    if not isinstance(scenario.controller, Hierarchical):
        raise ScenarioError(f"capture_planner needs controller: !Hierarchical {{...}}, got "
                            f"!{type(scenario.controller).__name__}")
    tick = scenario.controller.period_s
    if config.period_s < tick:
        raise ScenarioError(
            f"capture_planner.period_s {config.period_s} is shorter than the controller's "
            f"period {tick} s (controller.period_s)")
    robot = scenario.robot
    if robot.variant != "lower_body" or not robot.weld_torso or robot.description:
        raise ScenarioError(
            "capture_planner needs robot {variant: lower_body, weld_torso: true} (its planar "
            f"model is of that robot), got variant {robot.variant!r}, weld_torso "
            f"{robot.weld_torso}, description {robot.description!r}")
    if scenario.ground.slope_rad != 0.0:
        raise ScenarioError("capture_planner plans on flat ground; ground.slope_rad is "
                            f"{scenario.ground.slope_rad}")
    # The plan replaces the CoM's x, z references and keeps both feet flat where they stand.
    references = scenario.references
    for k, frame in enumerate(references.keyframes):
        key = f"references.keyframes[{k}]"
        if frame.com_offset_m[0] != 0 or frame.com_offset_m[2] != 0:
            raise ScenarioError(
                f"{key}.com_offset_m {list(frame.com_offset_m)} moves the CoM in x or z, which "
                "capture_planner replaces by its plan: keep x and z at 0 or disable the planner")
        if not all(frame.contact):
            raise ScenarioError(f"{key}.contact {list(frame.contact)}: capture_planner plans "
                                "in double support only")
        for name in ("left_foot_offset_m", "right_foot_offset_m"):
            if any(getattr(frame, name)):
                raise ScenarioError(f"{key}.{name} {list(getattr(frame, name))}: "
                                    "capture_planner keeps the feet where they stand")
    amplitude = references.com_sine.amplitude_m
    if references.com_sine.frequency_hz > 0 and (amplitude[0] != 0 or amplitude[2] != 0):
        raise ScenarioError(
            f"references.com_sine.amplitude_m {list(amplitude)} moves the CoM in x or z, which "
            "capture_planner replaces by its plan: keep x and z at 0 or disable the planner")
    PlanLimits.from_hierarchy(scenario.controller, config.cop_margin_m)


@dataclass
class PlanLimits:
    """The first level's limits the plan keeps (from the scenario's tasks, else defaults)."""

    x_heel: float            # CoP interval in x, sole frame [m], margin included
    x_toe: float
    mu: float                # friction coefficient of the pyramid's sides
    gain: float              # acceleration barrier gain [rad/s^2]
    padding: float           # barrier padding [rad]
    torque_fraction: float   # share of the effort limits the controller may use

    @classmethod
    def from_hierarchy(cls, hierarchy, margin):
        """The first instance of each task in the hierarchy; a task's defaults where it has
        none. Raises ScenarioError if the margin leaves no CoP interval."""

        kinds = (CenterOfPressure, Friction, JointAccelerationLimits, TorqueLimits)
        found = {}
        for level in hierarchy.levels:
            for task in level.tasks:
                for kind in kinds:
                    if isinstance(task, kind):
                        found.setdefault(kind, task)
        cop, friction, barrier, torque = (found.get(kind) or kind() for kind in kinds)
        # the task's own shrunk rectangle; its x interval is the same for either foot
        x_min, x_max = support_rectangle(cop, True)[:2]
        if not 0 <= 2 * margin < x_max - x_min:
            raise ScenarioError(
                f"capture_planner.cop_margin_m {margin} leaves no CoP interval (the "
                f"CenterOfPressure task's shrunk interval is {x_max - x_min:.4f} m long; the "
                f"margin must be >= 0 and below half of that)")
        return cls(float(x_min + margin), float(x_max - margin), pyramid_coefficient(friction),
                   barrier.gain, barrier.padding_rad, torque.fraction)


# Clarabel's settings for the planner's QP. Iterative refinement of each KKT solve is off: at
# its default (refinement to a relative residual of 1e-13, up to 10 steps per solve) it takes
# about half of every interior-point iteration, and without it the plans' CoM references stay
# within 5e-5 m of a tight solve's (tolerances 1e-11), as with it (docs/performance.md,
# "Capture planner replan"); the termination tolerances stay Clarabel's 1e-8.
CLARABEL_OPTIONS = {"iterative_refinement_enable": False}


class PlanarSqp:
    """The planner's QP, built once; `solve` relinearises it about a guess and solves it.

    Decision variables: z = (q, v, a) at each of the n = knots + 1 knots (AFE, KFE, HFE of the
    planar model) and one slack per knot; a is linear in time between knots and q, v are its
    exact integrals (linear equalities, built once).
    """

    ROWS = 17     # per knot: 6 torque, normal force, 2 friction, 2 CoP, 6 barrier

    def __init__(self, model, q_stance, config, limits):
        P = model.params
        self.model, self.P, self.limits = model, P, limits
        self.N, self.h = config.knots, config.knot_interval_s
        N, h = self.N, self.h
        n = self.n = N + 1
        self.q_stance = np.asarray(q_stance, float)
        self.q_lo, self.q_hi = P.q_lower + limits.padding, P.q_upper - limits.padding
        self.tau_max = P.tau_max * limits.torque_fraction
        self.weight = P.mass * P.gravity
        prog = MathematicalProgram()
        self.z = prog.NewContinuousVariables(9 * n, "z")
        self.s = prog.NewContinuousVariables(n, "s")
        rows = np.zeros((6 * N, 9 * n))
        for k in range(N):
            for j in range(3):
                r = 6 * k + 2 * j
                # q+ = q + h v + h^2 (2 a + a+) / 6;  v+ = v + h (a + a+) / 2
                rows[r, [9 * (k + 1) + j, 9 * k + j, 9 * k + 3 + j]] = (1, -1, -h)
                rows[r, [9 * k + 6 + j, 9 * (k + 1) + 6 + j]] = (-h * h / 3, -h * h / 6)
                rows[r + 1, [9 * (k + 1) + 3 + j, 9 * k + 3 + j]] = (1, -1)
                rows[r + 1, [9 * k + 6 + j, 9 * (k + 1) + 6 + j]] = (-h / 2, -h / 2)
        prog.AddLinearEqualityConstraint(rows, np.zeros(6 * N), self.z)
        self.box_lo = np.tile(np.r_[self.q_lo, -P.v_max, np.full(3, -500.0)], n)
        self.box_hi = np.tile(np.r_[self.q_hi, P.v_max, np.full(3, 500.0)], n)
        self.box = prog.AddBoundingBoxConstraint(self.box_lo, self.box_hi, self.z)
        prog.AddBoundingBoxConstraint(0.0, np.inf, self.s)
        # One constraint per knot k on (z_k, s_k): lb_k <= [G_k, slack column] (z_k, s_k), the
        # knot's rows linearised (ROWS x 10 blocks; the slack softens rows 6-10). Per-knot
        # blocks rather than one (ROWS n) x (10 n) matrix: updating a block costs microseconds,
        # the whole dense matrix's conversion to sparse about half a millisecond.
        ROWS = self.ROWS
        self.A = np.zeros((n, ROWS, 10))
        self.A[:, 6:11, 9] = 1.0
        self.lb = np.zeros((n, ROWS))
        self.ub = np.full(ROWS, np.inf)
        self.rows = [prog.AddLinearConstraint(self.A[k], np.full(ROWS, -np.inf), self.ub,
                                              np.r_[self.z[9 * k:9 * k + 9], self.s[k:k + 1]])
                     for k in range(n)]
        diagonal = np.zeros((n, 9))
        diagonal[:N, :3] = h * config.posture_weight
        diagonal[:N, 3:6] = h * config.velocity_weight
        diagonal[:N, 6:] = h * config.acceleration_weight
        diagonal[N, :3] += config.terminal_posture_weight
        diagonal[N, 3:6] += config.terminal_velocity_weight
        self.proximal = 1e-4          # keeps the QP strictly convex and the steps short
        H = np.diag(diagonal.ravel() + self.proximal)
        self.target = np.tile(np.r_[self.q_stance, np.zeros(6)], n)
        self.weights = diagonal.ravel()
        prog.AddQuadraticCost(H, np.zeros(9 * n), self.z, is_convex=True)
        # the linear term changes with each replan's guess; H does not
        self.linear_cost = prog.AddLinearCost(np.zeros(9 * n), 0.0, self.z)
        slack_weight = 1e4
        prog.AddQuadraticCost(slack_weight * np.eye(n), slack_weight * np.ones(n), self.s,
                              is_convex=True)
        self.prog = prog
        # where z and s sit in the solution vector (GetSolution of 310 Variables costs ~0.15 ms)
        self._z_index = np.asarray(prog.FindDecisionVariableIndices(self.z))
        self._s_index = np.asarray(prog.FindDecisionVariableIndices(self.s))
        self.solver = ClarabelSolver()
        self.options = SolverOptions()
        for name, value in CLARABEL_OPTIONS.items():
            self.options.SetOption(ClarabelSolver.id(), name, value)
        # the model's inputs (q, v, a, f_push_x) of every knot, by rows (f_push_x = 0)
        self._z_rows = np.zeros((10, n))
        # working space of `solve`: the box's bounds and the solver's initial guess (z, s)
        self._lo, self._hi = self.box_lo.copy(), self.box_hi.copy()
        self._initial_guess = np.zeros(10 * n)

    def _knot_rows(self, knots):
        """Rows r(z) >= 0 (scaled to about 1) and their gradients at every knot of `knots`
        ((K, 9)): R (K, 17) and G (K, 17, 9), all knots at once."""
        L, w, tau_max = self.limits, self.weight, self.tau_max
        count = len(knots)
        z = self._z_rows[:, :count]
        z[:9] = knots.T
        y, jacobian = self.model.outputs_batch(z)
        J = jacobian[:, :9].transpose(2, 0, 1)          # (K, 6, 9)
        q, a = knots[:, :3], knots[:, 6:]
        tau, fx, fz, moment = y[:3].T, y[3], y[4], y[5]
        R = np.empty((count, self.ROWS))
        G = np.zeros((count, self.ROWS, 9))
        R[:, 0:6:2], R[:, 1:6:2] = 1 - tau / tau_max, 1 + tau / tau_max
        G[:, 0:6:2], G[:, 1:6:2] = -J[:, :3] / tau_max[:, None], J[:, :3] / tau_max[:, None]
        R[:, 6], R[:, 7], R[:, 8] = fz / w, (L.mu * fz - fx) / w, (L.mu * fz + fx) / w
        G[:, 6] = J[:, 4] / w
        G[:, 7] = (L.mu * J[:, 4] - J[:, 3]) / w
        G[:, 8] = (L.mu * J[:, 4] + J[:, 3]) / w
        scale = 10.0 / w      # CoP rows: moments about the CoP bounds [N m] / (0.1 m x weight)
        R[:, 9] = (-moment - L.x_heel * fz) * scale       # CoP = -moment / fz >= x_heel
        R[:, 10] = (L.x_toe * fz + moment) * scale        # CoP <= x_toe
        G[:, 9] = (-J[:, 5] - L.x_heel * J[:, 4]) * scale
        G[:, 10] = (L.x_toe * J[:, 4] + J[:, 5]) * scale
        t_lo, t_hi = np.tanh(q - self.q_lo), np.tanh(q - self.q_hi)
        R[:, 11::2] = a / L.gain + t_lo                   # a >= -gain tanh(q - q_lo')
        R[:, 12::2] = -t_hi - a / L.gain                  # a <= -gain tanh(q - q_hi')
        for j in range(3):
            G[:, 11 + 2 * j, 6 + j], G[:, 11 + 2 * j, j] = 1 / L.gain, 1 - t_lo[:, j] ** 2
            G[:, 12 + 2 * j, 6 + j], G[:, 12 + 2 * j, j] = -1 / L.gain, -(1 - t_hi[:, j] ** 2)
        return R, G

    def solve(self, q0, v0, guess):
        """One SQP step from the measured (q0, v0) about `guess` ((n, 9) knots).

        If the QP is infeasible it is solved again with the position bounds after the first
        knot widened from the padded range to the URDF's limits (`relaxed` says so). Returns
        (plan (n, 9), largest slack), or (None, nan) if that failed too (`last_status` says
        how)."""
        n = self.n
        guess = guess.copy()
        guess[0, :6] = np.r_[q0, v0]
        R, G = self._knot_rows(guess)
        A, lb = self.A, self.lb
        A[:, :, :9] = G
        for k in range(n):
            np.subtract(G[k] @ guess[k], R[k], out=lb[k])
            self.rows[k].evaluator().UpdateCoefficients(A[k], lb[k], self.ub)
        flat = guess.ravel()
        b = -self.weights * self.target - self.proximal * flat
        self.linear_cost.evaluator().UpdateCoefficients(b, 0.0)
        self.relaxed = False
        initial_guess = self._initial_guess
        initial_guess[:9 * n] = flat
        lo, hi = self._lo, self._hi
        for relax in (False, True):
            np.copyto(lo, self.box_lo)
            np.copyto(hi, self.box_hi)
            if relax:
                # A joint moving fast towards its limit may not be stoppable within the padded
                # range (decelerating within the barrier and the CoP rows): then the plan may
                # use the padding, up to the URDF's limits, or to where the joint is if it is
                # past one already.
                lo[9:].reshape(-1, 9)[:, :3] = np.minimum(self.P.q_lower, q0)
                hi[9:].reshape(-1, 9)[:, :3] = np.maximum(self.P.q_upper, q0)
            lo[:6] = hi[:6] = np.r_[q0, v0]
            self.box.evaluator().set_bounds(lo, hi)
            result = self.solver.Solve(self.prog, initial_guess, self.options)
            self.last_status = result.get_solution_result()
            if result.is_success():
                self.relaxed = relax
                x = result.get_x_val()
                return x[self._z_index].reshape(n, 9), float(x[self._s_index].max())
        return None, math.nan

    def shifted(self, plan, dt):
        """The plan's knots dt later (the last knot held): the next replan's guess."""
        t = np.arange(self.n) * self.h
        ts = np.minimum(t + dt, t[-1])
        return np.stack([np.interp(ts, t, plan[:, j]) for j in range(9)], axis=1)

    def at(self, plan, tau):
        """(q, v, a) of the plan tau after its start (a linear between knots); past the
        horizon, the last knot's q at rest."""
        q, v, a = self.at_values(plan.ravel(), 0, tau)
        return np.array(q), np.array(v), np.array(a)

    def at_values(self, values, start, tau):
        """`at` on Python floats, for the plan's (n, 9) knots flattened in `values` from index
        `start`: lists (q, v, a). The same arithmetic in the same order (bitwise `at`'s); the
        references output calls it every tick, where numpy's 3-vector operations cost more
        than the arithmetic."""
        h, tau = self.h, float(tau)
        if tau >= self.N * h:
            last = start + 9 * self.N
            return values[last:last + 3].tolist(), [0.0] * 3, [0.0] * 3
        k = min(max(int(tau / h), 0), self.n - 2)
        t = min(max(tau - k * h, 0.0), h)
        knots = values[start + 9 * k:start + 9 * k + 18].tolist()
        q0, v0, a0, a1 = knots[0:3], knots[3:6], knots[6:9], knots[15:18]
        c0, c1 = t * t / 2 - t ** 3 / (6 * h), t ** 3 / (6 * h)
        d0, d1 = t - t * t / (2 * h), t * t / (2 * h)
        q = [q0[j] + t * v0[j] + c0 * a0[j] + c1 * a1[j] for j in range(3)]
        v = [v0[j] + d0 * a0[j] + d1 * a1[j] for j in range(3)]
        a = [a0[j] + (a1[j] - a0[j]) * t / h for j in range(3)]
        return q, v, a


class CapturePlanner(LeafSystem):
    """Replans the CoM references every `period_s` (see the module's docstring).

    Input ports: `references` (the scenario's, ReferenceLayout), `state` (the plant's positions
    and velocities, or the estimate). Output ports: `references` (the input with the CoM x, z
    entries from the plan), `diagnostics` [last replan's solve time s, its largest slack,
    failed replans so far, plans made so far, of those made with the bounds widened].

    Discrete state: [plans made, failed replans, plans made with the bounds widened, last
    solve time, last slack, plan start time, CoM offset x, z, then the plan's knots
    (knots + 1) x (q, v, a)]. A failed replan keeps the previous plan.

    Everything a replan leaves for the next is that discrete state. The plant Context and the
    SQP's arrays kept in the system are working space, overwritten from the inputs and the
    state at every replan before they are read, so no Context sees what another left there.
    """

    # discrete state: counters and the last replan's figures, then the plan
    PLANS, FAILURES, RELAXED, SOLVE_S, SLACK, START, OFFSET = 0, 1, 2, 3, 4, 5, slice(6, 8)
    HEADER = 8

    def __init__(self, plant, config, hierarchy, layout, initial_state):
        super().__init__()
        self.config, self.layout, self.plant = config, layout, plant
        self.context = plant.CreateDefaultContext()
        self.model = planar.default_model()
        self.joints = [[plant.GetJointByName(f"{side}_{j}") for j in planar.JOINTS]
                       for side in hid_model.SIDES]
        plant.SetPositionsAndVelocities(self.context, initial_state)
        q_stance, _ = self._planar_state()
        limits = PlanLimits.from_hierarchy(hierarchy, config.cop_margin_m)
        self.sqp = PlanarSqp(self.model, q_stance, config, limits)
        n = self.sqp.n
        initial = np.zeros(self.HEADER + 9 * n)
        initial[self.START] = -1.0                # no plan yet
        initial[self.HEADER:] = np.tile(np.r_[q_stance, np.zeros(6)], n)
        self.state_index = self.DeclareDiscreteState(initial)
        nx = plant.num_positions() + plant.num_velocities()
        self.references_in = self.DeclareVectorInputPort("references", layout.size)
        self.state_in = self.DeclareVectorInputPort("state", nx)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._replan)
        self.DeclareVectorOutputPort(
            "references", layout.size, self._calc_references,
            {self.time_ticket(), self.xd_ticket(), self.references_in.ticket()})
        self.DeclareVectorOutputPort(
            "diagnostics", 5, self._calc_diagnostics, {self.xd_ticket()})

    def _planar_state(self):
        """(q, v) of the planar model: the mean of the two legs' AFE, KFE, HFE."""
        q = np.mean([[j.get_angle(self.context) for j in leg] for leg in self.joints], axis=0)
        v = np.mean([[j.get_angular_rate(self.context) for j in leg] for leg in self.joints],
                    axis=0)
        return q, v

    def _replan(self, context, discrete_state):
        x = self.state_in.Eval(context)
        if not np.all(np.isfinite(x)):
            raise SignalError(f"capture_planner input state is not finite at t = "
                              f"{context.get_time()}: {x}")
        old = context.get_discrete_state(self.state_index).get_value()
        new = old.copy()
        self.plant.SetPositionsAndVelocities(self.context, x)
        q0, v0 = self._planar_state()
        t = context.get_time()
        n = self.sqp.n
        plan = old[self.HEADER:].reshape(n, 9)
        guess = (self.sqp.shifted(plan, t - old[self.START]) if old[self.START] >= 0
                 else plan)
        start = time.perf_counter()
        result, slack = self.sqp.solve(q0, v0, guess)
        new[self.SOLVE_S], new[self.SLACK] = time.perf_counter() - start, slack
        if result is None:
            new[self.FAILURES] += 1
        else:
            com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
            new[self.PLANS] += 1
            new[self.RELAXED] += self.sqp.relaxed
            new[self.START] = t
            new[self.OFFSET] = com[[0, 2]] - self.model.centroidal(q0, v0)[:2]
            new[self.HEADER:] = result.ravel()
        discrete_state.get_mutable_vector(self.state_index).SetFromVector(new)

    def _calc_references(self, context, output: BasicVector):
        out = output.get_mutable_value()
        out[:] = self.references_in.Eval(context)
        xd = context.get_discrete_state(self.state_index).get_value()
        start = xd[self.START]
        if start >= 0:
            lay, kin = self.layout, self.model.centroidal_values
            q, v, a = self.sqp.at_values(xd, self.HEADER, context.get_time() - start)
            c = kin(q + v)
            eps = 1e-4        # CoM acceleration by a forward difference along the plan
            ahead = kin([q[j] + eps * v[j] for j in range(3)]
                        + [v[j] + eps * a[j] for j in range(3)])
            offset = xd[self.OFFSET].tolist()
            for j, axis in enumerate((0, 2)):
                out[lay.com_position.start + axis] = c[j] + offset[j]
                out[lay.com_velocity.start + axis] = c[2 + j]
                out[lay.com_acceleration.start + axis] = (ahead[2 + j] - c[2 + j]) / eps

    def _calc_diagnostics(self, context, output: BasicVector):
        xd = context.get_discrete_state(self.state_index).get_value()
        output.SetFromVector(xd[[self.SOLVE_S, self.SLACK, self.FAILURES, self.PLANS,
                                 self.RELAXED]])
