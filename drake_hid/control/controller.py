"""The hierarchical inverse dynamics controller as a Drake LeafSystem running at 1 kHz.

Every tick it sets the estimated state into its own MultibodyPlant, computes the robot quantities,
lets each task write its rows, solves the cascade of QPs over ``y = [qdd; lambda]`` and holds the
substituted torques ``tau = S (M qdd + h - Jc^T lambda)`` in discrete state, fed forward to the
actuators. When the plant sees them depends on the plant's `use_sampled_output_ports` (the
scenario's `plant`, Drake's `MultibodyPlantConfig`): with Drake's default the tick at t reads
the state the plant reaches at t + 1 ms and its torques drive the step from there (no delay);
without sampled ports they reach the plant one tick later, as on hardware.

What a tick leaves for the next lives in the Context, in one discrete state group: the held
torques (what the `actuation` port reads), the diagnostics, the failed ticks, the refused
solutions, the CoM error integral and the cascade's warm starts (`WarmStartTable`), so two
Contexts of one Diagram simulate independently. The controller plant's Context, the solver's
programs and the task rows stay in the system as working space: each tick overwrites them from
its inputs before reading.
"""


import math
import time
from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import EventStatus, LeafSystem, SystemScalarConverter

from drake_hid.control.faults import FaultsConfig, SolverFaults
from drake_hid.control.hierarchy import HierarchyAssembly, LevelConfig, check_task_config
from drake_hid.control.kernels import (clip_into, contact_checks, copy_foot_frame,
                                       level_diagnostics, max_abs_affine,
                                       newton_euler_residual, torque_limit_excess,
                                       write_common_diagnostics)
from drake_hid.errors import DrakeHidError, HqpError, ScenarioError, SignalError
from drake_hid.geometry.kernels import all_finite
from drake_hid.hqp import CascadeOptions, CascadeSolver
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.tasks import CenterOfPressure, Friction
from drake_hid.tasks import References, TaskInputs, VariableLayout, support_rectangle
from drake_hid.tasks.base import ReferenceLayout
from drake_hid.validation import check_number

LEVEL_STATUS_CODES = {"closed_form": 0, "qp": 1, "deferred": 2, "skipped": 3, "failed": 4}


def default_solver_options() -> CascadeOptions:
    """The cascade's options in the controller: CascadeOptions' defaults but for OSQP's
    tolerances (1e-6), iteration cap (1000) and polishing (off: it prints a line to stdout
    whenever it finds no active set)."""
    return CascadeOptions(eps_abs=1e-6, eps_rel=1e-6, max_iter=1000, polishing=False)


@dataclass
class SolutionCheckConfig:
    """What the controller demands of a solution the cascade calls a success before it sends
    its torques; a solution that fails a check counts as a failed tick (the last good torques
    are held).

    Attributes:
        newton_euler_tolerance: Largest |M_b qdd + h_b - J_b^T lambda| of the floating base's six
            rows [N, N m] (all nv equations of motion when tau is in y); the rows are hard, and
            a correct solution meets them to about 1e-11.
        contact_tolerance: Largest |J qdd + Jdot v| (with the contact task's damping) of a
            stance foot [m/s^2, rad/s^2], also hard.
        torque_tolerance: How far a torque may exceed its limit beyond what the torque-limit
            rows' slack allows, as a fraction of the limit.
    """

    newton_euler_tolerance: float = 1e-3
    contact_tolerance: float = 1e-3
    torque_tolerance: float = 1e-4


