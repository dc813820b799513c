"""Contact constraints: a stance foot does not accelerate, ``J qdd + Jdot v = 0`` (6 rows each).

An optional damping term ``- damping * J v`` removes the drift that numerical integration leaves
in a foot that should be still. Swing feet formulate no rows (their rows stay zero).
"""

from dataclasses import dataclass

from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import contact_rows


@dataclass
class Contact:
    """Scenario entry for the contact constraints.

    Attributes:
        damping: Gain on the foot's measured spatial velocity [1/s]; 0 for the plain constraint.
    """

    damping: float = 0.0
    # Kept exactly: solved before the rest of its level (see hierarchy.AssembledLevel).
    hard: bool = True
    weight: float = 1.0


class ContactTask(Task):

    @property
    def hard(self):
        return self.config.hard

    kind = "contact"

    def __init__(self, config, layout, name=""):
        super().__init__(config, layout, name)
        self.num_eq = 6 * layout.num_feet

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        # Each foot's six rows, as views kept for the ticks.
        self._row_blocks = [(B[6 * i:6 * i + 6], b[6 * i:6 * i + 6])
                            for i in range(self.layout.num_feet)]

    def write(self, inputs):
        w, d = self.weight, self.config.damping
        for foot, active, (B, b) in zip(inputs.robot.feet, inputs.in_contact.tolist(),
                                        self._row_blocks):
            contact_rows(foot.J, foot.Jdot_v, foot.V_WS, w, d, active, B, b)

    def active_rows(self, in_contact):
        return 6 * int(sum(in_contact)), 0
