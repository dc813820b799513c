"""Each foot's summed contact force, from the simulated plant's contact results."""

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
        # body index (int) -> where the foot's force starts in the output
        self._slot = {int(index): 3 * k for k, index in enumerate(self._feet)}
        self._input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("foot_forces", 3 * len(self._feet), self._calc,
                                     prerequisites_of_calc={self._input.ticket()})

    def _calc(self, context, output):
        results = self._input.Eval(context)
        # Sums on Python floats, in the pairs' order: the same additions as on 3-vectors
        # (x + (-f) is x - f exactly), without numpy's per-call cost on 3 entries.
        sums = [0.0] * (3 * len(self._feet))
        slot = self._slot
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            # contact_force() acts on body B; body A receives its opposite.
            foot_b, foot_a = slot.get(int(info.bodyB_index())), slot.get(int(info.bodyA_index()))
            if foot_b is None and foot_a is None:
                continue
            fx, fy, fz = info.contact_force().tolist()
            if foot_b is not None:
                sums[foot_b] += fx
                sums[foot_b + 1] += fy
                sums[foot_b + 2] += fz
            if foot_a is not None:
                sums[foot_a] -= fx
                sums[foot_a + 1] -= fy
                sums[foot_a + 2] -= fz
        output.SetFromVector(sums)
