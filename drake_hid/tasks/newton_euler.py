"""Newton-Euler rows: the floating base's six rows of the equations of motion.

With torques substituted out, the unactuated rows of ``M qdd + h = S^T tau + Jc^T lambda`` are
``M_b qdd + h_b - Jc_b^T lambda = 0`` (the first six rows): the contact wrenches must produce the
momentum change the accelerations imply. Without the substitution these are the same rows (the
actuators act on no base row), written on the qdd and lambda columns of ``[qdd; tau; lambda]``.
"""

from dataclasses import dataclass

from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import newton_euler_rows


@dataclass
class NewtonEuler:
    """Scenario entry for the Newton-Euler rows (no parameters)."""

    # Kept exactly: solved before the rest of its level (see hierarchy.AssembledLevel).
    hard: bool = True
    weight: float = 1.0


class NewtonEulerTask(Task):

    @property
    def hard(self):
        return self.config.hard

    kind = "newton_euler"
    num_eq = 6

    def write(self, inputs):
        # Without the substitution the tau columns stay zero: tau has no base rows.
        robot = inputs.robot
        newton_euler_rows(robot.M, robot.h, inputs.Jc_T, self.weight,
                          self.layout.wrenches.start, self.B, self.b)
