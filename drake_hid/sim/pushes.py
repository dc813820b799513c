"""External pushes on named bodies, as a source of ExternallyAppliedSpatialForce lists."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from drake_hid.errors import ScenarioError


class PushSource(LeafSystem):
    """Outputs the pushes acting at the context's time.

    Output port `spatial_forces`: list of ExternallyAppliedSpatialForce, for the plant's
    `applied_spatial_force` input.

    Args:
        plant: The simulated plant (finalized), to resolve body names.
        pushes: The scenario's `Push` list.
        robot: The robot's model instance (its bodies are the ones a push may name).
    """

    def __init__(self, plant, pushes, robot):
        super().__init__()
        self._pushes = []
        for k, push in enumerate(pushes):
            # Only the robot's bodies: "world" (or a body of another model) exists in the
            # plant but a push on it would do nothing.
            if not plant.HasBodyNamed(push.body, robot):
                bodies = sorted({plant.get_body(i).name() for i in plant.GetBodyIndices(robot)})
                raise ScenarioError(
                    f"pushes[{k}].body: no body of the robot named {push.body!r}; "
                    f"valid bodies: {bodies}")
            body = plant.GetBodyByName(push.body, robot)
            applied = ExternallyAppliedSpatialForce()
            applied.body_index = body.index()
            applied.p_BoBq_B = np.asarray(push.p_BoBq_B, dtype=float)
            applied.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(push.force_W, dtype=float))
            self._pushes.append((push.start_s, push.start_s + push.duration_s, applied))
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc)

    def _calc(self, context, output):
        t = context.get_time()
        output.set_value([applied for start, end, applied in self._pushes if start <= t < end])
