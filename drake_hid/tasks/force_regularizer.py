"""Contact-force regulariser: each stance foot's wrench near a desired share of the weight.

``lambda_i - lambda_i,des = 0`` (6 rows per stance foot), with lambda_i,des a vertical force of
``share_i m g`` and no torque; the shares come from the references (normalised over the stance
feet), so ramping one foot's share to zero unloads it before lift-off.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.tasks.base import Task


@dataclass
class ForceRegularizer:
    """Scenario entry for the contact-force regulariser.

    Attributes:
        torque_weight: Extra factor on the three torque rows (relative to the force rows).
    """

    torque_weight: float = 1.0
    weight: float = 1e-2


class ForceRegularizerTask(Task):
    kind = "force_regularizer"

    def __init__(self, config, layout, gravity=9.81, name=""):
        super().__init__(config, layout, name)
        self.num_eq = 6 * layout.num_feet
        self.gravity = gravity
        self._row_weights = np.array([config.torque_weight] * 3 + [1.0] * 3) * self.weight

    def write(self, inputs):
        refs = inputs.references
        self.B[:] = 0.0
        self.b[:] = 0.0
        shares = np.where(inputs.in_contact, np.maximum(refs.force_share, 0.0), 0.0)
        total = shares.sum()
        if total > 0:
            shares = shares / total
        weight_force = inputs.robot.mass * self.gravity
        rw = self._row_weights
        for i in range(self.layout.num_feet):
            if not inputs.in_contact[i]:
                continue
            rows = slice(6 * i, 6 * i + 6)
            cols = self.layout.wrench(i)
            self.B[rows, cols] = np.diag(rw)
            self.b[6 * i + 5] = -rw[5] * shares[i] * weight_force

    def active_rows(self, in_contact):
        return 6 * int(sum(in_contact)), 0
