"""CoM PD: ``J_com qdd + Jdot_com v = xdd_des + Kp (x_des - x) + Kd (xd_des - xd)`` (3 rows).

J_com and Jdot_com v are the linear rows of A_G and Adot_G v divided by the mass.
"""

from dataclasses import dataclass, field
from typing import List

import numpy as np

from drake_hid.tasks.base import Task, check_gains
from drake_hid.tasks.kernels import center_of_mass_rows


@dataclass
class CenterOfMass:
    """Scenario entry for the CoM PD task.

    Attributes:
        kp: Position gain per axis [1/s^2].
        kd: Velocity gain per axis [1/s].
    """

    kp: List[float] = field(default_factory=lambda: [40.0, 40.0, 40.0])
    kd: List[float] = field(default_factory=lambda: [12.0, 12.0, 12.0])
    weight: float = 1.0


class CenterOfMassTask(Task):
    kind = "center_of_mass"
    num_eq = 3

    def __init__(self, config, layout, name=""):
        super().__init__(config, layout, name)
        self.kp = check_gains(self.name, "kp", config.kp, 3)
        self.kd = check_gains(self.name, "kd", config.kd, 3)
        self.acceleration_ref = np.zeros(3)

    def write(self, inputs):
        robot, refs = inputs.robot, inputs.references
        center_of_mass_rows(robot.A_G, robot.Adot_G_v, robot.p_WCcm, robot.v_WCcm,
                            refs.com_position, refs.com_velocity, refs.com_acceleration,
                            self.kp, self.kd, robot.mass, self.weight, self.B, self.b,
                            self.acceleration_ref)
