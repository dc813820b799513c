"""Contact forces inside linearised friction cones (a 4-sided pyramid per foot).

In the sole frame S: ``f_x - mu f_z <= 0``, ``-f_x - mu f_z <= 0``, and the same for f_y. Their sum
implies ``f_z >= 0``. `inner` scales mu by 1/sqrt(2) so the pyramid lies inside the cone. The rows
are divided by the robot's weight so that they are of unit scale.

Optionally (`torsion_lever_m` > 0, not in the seed's table) two more rows per foot bound the yaw
moment by torsional friction, ``|n_z| <= mu r f_z`` with r the lever (a conservative r is the
sole's smallest half-size: the mean distance of a patch's pressure from its CoP is at least
that); divided by the weight times r. Without them nothing but the force regulariser prices a
foot's yaw moment, and once the CoP saturates the motion level may plan more than the contact
can carry (the feet spin).
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.geometry.surface import check_frame
from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import rotated_rows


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
    # Lever r of the torsional-friction rows |n_z| <= mu r f_z [m]; 0 = no such rows (the
    # seed's 4 rows per foot).
    torsion_lever_m: float = 0.0
    # `sole`: rows in the measured sole frame; `ground`: in the contact-surface frame (the
    # nominal sole normal, the measured heading; geometry/surface.py).
    frame: str = "sole"


def pyramid_coefficient(config: Friction) -> float:
    """The friction coefficient of the pyramid's sides: `coefficient`, divided by sqrt(2) when
    `inner` inscribes the pyramid in the cone."""
    return config.coefficient / (np.sqrt(2.0) if config.inner else 1.0)


class FrictionTask(Task):
    kind = "friction"

    def __init__(self, config, layout, weight_force=1.0, name=""):
        super().__init__(config, layout, name)
        self._scale = self.weight / weight_force
        if not np.isfinite(config.coefficient) or config.coefficient <= 0:
            raise ScenarioError(
                f"task {self.name!r}: coefficient must be > 0, got {config.coefficient}")
        self._ground = check_frame(self.name, config.frame)
        self.mu = pyramid_coefficient(config)
        lever = config.torsion_lever_m
        if not np.isfinite(lever) or lever < 0:
            raise ScenarioError(
                f"task {self.name!r}: torsion_lever_m must be a finite number >= 0, got {lever}")
        self._torsion = lever > 0
        self.rows_per_foot = 6 if self._torsion else 4
        self.num_ineq = self.rows_per_foot * layout.num_feet
        mu = self.mu
        # Coefficients on the sole-frame force [f_x, f_y, f_z].
        self._rows = np.array([[1.0, 0, -mu], [-1.0, 0, -mu], [0, 1.0, -mu], [0, -1.0, -mu]])
        # Torsion rows +-n_z / r - mu f_z: coefficients on the sole-frame torque and force.
        self._torsion_rows = None
        if self._torsion:
            self._torsion_rows = (np.array([[0, 0, 1.0], [0, 0, -1.0]]) / lever,
                                  np.array([[0, 0, -mu], [0, 0, -mu]]))

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        A[:] = 0.0
        a[:] = 0.0
        self._scaled_rows = self._scale * self._rows
        if self._torsion:
            self._scaled_torsion = tuple(self._scale * rows for rows in self._torsion_rows)
        self._blocks = []
        self._torsion_blocks = []
        k = self.rows_per_foot
        for i in range(self.layout.num_feet):
            wrench = self.layout.wrench(i)
            self._blocks.append(A[k * i:k * i + 4, wrench.start + 3:wrench.stop])
            if self._torsion:
                self._torsion_blocks.append(A[k * i + 4:k * i + 6, wrench])

    def write(self, inputs):
        # Only each foot's force (and, with torsion rows, torque) columns change; the rest stays
        # zero from bind.
        for i, (foot, block) in enumerate(zip(inputs.robot.feet, self._blocks)):
            R_WS = inputs.surface_rotation(i) if self._ground else foot.R_WS
            rotated_rows(self._scaled_rows, R_WS, block)
            if self._torsion:
                torsion = self._torsion_blocks[i]
                rotated_rows(self._scaled_torsion[0], R_WS, torsion[:, :3])
                rotated_rows(self._scaled_torsion[1], R_WS, torsion[:, 3:])
