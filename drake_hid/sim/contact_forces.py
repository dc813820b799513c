"""Each foot's summed contact force, from the simulated plant's contact results."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem


class FootContactForces(LeafSystem):
    """Each foot's summed contact force in World, from the plant's contact results.

    Input port `contact_results` (the plant's); output port `foot_forces`: [f_left (3);
    f_right (3)], the force of the ground on each foot [N] (point contact pairs only).
    """

    def __init__(self, plant, foot_bodies):
        super().__init__()
        self._feet = [body.index() for body in foot_bodies]
        # body index (int) -> the foot's slice of the output
        self._slot = {int(index): slice(3 * k, 3 * k + 3) for k, index in enumerate(self._feet)}
        self._input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("foot_forces", 3 * len(self._feet), self._calc,
                                     prerequisites_of_calc={self._input.ticket()})

    def _calc(self, context, output):
        results = self._input.Eval(context)
        forces = np.zeros(3 * len(self._feet))
        slot = self._slot
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            # contact_force() acts on body B; body A receives its opposite.
            foot_b, foot_a = slot.get(int(info.bodyB_index())), slot.get(int(info.bodyA_index()))
            if foot_b is None and foot_a is None:
                continue
            force = info.contact_force()
            if foot_b is not None:
                forces[foot_b] += force
            if foot_a is not None:
                forces[foot_a] += -force
        output.SetFromVector(forces)
