"""What every task shares: the decision-vector layout, the per-tick inputs and the Task base class.

A task turns robot quantities into rows on ``y = [qdd; lambda]`` (or ``[qdd; tau; lambda]``
without the torque substitution, see `VariableLayout`): inequalities ``A y + a <= 0``
and equalities ``B y + b = 0``. Each task writes into views of its level's preallocated arrays,
so a tick allocates no new matrices for the rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.geometry.kernels import surface_rotation_into


@dataclass(frozen=True)
class VariableLayout:
    """Where each quantity sits in y = [qdd (nv); tau (num_torques); lambda_0 (6); lambda_1 (6); ...].

    With the torque substitution (the default) num_torques is 0 and y = [qdd; lambda]; without
    it the actuator torques (actuator order) sit between the accelerations and the wrenches.
    """

    nv: int
    num_feet: int
    num_torques: int = 0

    @property
    def num_variables(self) -> int:
        return self.nv + self.num_torques + 6 * self.num_feet

    @property
    def torques(self) -> slice:
        """The slice of y holding the actuator torques (empty when substituted)."""
        return slice(self.nv, self.nv + self.num_torques)

    def wrench(self, foot: int) -> slice:
        """The slice of y holding foot `foot`'s wrench [torque; force] (World, at the sole)."""
        start = self.nv + self.num_torques + 6 * foot
        return slice(start, start + 6)

    @property
    def wrenches(self) -> slice:
        start = self.nv + self.num_torques
        return slice(start, start + 6 * self.num_feet)


class ReferenceLayout:
    """Index layout of the controller's `references` input vector.

    [com_position (3), com_velocity (3), com_acceleration (3),
     contact (num_feet), force_share (num_feet),
     then per foot: foot_offset (3), foot_velocity (3), foot_acceleration (3),
     then per hand (left, right): hand_offset (3), hand_velocity (3), hand_acceleration (3)]

    The hands' entries are there for every model; only a `HandPosition` task reads them.
    """

    num_hands = 2

    def __init__(self, num_feet: int = 2):
        self.num_feet = num_feet
        self.com_position = slice(0, 3)
        self.com_velocity = slice(3, 6)
        self.com_acceleration = slice(6, 9)
        self.contact = slice(9, 9 + num_feet)
        self.force_share = slice(9 + num_feet, 9 + 2 * num_feet)
        start = 9 + 2 * num_feet
        self.foot_offset = []
        self.foot_velocity = []
        self.foot_acceleration = []
        for i in range(num_feet):
            base = start + 9 * i
            self.foot_offset.append(slice(base, base + 3))
            self.foot_velocity.append(slice(base + 3, base + 6))
            self.foot_acceleration.append(slice(base + 6, base + 9))
        start += 9 * num_feet
        self.hand_offset = []
        self.hand_velocity = []
        self.hand_acceleration = []
        for i in range(self.num_hands):
            base = start + 9 * i
            self.hand_offset.append(slice(base, base + 3))
            self.hand_velocity.append(slice(base + 3, base + 6))
            self.hand_acceleration.append(slice(base + 6, base + 9))
        self.size = start + 9 * self.num_hands


class References:
    """The task references of one tick, as views into the reference vector.

    Layout of the vector (see `ReferenceLayout`):
    CoM position, velocity, acceleration (3 each), then per foot: contact flag (1),
    share of the weight it should carry (1), sole position offset from its nominal pose (3),
    its velocity (3) and acceleration (3); then the same three for each hand (left, right).
    """

    def __init__(self, num_feet: int):
        self.layout = ReferenceLayout(num_feet)
        lay = self.layout
        # One buffer for the life of the controller, its views made once: `set` copies into it.
        self.vector = np.zeros(lay.size)
        vector = self.vector
        self.com_position = vector[lay.com_position]
        self.com_velocity = vector[lay.com_velocity]
        self.com_acceleration = vector[lay.com_acceleration]
        self.contact = vector[lay.contact]
        self.force_share = vector[lay.force_share]
        self.foot_offset = [vector[s] for s in lay.foot_offset]
        self.foot_velocity = [vector[s] for s in lay.foot_velocity]
        self.foot_acceleration = [vector[s] for s in lay.foot_acceleration]
        self.hand_offset = [vector[s] for s in lay.hand_offset]
        self.hand_velocity = [vector[s] for s in lay.hand_velocity]
        self.hand_acceleration = [vector[s] for s in lay.hand_acceleration]

    def set(self, vector: np.ndarray) -> None:
        """Copies this tick's reference vector (the `ReferenceLayout`) into the buffer."""
        self.vector[:] = vector


