"""6-axis force/torque sensor between a foot and its sole plate."""


from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import LeafSystem

from drake_hid.errors import ModelError
from drake_hid.geometry.kernels import all_finite
from drake_hid.sensors._common import (
    SeededNoise, as_vector, check_finite, check_nonnegative, check_period)
from drake_hid.sensors.filters import FilteredReading


@dataclass
class ForceTorqueSensorConfig:
    """One foot's F/T sensor. Wrench order [torque (3); force (3)]."""

    # Standard deviation of the force noise [N] [est].
    force_noise_std: float = 1.0
    # Standard deviation of the torque noise [N m] [est].
    torque_noise_std: float = 0.05
    # Constant bias [torque (3); force (3)] [N m; N]: empty = none [est].
    bias: List[float] = field(default_factory=list)
    # Cut-off of the 2nd-order Butterworth on the reading [Hz]; 0 = off [est, as the load cells].
    filter_frequency: float = 50.0
    # Sample period [s].
    update_period: float = 1e-3
    # Seed of the noise.
    seed: int = 2

    def validate(self, where: str = "sensors.force_torque") -> None:
        check_period(self, where)
        check_nonnegative(self, ["force_noise_std", "torque_noise_std", "filter_frequency"],
                          where)


class ForceTorqueSensor(LeafSystem):
    """Reads the reaction wrench of the weld joint that attaches a sole plate to its foot.

    The reading is the wrench the sole-plate side exerts on the foot side through the sensor,
    about the sensor frame's origin, expressed in the sensor frame: in stance that is the
    ground's contact wrench on the plate, moved to the sensor, minus the plate's weight (and
    inertial forces) between the ground and the sensor. Plant reaction forces are sampled: the
    value of the last plant step.

    Input ports:
        reaction_forces: plant.get_reaction_forces_output_port() (abstract, SpatialForce per
            joint).
    Output ports:
        wrench: [torque (3); force (3)] [N m; N] in the sensor frame, size 6.
    """

    def __init__(self, plant, joint_name: str = "l_ft_sensor_joint",
                 sensor_frame_name: str | None = None,
                 config: ForceTorqueSensorConfig = ForceTorqueSensorConfig()):
        """
        Args:
            plant: the finalized MultibodyPlant.
            joint_name: the weld joint between foot (parent) and sole plate (child).
            sensor_frame_name: frame of the reading, fixed on the joint's child body
                (default: the joint's child frame Jc; the model's "l_ft_sensor" coincides).
            config: noise, bias, filter.
        """
        super().__init__()
        config.validate()
        self.config = config
        if not plant.HasJointNamed(joint_name):
            raise ModelError(f"the plant has no joint named {joint_name!r} for the F/T sensor")
        joint = plant.GetJointByName(joint_name)
        self.joint_name = joint_name
        # The reaction forces vector has num_joints() entries in joint ordinal order: with
        # removed joints (the model's torso welds) that is the position among the remaining
        # joint indices, not the JointIndex itself.
        remaining = sorted(int(i) for i in plant.GetJointIndices())
        self._joint_index = remaining.index(int(joint.index()))
        frame_jc = joint.frame_on_child()
        child = joint.child_body()
        context = plant.CreateDefaultContext()
        if sensor_frame_name is None:
            X_JcS = frame_jc.CalcPose(context, frame_jc)
        else:
            sensor_frame = plant.GetFrameByName(sensor_frame_name)
            # On the child body or on a body welded to it (the model's "l_ft_sensor" frame has
            # its own link): either way X_JcS is constant.
            welded = {b.index() for b in plant.GetBodiesWeldedTo(child)} | {child.index()}
            if sensor_frame.body().index() not in welded:
                raise ModelError(
                    f"sensor frame {sensor_frame_name!r} must be fixed on {child.name()!r}, the "
                    f"child body of {joint_name!r}, or on a body welded to it")
            X_JcS = sensor_frame.CalcPose(context, frame_jc)
        self._p_JcS_Jc = X_JcS.translation()
        self._R_SJc = X_JcS.rotation().inverse()
        self._bias = as_vector(config.bias, 6, "sensors.force_torque.bias")
        self._std = np.array([config.torque_noise_std] * 3 + [config.force_noise_std] * 3)
        self.noise = SeededNoise(self, config.seed)
        # The reading as one matrix on the joint's reaction [torque; force] F_CJc_Jc: the
        # wrench on the foot is its negative, shifted to S (torque - p_JcS x force) and
        # expressed in S.
        R = self._R_SJc.matrix()
        px, py, pz = self._p_JcS_Jc
        skew = np.array([[0.0, -pz, py], [pz, 0.0, -px], [-py, px, 0.0]])
        self._reading_matrix = np.zeros((6, 6))
        self._reading_matrix[:3, :3] = -R
        self._reading_matrix[:3, 3:] = R @ skew
        self._reading_matrix[3:, 3:] = -R
        self._filtered = FilteredReading(self, 6, config.filter_frequency, config.update_period)
        self._input = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()]))
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)
        self.DeclareStateOutputPort("wrench", self._filtered.reading)

    def TrueWrench(self, reaction_forces) -> np.ndarray:
        """The noise-free reading [torque; force] in the sensor frame from the reaction forces."""
        # Wrench on the foot (parent side) = minus that on the child; move to S, express in S.
        return self._reading_matrix @ reaction_forces[self._joint_index].get_coeffs()

    def _true(self, context):
        wrench = self.TrueWrench(self._input.Eval(context))
        if not all_finite(wrench):
            check_finite(f"ForceTorqueSensor({self.joint_name})", wrench, context.get_time())
        return wrench

    def _initialize(self, context, discrete_state):
        self.noise.reset(context)
        self._filtered.initialize(discrete_state, self._true(context) + self._bias)

    def _update(self, context, discrete_state):
        raw = self._true(context) + self._bias + self.noise.normal(context, self._std, 6)
        self._filtered.update(context, discrete_state, raw)
