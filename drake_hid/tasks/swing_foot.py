"""Swing-foot PD: a foot out of contact follows its pose reference (6 rows per swing foot).

``J qdd + Jdot v = [kp_rot e_R - kd_rot omega; a_des + kp (p_des - p) + kd (v_des - v)]`` where
p_des is the foot's nominal sole position plus the reference offset and the orientation goal is the
nominal (flat) sole orientation. Stance feet formulate no rows.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.geometry.orientation import rotation_error
from drake_hid.tasks.base import Task


@dataclass
class SwingFoot:
    """Scenario entry for the swing-foot PD task.

    Attributes:
        kp: Position and orientation gain [1/s^2]. kd: velocity gain [1/s].
    """

    kp: float = 100.0
    kd: float = 20.0
    weight: float = 1.0


class SwingFootTask(Task):
    kind = "swing_foot"

    def __init__(self, config, layout, name=""):
        super().__init__(config, layout, name)
        self.num_eq = 6 * layout.num_feet
        self._acceleration = np.zeros(6)

    def write(self, inputs):
        refs, nv, w, c = inputs.references, self.layout.nv, self.weight, self.config
        self.B[:] = 0.0
        self.b[:] = 0.0
        acc = self._acceleration
        for i, foot in enumerate(inputs.robot.feet):
            if inputs.in_contact[i]:
                continue
            p_des = inputs.nominal_sole_positions[i] + refs.foot_offset[i]
            acc[:3] = (c.kp * rotation_error(inputs.nominal_sole_rotations[i], foot.R_WS)
                       - c.kd * foot.V_WS[:3])
            acc[3:] = (refs.foot_acceleration[i] + c.kp * (p_des - foot.p_WS)
                       + c.kd * (refs.foot_velocity[i] - foot.V_WS[3:]))
            rows = slice(6 * i, 6 * i + 6)
            self.B[rows, :nv] = w * foot.J
            self.b[rows] = w * (foot.Jdot_v - acc)

    def active_rows(self, in_contact):
        return 6 * int(len(in_contact) - sum(in_contact)), 0
