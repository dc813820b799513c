"""From a scenario's list of levels to the cascade's `Level`s, refilled in place every tick.

Each level owns preallocated row arrays; each task writes into its own slice of them, so a tick
rebuilds nothing: `HierarchyAssembly.write(inputs)` refreshes the numbers and the same `Level`
objects go to the persistent `CascadeSolver`.
"""


import dataclasses
import math
from collections import Counter
from dataclasses import dataclass, field
from typing import List, Union

import numpy as np

from drake_hid import tasks as T
from drake_hid.errors import ScenarioError
from drake_hid.geometry.surface import FRAMES as SURFACE_FRAMES
from drake_hid.hqp import Level
from drake_hid.tasks.momentum import FEEDBACK_LAWS

TaskConfig = Union[
    T.NewtonEuler, T.TorqueLimits, T.Contact, T.CenterOfPressure, T.Friction,
    T.JointAccelerationLimits, T.Momentum, T.CenterOfMass, T.Posture, T.ForceRegularizer,
    T.SwingFoot, T.EquationsOfMotion, T.HandPosition,
]


@dataclass
class LevelConfig:
    """One priority level of the hierarchy, as written in a scenario.

    Attributes:
        name: Shown in summaries and diagnostics.
        tasks: The level's tasks, each a tagged entry such as `!Momentum {}` or `!Posture {}`.
    """

    name: str = ""
    tasks: List[TaskConfig] = field(default_factory=list)


# Task fields that may be negative (all others are gains, costs, weights, limits: >= 0).
_SIGNED_TASK_FIELDS = frozenset({"x_range_m"})
# Task fields that must be > 0 (a zero would remove the task's rows or every torque).
_POSITIVE_TASK_FIELDS = frozenset({"weight", "coefficient", "fraction", "shrink",
                                   "integral_window_m", "integral_limit_m_s2"})
# Task fields with an upper bound of 1 (fractions).
_FRACTION_TASK_FIELDS = frozenset({"fraction", "shrink"})


def check_task_config(config, key: str) -> None:
    """Checks every number of a task entry (a `TaskConfig` dataclass): finite, and >= 0 except
    for signed positions (`_SIGNED_TASK_FIELDS`), > 0 for weights, friction coefficients and
    fractions, fractions <= 1; `feedback` and `frame` among their choices.

    Raises:
        ScenarioError: naming `key` and the field, the value and what is valid.
    """
    if not isinstance(config, TaskConfig.__args__):
        raise ScenarioError(f"{key} must be a task entry, one of "
                            f"{[f'!{c.__name__}' for c in TaskConfig.__args__]}, got {config!r}")
    tag = f"!{type(config).__name__}"
    for item in dataclasses.fields(config):
        value = getattr(config, item.name)
        where = f"{key}.{item.name} ({tag})"
        if isinstance(value, (bool, str)):
            continue
        values = value if isinstance(value, list) else [value]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            continue
        if item.name in _SIGNED_TASK_FIELDS:
            valid, ok = "finite numbers", lambda v: math.isfinite(v)
        elif item.name in _FRACTION_TASK_FIELDS:
            valid, ok = "a finite number in (0, 1]", lambda v: math.isfinite(v) and 0 < v <= 1
        elif item.name in _POSITIVE_TASK_FIELDS:
            valid, ok = "a finite number > 0", lambda v: math.isfinite(v) and v > 0
        else:
            valid, ok = "finite numbers >= 0", lambda v: math.isfinite(v) and v >= 0
        if not all(ok(float(v)) for v in values):
            raise ScenarioError(f"{where} must be {valid}, got {value!r}")
    feedback = getattr(config, "feedback", None)
    if feedback is not None and feedback not in FEEDBACK_LAWS:
        raise ScenarioError(f"{key}.feedback ({tag}) must be one of {list(FEEDBACK_LAWS)}, "
                            f"got {feedback!r}")
    frame = getattr(config, "frame", None)
    if frame is not None and frame not in SURFACE_FRAMES:
        raise ScenarioError(f"{key}.frame ({tag}) must be one of {list(SURFACE_FRAMES)}, "
                            f"got {frame!r}")
    if isinstance(config, T.Momentum) and any(config.position_integral_gain):
        T.MomentumTask(config, T.VariableLayout(nv=6, num_feet=0), name=key)  # its checks


def make_task(config, layout, robot, foot_is_left, gravity):
    """Returns the Task for one scenario entry."""
    weight_force = robot.mass * gravity
    factories = {
        T.NewtonEuler: lambda: T.NewtonEulerTask(config, layout),
        T.TorqueLimits: lambda: T.TorqueLimitsTask(config, layout, robot),
        T.Contact: lambda: T.ContactTask(config, layout),
        T.CenterOfPressure: lambda: T.CenterOfPressureTask(
            config, layout, foot_is_left, weight_force),
        T.Friction: lambda: T.FrictionTask(config, layout, weight_force),
        T.JointAccelerationLimits: lambda: T.JointAccelerationLimitsTask(config, layout, robot),
        T.Momentum: lambda: T.MomentumTask(config, layout),
        T.CenterOfMass: lambda: T.CenterOfMassTask(config, layout),
        T.Posture: lambda: T.PostureTask(config, layout, robot),
        T.ForceRegularizer: lambda: T.ForceRegularizerTask(config, layout, gravity),
        T.SwingFoot: lambda: T.SwingFootTask(config, layout),
        T.EquationsOfMotion: lambda: T.EquationsOfMotionTask(config, layout, robot),
        T.HandPosition: lambda: T.HandPositionTask(config, layout, robot),
    }
    factory = factories.get(type(config))
    if factory is not None:
        return factory()
    raise ScenarioError(f"unknown task entry {config!r}; valid: {TaskConfig.__args__}")


