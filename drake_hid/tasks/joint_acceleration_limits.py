"""Joint acceleration limits that keep each joint off its position limits (a smooth barrier).

``-gain tanh(q - q_min') <= qdd <= -gain tanh(q - q_max')`` with ``q_min' = q_min + padding`` and
``q_max' = q_max - padding`` (REFERENCE section 3): far from a limit the bound is about +-gain; at
the padded limit the joint may not accelerate further towards it. The rows are divided by the
gain so that they are of unit scale.
"""

from dataclasses import dataclass

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import Task
from drake_hid.tasks.kernels import acceleration_limit_offsets


@dataclass
class JointAccelerationLimits:
    """Scenario entry for the joint acceleration limits.

    Attributes:
        gain: Largest acceleration bound far from the limits [rad/s^2].
        padding_rad: Distance inside the position limits where the barrier sits [rad].
    """

    gain: float = 50.0
    padding_rad: float = 0.02
    weight: float = 1.0


class JointAccelerationLimitsTask(Task):
    kind = "joint_acceleration_limits"

    def __init__(self, config, layout, robot, name=""):
        super().__init__(config, layout, name)
        if config.gain <= 0 or config.padding_rad < 0:
            raise ScenarioError(
                f"task {self.name!r}: gain must be > 0 and padding_rad >= 0, got "
                f"gain={config.gain}, padding_rad={config.padding_rad}")
        self.q_index = robot.actuated_q
        self.v_index = robot.actuated_v
        self.lower = robot.position_lower + config.padding_rad
        self.upper = robot.position_upper - config.padding_rad
        n = len(self.v_index)
        self.num_ineq = 2 * n
        self._n = n

    def bind(self, B, b, A, a):
        super().bind(B, b, A, a)
        n, w = self._n, self.weight / self.config.gain
        A[:] = 0.0
        A[np.arange(n), self.v_index] = w
        A[n + np.arange(n), self.v_index] = -w

    def write(self, inputs):
        # (qdd - upper_bound) / gain <= 0 and (lower_bound - qdd) / gain <= 0.
        acceleration_limit_offsets(inputs.robot.q, self.q_index, self.upper, self.lower,
                                   self.weight, self.a)