@dataclass
class Hierarchical:
    """The hierarchical controller's settings, a scenario's `controller: !Hierarchical {...}`.

    Attributes:
        period_s: Control period [s] (1 kHz on the robot).
        levels: Priority levels, highest first.
        solver: Cascade and OSQP settings (`CascadeOptions`, with `default_solver_options`).
        substitute_torques: Solve over y = [qdd; lambda] with tau = S (M qdd + h - Jc^T lambda)
            substituted out (the seed's speed-up); false keeps tau in y = [qdd; tau; lambda] and
            needs an `!EquationsOfMotion {}` level.
        solution_check: The checks every solution passes before its torques are sent.
    """

    period_s: float = 1e-3
    levels: List[LevelConfig] = field(default_factory=list)
    solver: CascadeOptions = field(default_factory=default_solver_options)
    substitute_torques: bool = True
    solution_check: SolutionCheckConfig = field(default_factory=SolutionCheckConfig)

    def validate(self, key: str = "controller") -> None:
        """Raises ScenarioError naming the key, the value and what is valid for a bad period,
        solver setting or task entry (the one check of these, for scenarios and direct
        construction alike)."""
        check_number(f"{key}.period_s", self.period_s, 0.0, strict=True)
        self.solver.validate(f"{key}.solver")
        for k, level in enumerate(self.levels):
            if not level.tasks:
                raise ScenarioError(f"{key}.levels[{k}].tasks is empty")
            for j, task in enumerate(level.tasks):
                check_task_config(task, f"{key}.levels[{k}].tasks[{j}]")


@dataclass
class NominalPose:
    """The stance the posture and swing tasks return to, read from the initial state.

    Attributes:
        joint_positions: Actuated joints, actuator order [rad].
        base_position: Pelvis position in World [m]. base_rotation: its orientation, (3, 3).
        sole_positions: Each sole's position in World, (num_feet, 3) [m].
        sole_rotations: Each sole's orientation, list of (3, 3).
        hand_positions: Each hand frame's position in World (left, right), (2, 3) [m]; NaN for a
            model without hands (`RobotQuantities.hand_names` empty).
    """

    joint_positions: np.ndarray
    base_position: np.ndarray
    base_rotation: np.ndarray
    sole_positions: np.ndarray
    sole_rotations: list
    hand_positions: np.ndarray = field(default_factory=lambda: np.full((2, 3), np.nan))

    @staticmethod
    def from_robot(robot: RobotQuantities, x0: np.ndarray) -> "NominalPose":
        robot.update(x0)
        return NominalPose(
            joint_positions=robot.q[robot.actuated_q].copy(),
            base_position=robot.p_WB.copy(), base_rotation=robot.R_WB.copy(),
            sole_positions=np.array([f.p_WS for f in robot.feet]),
            sole_rotations=[f.R_WS.copy() for f in robot.feet],
            hand_positions=np.array([
                robot.plant.GetFrameByName(robot.hand_names[i]).CalcPoseInWorld(
                    robot.context).translation()
                if i < len(robot.hand_names) else np.full(3, np.nan) for i in range(2)]))


def center_of_pressure(n_S, f_S, rectangle):
    """A foot's CoP in its frame S from its wrench [n_S; f_S] at the frame's origin (f_z > 0),
    and how far it lies outside `rectangle` = [x_min, x_max, y_min, y_max] [m] (<= 0 inside)."""
    cop_S = np.array([-n_S[1] / f_S[2], n_S[0] / f_S[2], 0.0])
    x_min, x_max, y_min, y_max = rectangle
    return cop_S, max(x_min - cop_S[0], cop_S[0] - x_max, y_min - cop_S[1], cop_S[1] - y_max)


