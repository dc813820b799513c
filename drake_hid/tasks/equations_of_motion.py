"""Equations of motion as rows, for the decision vector without the torque substitution.

``M qdd + h - S^T tau - Jc^T lambda = 0`` over ``y = [qdd; tau; lambda]`` (nv rows: the six
floating-base rows, where S^T tau is zero, then one row per joint). The seed's table counts this
level as n rows for its n-DoF robot; with the floating base it is n + 6 = nv rows here, of which
the first six are the Newton-Euler rows. Only meaningful when the controller keeps tau in y
(``substitute_torques: false``); with the substitution the joint rows define tau and vanish.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import Task


@dataclass
class EquationsOfMotion:
    """Scenario entry for the equations-of-motion rows (no parameters)."""

    # Kept exactly: solved before the rest of its level (see hierarchy.AssembledLevel).
    hard: bool = True
    weight: float = 1.0


class EquationsOfMotionTask(Task):

    @property
    def hard(self):
        return self.config.hard

    kind = "equations_of_motion"

    def __init__(self, config, layout, robot, name=""):
        super().__init__(config, layout, name)
        if layout.num_torques == 0:
            raise ScenarioError(
                f"task {self.name!r}: !EquationsOfMotion needs tau in the decision vector; set "
                f"controller.substitute_torques: false")
        self.actuated_v = robot.actuated_v
        self.num_eq = layout.nv

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        # -S^T: actuator k acts on velocity row actuated_v[k]; constant.
        B[:] = 0.0
        n = len(self.actuated_v)
        B[self.actuated_v, self.layout.torques.start + np.arange(n)] = -self.weight

    def write(self, inputs):
        robot, nv, w = inputs.robot, self.layout.nv, self.weight
        if w == 1.0:
            self.B[:, :nv] = robot.M
            self.B[:, self.layout.wrenches] = -inputs.Jc_T
            self.b[:] = robot.h
        else:
            self.B[:, :nv] = w * robot.M
            self.B[:, self.layout.wrenches] = -w * inputs.Jc_T
            self.b[:] = w * robot.h