class AssembledLevel:
    """A level's tasks and the preallocated arrays they write into.

    Tasks marked `hard` (Newton-Euler and contact rows, unless a scenario says otherwise) are kept
    exactly: the level is handed to the cascade as two sub-levels, its hard equality rows first,
    so that a level whose inequalities conflict spends its slack on them and never on the
    physics. Hard rows are always satisfiable on their own (the accelerations and wrenches are
    free), so the first sub-level is a closed-form step that costs one small SVD.
    """

    def __init__(self, name, task_list, num_variables):
        self.name = name
        self.tasks = task_list
        hard = [t for t in task_list if getattr(t, "hard", False)]
        soft = [t for t in task_list if not getattr(t, "hard", False)]
        self.cascade_levels = []
        # The tasks whose rows each cascade level holds, in row order.
        self.cascade_tasks = []
        if hard:
            self.cascade_levels.append(self._allocate(f"{name} (hard rows)", hard, num_variables))
            self.cascade_tasks.append(hard)
        if soft or not hard:
            self.cascade_levels.append(self._allocate(name, soft, num_variables))
            self.cascade_tasks.append(soft)

    @staticmethod
    def _allocate(name, task_list, num_variables):
        num_eq = sum(t.num_eq for t in task_list)
        num_ineq = sum(t.num_ineq for t in task_list)
        B = np.zeros((num_eq, num_variables))
        b = np.zeros(num_eq)
        A = np.zeros((num_ineq, num_variables))
        a = np.zeros(num_ineq)
        eq, ineq = 0, 0
        for task in task_list:
            task.bind(B[eq:eq + task.num_eq], b[eq:eq + task.num_eq],
                      A[ineq:ineq + task.num_ineq], a[ineq:ineq + task.num_ineq])
            task.eq_rows = slice(eq, eq + task.num_eq)
            task.ineq_rows = slice(ineq, ineq + task.num_ineq)
            eq += task.num_eq
            ineq += task.num_ineq
        return Level(A=A if num_ineq else None, a=a if num_ineq else None,
                     B=B if num_eq else None, b=b if num_eq else None, name=name)

    def active_rows(self, in_contact):
        eq = ineq = 0
        for task in self.tasks:
            e, i = task.active_rows(in_contact)
            eq += e
            ineq += i
        return eq, ineq


class HierarchyAssembly:
    """All levels of a hierarchy, built once from the scenario and refilled every tick."""

    def __init__(self, level_configs, layout, robot, foot_is_left, gravity=9.81):
        if not level_configs:
            raise ScenarioError("controller.levels is empty: a hierarchy needs at least one level")
        self.layout = layout
        self.levels = []
        for k, level_config in enumerate(level_configs):
            name = level_config.name or f"level {k + 1}"
            if not level_config.tasks:
                raise ScenarioError(f"controller.levels[{k}] ({name!r}) has no tasks")
            task_list = []
            for j, task_config in enumerate(level_config.tasks):
                try:
                    task_list.append(make_task(task_config, layout, robot, foot_is_left,
                                               gravity))
                except ScenarioError as error:
                    raise ScenarioError(
                        f"controller.levels[{k}].tasks[{j}]: {error}") from None
            self.levels.append(AssembledLevel(name, task_list, layout.num_variables))
        # The cascade's levels, for each the index of the scenario level it belongs to and the
        # tasks whose rows it holds; every task in scenario order.
        self.cascade_levels = []
        self.cascade_owner = []
        self.cascade_tasks = []
        for k, level in enumerate(self.levels):
            self.cascade_levels += level.cascade_levels
            self.cascade_owner += [k] * len(level.cascade_levels)
            self.cascade_tasks += level.cascade_tasks
        self.tasks = [task for level in self.levels for task in level.tasks]
        self.task_levels = [k for k, level in enumerate(self.levels) for _ in level.tasks]
        # Reports name tasks by kind; where a kind occurs more than once, number them
        # (posture#1, posture#2, in scenario order) so that each line says which one.
        counts = Counter(task.kind for task in self.tasks)
        seen = Counter()
        for task in self.tasks:
            if counts[task.kind] > 1 and task.name == task.kind:  # (a custom name stays)
                seen[task.kind] += 1
                task.name = f"{task.kind}#{seen[task.kind]}"

    def write(self, inputs) -> None:
        for level in self.levels:
            for task in level.tasks:
                task.write(inputs)

    def find_tasks(self, kind):
        return [t for level in self.levels for t in level.tasks if t.kind == kind]
