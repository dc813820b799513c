"""Hand reaching: each listed hand frame's position follows its reference (3 rows per hand).

``J_H qdd + Jdot_H v = a_ref + kp (p_nom + offset - p) + kd (v_ref - v)`` with J_H the
translational Jacobian of the hand frame's origin (in World), p_nom its position in the initial
state and offset, v_ref, a_ref the references' hand entries (keyframes `left_hand_offset_m`,
`right_hand_offset_m`). Only the position is asked for: a 4-DoF arm cannot also hold the hand's
orientation. Models without hand frames (the 14/17-DoF lower body) are refused when the task
is built.
"""

from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import Task

HAND_NAMES = ("left", "right")


@dataclass
class HandPosition:
    """Scenario entry for the hand-position (reaching) PD task.

    Attributes:
        hands: Which hands follow their references: any of "left", "right".
        kp: Position gain [1/s^2]. kd: Velocity gain [1/s].
    """

    hands: List[str] = field(default_factory=lambda: ["left", "right"])
    kp: float = 100.0
    kd: float = 20.0
    weight: float = 1.0


class HandPositionTask(Task):
    kind = "hand_position"

    def __init__(self, config, layout, robot, name=""):
        super().__init__(config, layout, name)
        hands = list(config.hands)
        if not hands or len(set(hands)) != len(hands) or any(h not in HAND_NAMES for h in hands):
            raise ScenarioError(
                f"task {self.name!r}: hands must be distinct entries of {list(HAND_NAMES)}, "
                f"got {config.hands}")
        for key in ("kp", "kd"):
            value = getattr(config, key)
            if not np.isfinite(value) or value < 0:
                raise ScenarioError(
                    f"task {self.name!r}: {key} must be a finite number >= 0, got {value}")
        plant = robot.plant
        self._index = [HAND_NAMES.index(h) for h in hands]
        self._frames = []
        for i in self._index:
            if i >= len(robot.hand_names):
                raise ScenarioError(
                    f"task {self.name!r}: the robot has no {HAND_NAMES[i]} hand frame (its "
                    f"description lists hand_frames {list(robot.hand_names)}); hand tasks need "
                    f"a model with arms (robot: {{variant: 25dof}})")
            self._frames.append(plant.GetFrameByName(robot.hand_names[i]))
        self.num_eq = 3 * len(hands)
        self._world = plant.world_frame()
        self._zero = np.zeros(3)
        self._acceleration = np.zeros(3)

    def write(self, inputs):
        robot, refs, nv, w, c = inputs.robot, inputs.references, self.layout.nv, self.weight, \
            self.config
        plant, context, world, zero = robot.plant, robot.context, self._world, self._zero
        self.B[:, nv:] = 0.0
        acc = self._acceleration
        for k, (i, frame) in enumerate(zip(self._index, self._frames)):
            J = plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, frame, zero, world, world)
            Jdot_v = plant.CalcBiasTranslationalAcceleration(
                context, JacobianWrtVariable.kV, frame, zero, world, world)[:, 0]
            p = frame.CalcPoseInWorld(context).translation()
            v = J @ robot.v
            acc[:] = (refs.hand_acceleration[i]
                      + c.kp * (inputs.nominal_hand_positions[i] + refs.hand_offset[i] - p)
                      + c.kd * (refs.hand_velocity[i] - v))
            rows = slice(3 * k, 3 * k + 3)
            self.B[rows, :nv] = w * J
            self.b[rows] = w * (Jdot_v - acc)
