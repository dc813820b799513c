"""Contact forces inside linearised friction cones (a 4-sided pyramid per foot).

In the sole frame S: ``f_x - mu f_z <= 0``, ``-f_x - mu f_z <= 0``, and the same for f_y. Their sum
implies ``f_z >= 0``. `inner` scales mu by 1/sqrt(2) so the pyramid lies inside the cone. The rows
are divided by the robot's weight so that they are of unit scale.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import Task
from drake_hid.tasks.surface import check_frame


@dataclass
class Friction:
    """Scenario entry for the friction pyramids.

    Attributes:
        coefficient: Static friction coefficient mu the controller assumes, > 0.
        inner: Whether to inscribe the pyramid in the cone (mu / sqrt(2) per axis).
    """

    coefficient: float = 0.8
    inner: bool = False
    weight: float = 1.0
    # `sole`: rows in the measured sole frame; `ground`: in the contact-surface frame (the
    # nominal sole normal, the measured heading; tasks/surface.py).
    frame: str = "sole"


class FrictionTask(Task):
    kind = "friction"

    def __init__(self, config, layout, weight_force=1.0, name=""):
        super().__init__(config, layout, name)
        self._scale = self.weight / weight_force
        if not np.isfinite(config.coefficient) or config.coefficient <= 0:
            raise ScenarioError(
                f"task {self.name!r}: coefficient must be > 0, got {config.coefficient}")
        self._ground = check_frame(self.name, config.frame)
        self.mu = config.coefficient / (np.sqrt(2.0) if config.inner else 1.0)
        self.num_ineq = 4 * layout.num_feet
        mu = self.mu
        # Coefficients on the sole-frame force [f_x, f_y, f_z].
        self._rows = np.array([[1.0, 0, -mu], [-1.0, 0, -mu], [0, 1.0, -mu], [0, -1.0, -mu]])

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        A[:] = 0.0
        a[:] = 0.0
        self._scaled_rows = self._scale * self._rows
        self._blocks = []
        for i in range(self.layout.num_feet):
            force = self.layout.wrench(i)
            self._blocks.append(A[4 * i:4 * i + 4, force.start + 3:force.stop])

    def write(self, inputs):
        # Only each foot's force columns change; the rest stays zero from bind.
        for i, (foot, block) in enumerate(zip(inputs.robot.feet, self._blocks)):
            R_WS = inputs.surface_rotation(i) if self._ground else foot.R_WS
            np.matmul(self._scaled_rows, R_WS.T, out=block)