class DiagnosticsLayout:
    """Index layout of the controller's `diagnostics` output vector.

    Per level k (in order): max inequality slack, largest |equality residual|, solve time [s],
    status code (`LEVEL_STATUS_CODES`), OSQP iterations. Then the tick's timing split [s]
    (robot quantities, task assembly, cascade, whole tick), each foot's wrench [torque; force]
    (World, at the sole), each foot's CoP in World (3), the Newton-Euler residual (inf-norm),
    the largest friction-pyramid violation [N], the largest CoP violation [m], the count of
    failed ticks so far, the CoM (3), the CoM reference (3) and the centroidal momentum (6).
    Last, per task j (the hierarchy's tasks in scenario order, `task_slacks`): the largest
    slack of its inequality rows and the largest |weighted residual| of its equality rows, in
    the units its level's slack and residual have (`task(j, "max_slack")`).
    """

    PER_LEVEL = 5

    def __init__(self, num_levels: int, num_feet: int = 2, num_tasks: int = 0):
        self.num_levels = num_levels
        self.num_feet = num_feet
        self.num_tasks = num_tasks
        n = self.PER_LEVEL * num_levels
        self.levels = slice(0, n)
        self.timing = slice(n, n + 4)
        n += 4
        self.wrenches = slice(n, n + 6 * num_feet)
        n += 6 * num_feet
        self.cops = slice(n, n + 3 * num_feet)
        n += 3 * num_feet
        self.newton_euler_residual = n
        self.friction_violation = n + 1
        self.cop_violation = n + 2
        self.failures = n + 3
        n += 4
        self.com = slice(n, n + 3)
        self.com_reference = slice(n + 3, n + 6)
        self.momentum = slice(n + 6, n + 12)
        n += 12
        self.task_slacks = slice(n, n + 2 * num_tasks)
        self.size = n + 2 * num_tasks

    LEVEL_FIELDS = {"max_slack": 0, "max_residual": 1, "solve_time": 2, "status": 3,
                    "iterations": 4}
    TASK_FIELDS = {"max_slack": 0, "max_residual": 1}

    def level(self, k: int, field_name: str) -> int:
        """Index of level k's `field_name` (one of LEVEL_FIELDS)."""
        if not 0 <= k < self.num_levels:
            raise IndexError(f"level {k}: the layout has levels 0 to {self.num_levels - 1}")
        if field_name not in self.LEVEL_FIELDS:
            raise KeyError(f"level field {field_name!r}; valid: {list(self.LEVEL_FIELDS)}")
        return self.PER_LEVEL * k + self.LEVEL_FIELDS[field_name]

    def task(self, j: int, field_name: str) -> int:
        """Index of task j's `field_name` (one of TASK_FIELDS)."""
        if not 0 <= j < self.num_tasks:
            raise IndexError(f"task {j}: the layout has tasks 0 to {self.num_tasks - 1}")
        if field_name not in self.TASK_FIELDS:
            raise KeyError(f"task field {field_name!r}; valid: {list(self.TASK_FIELDS)}")
        return self.task_slacks.start + 2 * j + self.TASK_FIELDS[field_name]


def _refuse_autodiff(system):
    raise DrakeHidError(
        f"{system.get_name() or type(system).__name__} solves QPs with OSQP on floats and "
        f"cannot be converted to AutoDiffXd, so Drake's Linearize cannot take it; "
        f"linearise the closed loop numerically with "
        f"drake_hid.sim.analysis.linearize_discrete_update (or linearize_balance_loop)")


