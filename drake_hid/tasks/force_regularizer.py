"""Contact-force regulariser: each stance foot's wrench near a desired share of the weight.

``lambda_i - lambda_i,des = 0`` (6 rows per stance foot), with lambda_i,des a vertical force of
``share_i m g`` and no torque; the shares come from the references (normalised over the stance
feet), so ramping one foot's share to zero unloads it before lift-off.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import force_share_offsets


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

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        B[:] = 0.0
        b[:] = 0.0
        self._diagonal = np.diag(self._row_weights)
        self._blocks = [B[6 * i:6 * i + 6, self.layout.wrench(i)]
                        for i in range(self.layout.num_feet)]
        self._active = [False] * self.layout.num_feet
        self._row_weights_z = float(self._row_weights[5])

    def write(self, inputs):
        in_contact = inputs.in_contact
        for i, (block, active) in enumerate(zip(self._blocks, in_contact.tolist())):
            # The rows only change when a foot's contact state does.
            if active != self._active[i]:
                block[:] = self._diagonal if active else 0.0
                self._active[i] = active
        force_share_offsets(inputs.references.force_share, in_contact, self._row_weights_z,
                            inputs.robot.mass * self.gravity, self.b)

    def active_rows(self, in_contact):
        return 6 * int(sum(in_contact)), 0
