"""Torque limits on the substituted torques tau = S (M qdd + h - Jc^T lambda).

Rows: ``(tau - tau_max) / tau_max <= 0`` and ``(-tau - tau_max) / tau_max <= 0`` (2 per actuated
joint), with tau_max the actuators' effort limits scaled by `fraction`. Each row is divided by its
limit so that every row is of unit scale and a slack reads as a fraction of the limit.
Without the substitution (tau in y) the rows are bounds on the tau columns, constant and written
once in `bind`.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import torque_limit_rows


@dataclass
class TorqueLimits:
    """Scenario entry for the torque limits.

    Attributes:
        fraction: Share of each actuator's effort limit the controller may use, in (0, 1].
    """

    fraction: float = 1.0
    weight: float = 1.0


class TorqueLimitsTask(Task):
    kind = "torque_limits"

    def __init__(self, config, layout, robot, name=""):
        super().__init__(config, layout, name)
        if not 0 < config.fraction <= 1:
            raise ScenarioError(
                f"task {self.name!r}: fraction must be in (0, 1], got {config.fraction}")
        self.rows = robot.actuated_v
        self.limits = robot.torque_limits * config.fraction
        self.num_ineq = 2 * len(self.rows)
        self._scale = (self.weight / self.limits)[:, None]

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        if self.layout.num_torques:
            n, scale = len(self.rows), self._scale[:, 0]
            A[:] = 0.0
            A[np.arange(n), self.layout.torques.start + np.arange(n)] = scale
            A[n + np.arange(n), self.layout.torques.start + np.arange(n)] = -scale
            a[:] = -self.weight

    def write(self, inputs):
        if self.layout.num_torques:
            return
        robot = inputs.robot
        torque_limit_rows(robot.M, robot.h, inputs.Jc_T, self.rows, self._scale[:, 0],
                          self.weight, self.layout.wrenches.start, self.A, self.a)