class BalanceControllerSystem(LeafSystem):
    """What every balance controller of the package shares as a Drake system.

    Input ports `estimated_state` ([q; v]) and `references` (the `ReferenceLayout` vector);
    output ports `actuation` (torques, actuator order) and `diagnostics` (the
    `DiagnosticsLayout` vector), both held in discrete state and refreshed by one periodic
    update (and at initialisation) that calls the subclass's `compute(x, refs)`.
    """

    def __init__(self):
        # Drake's Linearize converts a system to AutoDiffXd, which a controller of OSQP QPs
        # cannot be: the conversion raises a DrakeHidError that names the numerical
        # linearisation instead (with no converter Drake would end the process).
        converter = SystemScalarConverter()
        converter._AddConstructor[AutoDiffXd, float](_refuse_autodiff)
        super().__init__(converter)

    def _declare_controller_ports(self, state_size, reference_size, num_actuators,
                                  diagnostics_size, period_s, extra_state_size=0):
        """Ports, the periodic and initialisation updates, and the one discrete state group
        [actuation (num_actuators); diagnostics (diagnostics_size); failed ticks (1); a
        subclass's own (extra_state_size)]. One group, so that Drake sees a difference-equation
        system and its `Linearize` reaches the scalar conversion (and its clear error) instead
        of ending the process."""
        self.state_port = self.DeclareVectorInputPort("estimated_state", state_size)
        self.references_port = self.DeclareVectorInputPort("references", reference_size)
        # The tick's working copies of the held torques and the failed-tick count: loaded before
        # `compute` from the update's discrete state (Drake's copy of the Context's: its
        # actuation and failed-tick entries) and zeroed by the initialization event. Attributes
        # so that `compute` also runs outside a Context (tests, benchmarks); none is read
        # before it is loaded.
        self._torques = np.zeros(num_actuators)
        self._failures = 0
        self._tick_time = 0.0
        self._actuation_slice = slice(0, num_actuators)
        self._diagnostics_slice = slice(num_actuators, num_actuators + diagnostics_size)
        # The failed ticks so far (a count).
        self._failures_entry = num_actuators + diagnostics_size
        start = self._failures_entry + 1
        self._extra_state_slice = slice(start, start + extra_state_size)
        self._state_index = self.DeclareDiscreteState(self._extra_state_slice.stop)
        ticket = {self.discrete_state_ticket(self._state_index)}
        self.DeclareVectorOutputPort(
            "actuation", num_actuators,
            lambda context, output: output.SetFromVector(self._state_part(
                context, self._actuation_slice)), prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "diagnostics", diagnostics_size,
            lambda context, output: output.SetFromVector(self._state_part(
                context, self._diagnostics_slice)), prerequisites_of_calc=ticket)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    def _state_part(self, context, part) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()[part]

    def diagnostics_state_slice(self) -> slice:
        """Where the diagnostics sit in this system's discrete state (outputs only: nothing
        the update computes reads them)."""
        return self._diagnostics_slice

    def report_state_entries(self) -> np.ndarray:
        """The entries of this system's discrete state that a linearisation leaves out: the
        diagnostics and the count of failed ticks (they only report); a subclass adds its
        own."""
        return np.concatenate([np.arange(self._diagnostics_slice.start,
                                         self._diagnostics_slice.stop),
                               [self._failures_entry]]).astype(int)

    def SetHeldTorques(self, context, torques) -> None:
        """Sets the actuation `context` holds (what the `actuation` port reads until the next
        tick) [N m], size num_actuators."""
        state = context.get_discrete_state(self._state_index).get_value().copy()
        state[self._actuation_slice] = torques
        context.SetDiscreteState(self._state_index, state)

    def _initialize(self, context, discrete_state):
        """A new simulation starts from nothing a previous one left in the Context (no held
        torques, no failed ticks, `_load_state` with `initializing`), then ticks."""
        return self._tick(context, discrete_state, initializing=True)

    def _update(self, context, discrete_state):
        return self._tick(context, discrete_state, initializing=False)

    def _load_state(self, held: np.ndarray, initializing: bool) -> None:
        """Loads what the last tick left into the tick's working copies (zeros when
        `initializing`) from `held`, the tick's discrete state, which Drake fills with the
        Context's before the update; a subclass with more state extends it."""
        if initializing:
            self._torques[:] = 0.0
            self._failures = 0
        else:
            self._torques[:] = held[self._actuation_slice]
            self._failures = int(held[self._failures_entry])

    def _tick(self, context, discrete_state, initializing: bool):
        # One view of the discrete state for the whole tick: what it loads and what it writes.
        values = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
        self._tick_on(context, values, initializing)
        return EventStatus.Succeeded()

    def _tick_on(self, context, values: np.ndarray, initializing: bool) -> None:
        """The tick on `values`, the discrete state being updated (a subclass extends it)."""
        self._load_state(values, initializing)
        self._tick_time = context.get_time()
        x = self.state_port.Eval(context)
        refs = self.references_port.Eval(context)
        torques, diagnostics = self.compute(x, refs)
        values[self._actuation_slice] = torques
        values[self._diagnostics_slice] = diagnostics
        values[self._failures_entry] = self._failures

    def compute(self, x, refs):
        raise NotImplementedError

    def _write_common_diagnostics(self, friction_violation, cop_violation):
        """The diagnostics every controller reports the same way: the contact checks, the
        failed-tick count, the CoM and its reference, the centroidal momentum."""
        lay, robot = self.diagnostics_layout, self.robot
        write_common_diagnostics(self._diagnostics, lay.friction_violation, lay.cop_violation,
                                 lay.failures, friction_violation, cop_violation,
                                 self._failures, lay.com.start, robot.p_WCcm,
                                 lay.com_reference.start, self.references.com_position,
                                 lay.momentum.start, robot.momentum)


