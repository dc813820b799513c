"""Centre of pressure inside each foot's support rectangle (4 rows per foot).

With the foot's wrench [n; f] at the sole origin rotated into the sole frame S, the CoP is
``x = -n_y / f_z``, ``y = n_x / f_z``; ``x_min <= x <= x_max`` and ``y_min <= y <= y_max`` are
linear in the wrench: ``-n_y - x_max f_z <= 0``, ``n_y + x_min f_z <= 0``,
``n_x - y_max f_z <= 0``, ``-n_x + y_min f_z <= 0``. The rows are divided by the robot's weight
times 0.1 m, so that they are of unit scale.
"""

from dataclasses import dataclass, field
from typing import List

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.geometry.surface import check_frame
from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import rotated_wrench_rows


@dataclass
class CenterOfPressure:
    """Scenario entry for the CoP rows.

    Attributes:
        x_range_m: Allowed CoP x in the sole frame [min, max], forward positive [m].
        inner_half_width_m: Allowed CoP distance towards the body's midline [m].
        outer_half_width_m: Allowed CoP distance away from the midline [m].
        shrink: Factor in (0, 1] that shrinks the rectangle about its centre.
    """

    # The rear 0.145 m of the heel-to-metatarsal length (REFERENCE section 1).
    x_range_m: List[float] = field(default_factory=lambda: [-0.065, 0.08])
    inner_half_width_m: float = 0.04
    outer_half_width_m: float = 0.06
    shrink: float = 0.8
    weight: float = 1.0
    # `sole`: rows in the measured sole frame; `ground`: in the contact-surface frame (the
    # nominal sole normal, the measured heading; geometry/surface.py).
    frame: str = "sole"


def support_rectangle(config: CenterOfPressure, foot_is_left: bool) -> np.ndarray:
    """Returns [x_min, x_max, y_min, y_max] of the (shrunk) CoP region in the sole frame."""
    x_min, x_max = config.x_range_m
    if foot_is_left:
        y_min, y_max = -config.inner_half_width_m, config.outer_half_width_m
    else:
        y_min, y_max = -config.outer_half_width_m, config.inner_half_width_m
    cx, cy = 0.5 * (x_min + x_max), 0.5 * (y_min + y_max)
    s = config.shrink
    return np.array([cx + s * (x_min - cx), cx + s * (x_max - cx),
                     cy + s * (y_min - cy), cy + s * (y_max - cy)])


class CenterOfPressureTask(Task):
    kind = "center_of_pressure"

    def __init__(self, config, layout, foot_is_left, weight_force=1.0, name=""):
        super().__init__(config, layout, name)
        self._scale = self.weight / (0.1 * weight_force)
        if len(config.x_range_m) != 2 or not config.x_range_m[0] < config.x_range_m[1]:
            raise ScenarioError(
                f"task {self.name!r}: x_range_m must be [min, max] with min < max, "
                f"got {config.x_range_m}")
        if not 0 < config.shrink <= 1:
            raise ScenarioError(f"task {self.name!r}: shrink must be in (0, 1], got {config.shrink}")
        self.rectangles = [support_rectangle(config, left) for left in foot_is_left]
        self._ground = check_frame(self.name, config.frame)
        self.num_ineq = 4 * layout.num_feet
        # Per foot, the (scaled) coefficients of the four rows on the sole-frame wrench
        # [n_x, n_y, n_z, f_x, f_y, f_z]; a tick only rotates them into World.
        self._coefficients = []
        for x_min, x_max, y_min, y_max in self.rectangles:
            rows = np.zeros((4, 6))
            rows[0, 1], rows[0, 5] = -1.0, -x_max
            rows[1, 1], rows[1, 5] = 1.0, x_min
            rows[2, 0], rows[2, 5] = 1.0, -y_max
            rows[3, 0], rows[3, 5] = -1.0, y_min
            rows *= self._scale
            self._coefficients.append((rows[:, :3].copy(), rows[:, 3:].copy()))

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        A[:] = 0.0
        a[:] = 0.0
        self._blocks = [A[4 * i:4 * i + 4, self.layout.wrench(i)]
                        for i in range(self.layout.num_feet)]

    def write(self, inputs):
        # Only the wrench columns of each foot's rows change; the rest stays zero from bind.
        for i, (foot, block, (torque_rows, force_rows)) in enumerate(zip(
                inputs.robot.feet, self._blocks, self._coefficients)):
            R_WS = inputs.surface_rotation(i) if self._ground else foot.R_WS
            rotated_wrench_rows(torque_rows, force_rows, R_WS, block)
