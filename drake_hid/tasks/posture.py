"""Posture PD on every joint and on the floating base (nj + 6 rows).

Joints: ``qdd_j = kp (q_nom - q) - kd v``. Base: the angular acceleration follows a PD on the
rotation from the pelvis orientation to its nominal one, the linear acceleration a PD on the
pelvis position.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.geometry.kernels import rotation_error_into
from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import base_posture_offsets, posture_offsets


@dataclass
class Posture:
    """Scenario entry for the posture PD task.

    Attributes:
        joint_kp: Joint position gain [1/s^2]. joint_kd: joint velocity gain [1/s].
        base_kp: Pelvis position and orientation gain [1/s^2]. base_kd: its velocity gain [1/s].
        include_base: Whether to formulate the 6 floating-base rows (the seed's single-support
            table has the 14 joint rows only).
    """

    joint_kp: float = 50.0
    joint_kd: float = 14.0
    base_kp: float = 50.0
    base_kd: float = 14.0
    include_base: bool = True
    weight: float = 1.0


class PostureTask(Task):
    kind = "posture"

    def __init__(self, config, layout, robot, name=""):
        super().__init__(config, layout, name)
        self.q_index = robot.actuated_q
        self.v_index = robot.actuated_v
        n = len(self.v_index)
        self.num_eq = n + 6 if config.include_base else n
        self._n = n
        # The base's orientation error, written each tick.
        self._angular = np.zeros(3)

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        n, w = self._n, self.weight
        B[:] = 0.0
        B[np.arange(n), self.v_index] = w
        if self.config.include_base:
            B[n + np.arange(6), np.arange(6)] = w
        self._b_base = b[n:]

    def write(self, inputs):
        robot, c, n, w = inputs.robot, self.config, self._n, self.weight
        posture_offsets(robot.q, robot.v, self.q_index, self.v_index,
                        inputs.nominal_joint_positions, float(c.joint_kp), float(c.joint_kd), w,
                        self.b)
        if not c.include_base:
            return
        angular = self._angular
        rotation_error_into(inputs.nominal_base_rotation, robot.R_WB, angular)
        base_posture_offsets(angular, robot.v, inputs.nominal_base_position, robot.p_WB,
                             float(c.base_kp), float(c.base_kd), w, self._b_base)