class HierarchicalInverseDynamicsController(BalanceControllerSystem):
    """Strict hierarchy of QPs over y = [qdd; lambda], torques substituted out.

    Input ports:
        estimated_state: [q; v] in the controller plant's layout.
        references: the `ReferenceLayout` vector (CoM, contact schedule, force shares, swing).
    Output ports:
        actuation: joint torques in actuator order [N m], held between ticks.
        diagnostics: the `DiagnosticsLayout` vector of the last tick.

    Args:
        plant: The controller's own finalized MultibodyPlant of the robot (not the simulated one).
        config: `Hierarchical`.
        nominal: The stance the posture tasks return to.
        foot_frames: Sole frame names, left first. foot_is_left: which feet are left feet.
        base_body: The floating base body (None: the plant's one floating body).
        hand_frames: Hand frame names, left first (empty: no hand tasks).
        faults: Injected solver failures and corrupted solutions (`drake_hid.control.faults`); none
            by default.

    Every solution the cascade calls a success is checked before its torques are sent
    (`SolutionCheckConfig`: finite, Newton-Euler and contact residuals, torque limits); one that
    fails a check is a failed tick, as is a failed solve: the last good torques are held and
    `diagnostics` counts it.

    The first tick also runs at initialisation, so the plant's first step already gets a
    balancing torque.
    """

    def __init__(self, plant, config: Hierarchical, nominal: NominalPose,
                 foot_frames, foot_is_left=(True, False),
                 faults: FaultsConfig | None = None, base_body=None, hand_frames=()):
        super().__init__()
        config.validate()
        self.config = config
        self.robot = RobotQuantities(plant, foot_frames, base_body, hand_frames)
        robot = self.robot
        num_torques = 0 if config.substitute_torques else plant.num_actuators()
        self.layout = VariableLayout(robot.nv, len(foot_frames), num_torques)
        self.references = References(self.layout.num_feet)
        self.inputs = TaskInputs(robot, self.layout, self.references)
        self.inputs.set_nominal(nominal)
        self.hierarchy = HierarchyAssembly(config.levels, self.layout, robot, foot_is_left,
                                           gravity=-plant.gravity_field().gravity_vector()[2])
        self.solver = CascadeSolver(self.layout.num_variables, config.solver)
        self.diagnostics_layout = DiagnosticsLayout(len(self.hierarchy.levels),
                                                    self.layout.num_feet,
                                                    len(self.hierarchy.tasks))
        # Per cascade level, where each task's rows start and where its slack and residual go
        # in `task_slacks`: one np.maximum.reduceat per level and kind of row each tick.
        # Tasks without rows of a kind are left out, so that the starts tile the level's rows.
        index = {id(task): j for j, task in enumerate(self.hierarchy.tasks)}
        self._task_segments = []
        for tasks in self.hierarchy.cascade_tasks:
            segments = []
            for kind, rows, offset in (("ineq", "num_ineq", 0), ("eq", "num_eq", 1)):
                having = [t for t in tasks if getattr(t, rows) > 0]
                starts = np.array([getattr(t, f"{kind}_rows").start for t in having], dtype=int)
                targets = np.array([2 * index[id(t)] + offset for t in having], dtype=int)
                segments.append((starts, targets))
            self._task_segments.append(segments)
        # The same per cascade level with where its scenario level's diagnostics start.
        self._level_segments = [
            (DiagnosticsLayout.PER_LEVEL * k, *ineq, *eq)
            for k, (ineq, eq) in zip(self.hierarchy.cascade_owner, self._task_segments)]
        self.reference_layout = ReferenceLayout(self.layout.num_feet)

        # Checks of the solution use the scenario's own friction and CoP numbers.
        friction = self.hierarchy.find_tasks("friction")
        self.check_mu = friction[0].mu if friction else Friction().coefficient
        cop = self.hierarchy.find_tasks("center_of_pressure")
        cop_config = cop[0].config if cop else CenterOfPressure()
        self.rectangles = [support_rectangle(cop_config, left) for left in foot_is_left]
        # The frame the rows are written in (geometry/surface.py): the check uses the same one.
        self.check_ground_frame = [getattr(cop_config, "frame", "sole") == "ground",
                                   bool(friction) and friction[0].config.frame == "ground"]

        # The solution check. The physics rows are exact only where they are solved first, in
        # the first cascade level (the first scenario level's hard rows): checked there only.
        self._check = config.solution_check
        first = self.hierarchy.cascade_tasks[0] if self.hierarchy.cascade_tasks else []
        kinds = {task.kind for task in first}
        self._check_equations = "equations_of_motion" in kinds and num_torques > 0
        self._check_base = "newton_euler" in kinds or self._check_equations
        self._contact_tasks = [task for task in first if task.kind == "contact"]
        # (cascade level, the task's rows in that level's slack vector, weight, f L) per
        # torque-limit task: the torques are checked against what its rows report.
        self._torque_rows = [(k, task.ineq_rows, task.weight, task.limits)
                             for k, tasks in enumerate(self.hierarchy.cascade_tasks)
                             for task in tasks if task.kind == "torque_limits"]
        self._newton_euler_residual = np.zeros(6)
        self._newton_euler_largest = 0.0
        # Per foot, the frames of the CoP and friction checks and the sole's position, filled
        # each tick for the compiled check (drake_hid.control.kernels.contact_checks).
        num_feet = self.layout.num_feet
        self._check_frames = (np.zeros((num_feet, 3, 3)), np.zeros((num_feet, 3, 3)),
                              np.zeros((num_feet, 3)))
        self._rectangle_array = np.array(self.rectangles, dtype=float).reshape(num_feet, 4)
        self._negative_torque_limits = -robot.torque_limits
        self._y = np.zeros(self.layout.num_variables)
        self._solver_faults = SolverFaults(faults or FaultsConfig(), config.period_s)
        # Solutions refused by check_solution since the simulation started (the tick's working
        # copy of the state's refused-solution entry, as `_failures`), and the last tick's refusal
        # reason ('' when its solution passed; a report of the tick, read by nothing).
        self.rejected_solutions = 0
        self.last_rejection = ""

        nu = plant.num_actuators()
        self.num_actuators = nu
        self._diagnostics = np.zeros(self.diagnostics_layout.size)
        self._task_slacks = self._diagnostics[self.diagnostics_layout.task_slacks]  # a view

        # The discrete state's own entries: the momentum tasks' CoM error integral [m s] (one
        # integrating momentum task at most: the scenario's validation refuses more), the
        # refused solutions so far (a count) and the cascade's warm starts (its
        # `WarmStartTable`, which each tick binds to the next state, pre-filled by Drake with
        # the current one; `compute` outside a Context uses the table's own array).
        warm_starts = self.solver.warm_starts
        self._declare_controller_ports(robot.nq + robot.nv, self.reference_layout.size, nu,
                                       self.diagnostics_layout.size, config.period_s,
                                       extra_state_size=4 + warm_starts.size)
        extra = self._extra_state_slice
        self._integral_slice = slice(extra.start, extra.start + 3)
        self._rejected_entry = extra.start + 3
        self._warm_starts_slice = slice(extra.start + 4, extra.stop)
        self._integrating = [t for t in self.hierarchy.find_tasks("momentum") if t.integrates]
        # The tick's working copy of the integral (loaded each tick from the update's discrete
        # state, Drake's copy of the Context's).
        self._integral = np.zeros(3)

    def _load_state(self, held: np.ndarray, initializing: bool) -> None:
        """As the base class, and the refused solutions, the CoM error integral and the warm
        starts: none, zero and none when `initializing` (the initialisation tick runs on a zero
        integral and integrates nothing; the periodic tick at t = 0 does)."""
        super()._load_state(held, initializing)
        if initializing:
            self.rejected_solutions = 0
            self._integral[:] = 0.0
            self.solver.forget_warm_starts()
        else:
            self.rejected_solutions = int(held[self._rejected_entry])
            self._integral[:] = held[self._integral_slice]
        self.inputs.com_error_integral[:] = self._integral

    def _tick_on(self, context, values: np.ndarray, initializing: bool) -> None:
        """The tick, and then the CoM error integral for the next one: integrated while the
        error is within the momentum task's window, clamped to its bound."""
        integral = self._integral
        self.solver.warm_starts.bind(values[self._warm_starts_slice])
        try:
            super()._tick_on(context, values, initializing)
        finally:
            self.solver.warm_starts.unbind()
        values[self._rejected_entry] = self.rejected_solutions
        if self._integrating and not initializing:
            task = self._integrating[0]
            error = self.references.com_position - self.robot.p_WCcm
            # (np.linalg.norm's own sqrt(x . x), and np.clip's maximum-then-minimum, without
            # their Python wrappers' microseconds a tick)
            if math.sqrt(error.dot(error)) < task.config.integral_window_m:
                integral += self.config.period_s * error
            np.minimum(np.maximum(integral, task.negative_integral_bound, out=integral),
                       task.integral_bound, out=integral)
        values[self._integral_slice] = integral

    def report_state_entries(self) -> np.ndarray:
        """As the base class's, and the count of refused solutions (it only reports) and the
        cascade's warm starts (where a QP starts, not what it finds)."""
        return np.concatenate([super().report_state_entries(), [self._rejected_entry],
                               np.arange(self._warm_starts_slice.start,
                                         self._warm_starts_slice.stop)]).astype(int)

    def RejectedSolutions(self, root_context) -> int:
        """The solutions the solution check refused so far in the simulation of
        `root_context` (the Diagram's Context, or this system's own)."""
        context = self.GetMyContextFromRoot(root_context)
        return int(self._state_part(context, self._rejected_entry))

    def com_error_integral(self, context) -> np.ndarray:
        """The momentum task's CoM error integral `context` holds [m s], shape (3,)."""
        return self._state_part(context, self._integral_slice).copy()

    def compute(self, x: np.ndarray, refs: np.ndarray):
        """One control tick: returns (torques, diagnostics) for state x and references refs.

        Raises:
            SignalError: x or refs is not finite or has the wrong size.
        """
        start = time.perf_counter()
        robot, inputs = self.robot, self.inputs
        if refs.shape != (self.reference_layout.size,) or not all_finite(refs):
            raise SignalError(
                f"references must be {self.reference_layout.size} finite numbers, got {refs}")
        robot.update(x)
        self.references.set(refs)
        inputs.update_contacts()
        t_quantities = time.perf_counter()
        self.hierarchy.write(inputs)
        t_assembly = time.perf_counter()
        failed = False
        try:
            solution = self.solver.solve(self.hierarchy.cascade_levels)
            failed = not solution.success
        except HqpError:
            solution, failed = None, True
        fault = self._solver_faults.fault(self._tick_time)
        if fault == "failure":
            failed = True
        t_solve = time.perf_counter()
        d, lay = self._diagnostics, self.diagnostics_layout
        if not failed:
            # A copy: solution.y may be the cascade's warm start for the next tick.
            y = self._y
            np.copyto(y, solution.y)
            if fault == "corruption":
                self._solver_faults.corrupt(self._tick_time, y)
            for i in range(self.layout.num_feet):
                if not inputs.in_contact[i]:
                    y[self.layout.wrench(i)] = 0.0
            if self.layout.num_torques:
                tau = y[self.layout.torques]
            else:
                tau = robot.actuated_torques(y, inputs.Jc_T)
            self.last_rejection = self.check_solution(solution, y, tau)
            if self.last_rejection:
                self.rejected_solutions += 1
                failed = True
        if failed:
            # Hold the last good torques rather than pass on anything unverified.
            self._failures += 1
            self._write_failed_diagnostics()
        else:
            clip_into(tau, self._negative_torque_limits, robot.torque_limits, self._torques)
            self._write_diagnostics(solution, y, robot.nv)
        end = time.perf_counter()
        d[lay.timing] = (t_quantities - start, t_assembly - t_quantities, t_solve - t_assembly,
                         end - start)
        return self._torques, d

    def check_solution(self, solution, y, tau) -> str:
        """Why a solution the cascade calls a success must not be used, or '' when it may.

        Checks, with the `solution_check` tolerances: y and tau finite; where the first
        cascade level holds them, the floating base's Newton-Euler rows (all nv equations of
        motion when tau is in y) and the stance feet's contact rows; and each torque against
        its torque-limit rows: ``w (tau_i / (f L_i) - 1) <= v_i`` (and the lower row with
        -tau_i), v the slack the solution reports for the row. Also computes the base's
        Newton-Euler residual that the diagnostics report.
        """
        if not (all_finite(y) and all_finite(tau)):
            return "not finite"
        robot, inputs, check, nv = self.robot, self.inputs, self._check, self.robot.nv
        largest = self._newton_euler_largest = newton_euler_residual(
            robot.M, robot.h, inputs.Jc_T, y, nv, self.layout.wrenches.start,
            self._newton_euler_residual)
        if self._check_base and largest > check.newton_euler_tolerance:
            return "newton_euler"
        if self._check_equations:
            full = robot.M @ y[:nv] + robot.h - inputs.Jc_T @ y[self.layout.wrenches]
            full[robot.actuated_v] -= tau
            if abs(full).max() > check.newton_euler_tolerance:
                return "equations_of_motion"
        for task in self._contact_tasks:
            # Its rows are w (J qdd + Jdot v + d V) for stance feet and zero for the others.
            if max_abs_affine(task.B, task.b, y) > task.weight * check.contact_tolerance:
                return "contact"
        for k, rows, weight, limits in self._torque_rows:
            v = solution.levels[k].v[rows]
            if torque_limit_excess(tau, limits, v, weight) > weight * check.torque_tolerance:
                return "torque_limits"
        return ""

    def _write_diagnostics(self, solution, y, nv):
        robot, inputs = self.robot, self.inputs
        d, lay = self._diagnostics, self.diagnostics_layout
        d[lay.levels] = 0.0
        task_slacks = self._task_slacks
        task_slacks[:] = 0.0
        # A scenario level may be several cascade levels (its hard rows first): report the
        # largest slack and residual, the summed time and iterations, and QP if any was one.
        # Each task's largest slack and residual first (its rows tile the level's), the
        # level's as the largest of its tasks'.
        for level, (base, ineq_starts, ineq_targets, eq_starts, eq_targets) in zip(
                solution.levels, self._level_segments):
            level_diagnostics(level.v, level.w, ineq_starts, ineq_targets, eq_starts,
                              eq_targets, task_slacks, d, base, level.solve_time_s,
                              LEVEL_STATUS_CODES.get(level.status, 4), level.iterations)
        wrenches = y[self.layout.wrenches]
        d[lay.wrenches] = wrenches
        # computed by the solution check (check_solution) at this y: max |residual|
        d[lay.newton_euler_residual] = self._newton_euler_largest
        cop_ground, friction_ground = self.check_ground_frame
        R_cop, R_friction, p_WS = self._check_frames
        for i, foot in enumerate(robot.feet):
            # Each check in the frame its rows were written in (geometry/surface.py).
            copy_foot_frame(foot.p_WS, foot.R_WS, i, p_WS, R_cop, R_friction)
            if (cop_ground or friction_ground) and inputs.in_contact[i]:
                R_surface = inputs.surface_rotation(i)
                if cop_ground:
                    R_cop[i] = R_surface
                if friction_ground:
                    R_friction[i] = R_surface
        friction_violation, cop_violation = contact_checks(
            wrenches, R_cop, R_friction, p_WS, inputs.in_contact, self._rectangle_array,
            self.check_mu, d[lay.cops])
        self._write_common_diagnostics(friction_violation, cop_violation)

    def _write_failed_diagnostics(self):
        """A failed tick reports itself, not the previous tick: every level's status is
        "failed" (4) with no slack, time or iterations, no planned wrenches (CoPs at the
        soles), and this tick's CoM, reference and momentum."""
        d, lay = self._diagnostics, self.diagnostics_layout
        d[lay.levels] = 0.0
        self._task_slacks[:] = 0.0
        for k in range(lay.num_levels):
            d[lay.level(k, "status")] = LEVEL_STATUS_CODES["failed"]
        d[lay.wrenches] = 0.0
        d[lay.newton_euler_residual] = 0.0
        cops = d[lay.cops]
        for i, foot in enumerate(self.robot.feet):
            cops[3 * i:3 * i + 3] = foot.p_WS
        self._write_common_diagnostics(0.0, 0.0)

    def level_row_counts(self, in_contact=(True, True)):
        """Returns [(name, equality rows, inequality rows)] per level for a contact state."""
        return [(level.name, *level.active_rows(in_contact)) for level in self.hierarchy.levels]
