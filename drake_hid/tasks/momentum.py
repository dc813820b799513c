"""Momentum PD (Orin & Goswami 2008): the centroidal momentum follows a PD law.

``A_G qdd + Adot_G v = mdot_ref`` with, for the linear part,
``l_dot_ref = P m (x_des - x) + D_l (m xd_des - l) + m xdd_des`` and, for the angular part about
the CoM, ``k_dot_ref = -D_k k`` (6 rows, angular first as in Drake).
"""

from dataclasses import dataclass, field
from typing import List

import numpy as np

from drake_hid.tasks.base import Task, check_gains


@dataclass
class Momentum:
    """Scenario entry for the momentum PD task. Gains from the robot's configuration.

    Attributes:
        position_gain: P on the CoM position error, per axis x, y, z [1/s^2].
        linear_damping: D on the linear momentum error, per axis [1/s].
        angular_damping: D on the angular momentum about the CoM, per axis [1/s].
    """

    position_gain: List[float] = field(default_factory=lambda: [20.0, 20.0, 40.0])
    linear_damping: List[float] = field(default_factory=lambda: [8.0, 8.0, 12.0])
    angular_damping: List[float] = field(default_factory=lambda: [8.0, 8.0, 8.0])
    weight: float = 1.0


class MomentumTask(Task):
    kind = "momentum"
    num_eq = 6

    def __init__(self, config, layout, name=""):
        super().__init__(config, layout, name)
        self.kp = check_gains(self.name, "position_gain", config.position_gain, 3)
        self.kd_linear = check_gains(self.name, "linear_damping", config.linear_damping, 3)
        self.kd_angular = check_gains(self.name, "angular_damping", config.angular_damping, 3)
        self.mdot_ref = np.zeros(6)

    def write(self, inputs):
        robot, refs, nv, w = inputs.robot, inputs.references, self.layout.nv, self.weight
        m = robot.mass
        self.mdot_ref[:3] = -self.kd_angular * robot.momentum[:3]
        self.mdot_ref[3:] = (self.kp * m * (refs.com_position - robot.p_WCcm)
                             + self.kd_linear * (m * refs.com_velocity - robot.momentum[3:])
                             + m * refs.com_acceleration)
        self.B[:, :nv] = w * robot.A_G
        self.B[:, nv:] = 0.0
        self.b[:] = w * (robot.Adot_G_v - self.mdot_ref)