class TaskInputs:
    """Everything a task reads in one tick; filled once per tick by the controller.

    Attributes:
        robot: The `RobotQuantities`, already updated to this tick's state.
        references: This tick's `References`.
        in_contact: Whether each foot is a stance foot, shape (num_feet,), bool.
        Jc_T: Stacked J_i^T of the stance feet (zero blocks for swing feet), shape
            (nv, 6 num_feet), so that tau_generalized = M qdd + h - Jc_T lambda.
        nominal_sole_positions: Each sole's position at the start, shape (num_feet, 3); swing
            references are offsets from it.
        nominal_hand_positions: Each hand frame's position at the start (left, right), shape
            (2, 3), for models with hands (NaN without); hand references are offsets from it.
        com_error_integral: The integral of the CoM position error (reference - CoM) the
            controller keeps in its Context for the momentum task's integral term, shape (3,)
            [m s].
    """

    def __init__(self, robot, layout: VariableLayout, references: References):
        self.robot = robot
        self.layout = layout
        self.references = references
        self.in_contact = np.ones(layout.num_feet, dtype=bool)
        self.Jc_T = np.zeros((layout.nv, 6 * layout.num_feet))
        # Each foot's six columns of Jc_T, as views kept for the ticks.
        self._Jc_T_blocks = [self.Jc_T[:, 6 * i:6 * i + 6] for i in range(layout.num_feet)]
        self.nominal_sole_positions = np.zeros((layout.num_feet, 3))
        self.nominal_sole_rotations = [np.eye(3) for _ in range(layout.num_feet)]
        self.nominal_joint_positions = np.zeros(len(robot.actuated_q))
        self.nominal_base_position = np.zeros(3)
        self.nominal_base_rotation = np.eye(3)
        self.nominal_hand_positions = np.full((2, 3), np.nan)
        self.com_error_integral = np.zeros(3)
        # Each foot's contact-surface frame, computed at most once a tick into its buffer
        # (`surface_rotation`).
        self._surface_rotations = np.zeros((layout.num_feet, 3, 3))
        self._surface_fresh = [False] * layout.num_feet

    def set_nominal(self, nominal) -> None:
        """Copies the stance the posture, swing and hand tasks return to (the controller's
        `NominalPose`) into the nominal_* arrays."""
        self.nominal_joint_positions[:] = nominal.joint_positions
        self.nominal_base_position[:] = nominal.base_position
        self.nominal_base_rotation[:] = nominal.base_rotation
        self.nominal_sole_positions[:] = nominal.sole_positions
        self.nominal_sole_rotations = [R.copy() for R in nominal.sole_rotations]
        self._surface_fresh = [False] * len(self._surface_fresh)
        self.nominal_hand_positions[:] = nominal.hand_positions

    def update_contacts(self) -> None:
        """Sets in_contact from the references and rebuilds Jc_T."""
        robot = self.robot
        for i, (foot, contact, block) in enumerate(zip(
                robot.feet, self.references.contact.tolist(), self._Jc_T_blocks)):
            active = contact > 0.5
            self.in_contact[i] = active
            if active:
                block[:] = foot.J.T
            else:
                block[:] = 0.0
        self._surface_fresh = [False] * len(robot.feet)

    def surface_rotation(self, foot: int) -> np.ndarray:
        """The contact-surface frame of foot `foot` this tick (geometry/surface.py's
        `surface_rotation`, by its compiled form), computed once per tick however many tasks
        and checks ask for it. A view of a buffer the next tick overwrites."""
        R = self._surface_rotations[foot]
        if not self._surface_fresh[foot]:
            surface_rotation_into(self.robot.feet[foot].R_WS,
                                  self.nominal_sole_rotations[foot][:, 2], R)
            self._surface_fresh[foot] = True
        return R


class Task:
    """Base class: a named source of rows, sized once, written every tick.

    Subclasses set `num_eq` and `num_ineq` (allocated rows) in their constructor and implement
    `write(inputs)`, which fills `self.B`, `self.b`, `self.A`, `self.a` (views into the level's
    arrays, bound by `bind`). `active_rows(in_contact)` says how many of the allocated rows the
    task formulates for a contact state (the figure reported against the paper's tables).
    """

    kind = "task"
    num_eq = 0
    num_ineq = 0

    def __init__(self, config, layout: VariableLayout, name: str = ""):
        self.config = config
        self.layout = layout
        self.name = name or self.kind
        # Checked with the entry's other numbers by `control.hierarchy.check_task_config`, which
        # both controllers' configs run before they build a task.
        self.weight = float(getattr(config, "weight", 1.0))

    def bind(self, B, b, A, a) -> None:
        self.B, self.b, self.A, self.a = B, b, A, a

    def write(self, inputs: TaskInputs) -> None:
        raise NotImplementedError

    def active_rows(self, in_contact) -> tuple[int, int]:
        """Returns (equality rows, inequality rows) formulated for this contact state."""
        return self.num_eq, self.num_ineq


def check_gains(task_name: str, key: str, values, size: int) -> np.ndarray:
    """Returns `values` as a float array of length `size` (a scalar is broadcast), or raises."""
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.size == 1:
        array = np.full(size, array[0])
    if array.shape != (size,) or not np.all(np.isfinite(array)) or np.any(array < 0):
        raise ScenarioError(
            f"task {task_name!r}: {key} must be one or {size} finite numbers >= 0, got {values}")
    return array
