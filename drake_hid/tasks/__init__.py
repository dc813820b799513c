"""The task library: each scenario entry (a dataclass) and the task that writes its rows."""

from drake_hid.tasks.base import ReferenceLayout, References, Task, TaskInputs, VariableLayout
from drake_hid.tasks.center_of_mass import CenterOfMass, CenterOfMassTask
from drake_hid.tasks.center_of_pressure import (
    CenterOfPressure, CenterOfPressureTask, support_rectangle)
from drake_hid.tasks.contact import Contact, ContactTask
from drake_hid.tasks.equations_of_motion import EquationsOfMotion, EquationsOfMotionTask
from drake_hid.tasks.force_regularizer import ForceRegularizer, ForceRegularizerTask
from drake_hid.tasks.friction import Friction, FrictionTask
from drake_hid.tasks.hand_position import HandPosition, HandPositionTask
from drake_hid.tasks.joint_acceleration_limits import (
    JointAccelerationLimits, JointAccelerationLimitsTask)
from drake_hid.tasks.momentum import Momentum, MomentumTask
from drake_hid.tasks.newton_euler import NewtonEuler, NewtonEulerTask
from drake_hid.tasks.posture import Posture, PostureTask
from drake_hid.tasks.swing_foot import SwingFoot, SwingFootTask
from drake_hid.tasks.torque_limits import TorqueLimits, TorqueLimitsTask

__all__ = [
    "CenterOfMass", "CenterOfMassTask", "CenterOfPressure", "CenterOfPressureTask", "Contact",
    "ContactTask", "EquationsOfMotion", "EquationsOfMotionTask", "ForceRegularizer",
    "ForceRegularizerTask", "Friction", "FrictionTask", "HandPosition", "HandPositionTask",
    "JointAccelerationLimits", "JointAccelerationLimitsTask", "Momentum", "MomentumTask",
    "NewtonEuler", "NewtonEulerTask", "Posture", "PostureTask", "ReferenceLayout", "References", "SwingFoot",
    "SwingFootTask", "Task", "TaskInputs", "TorqueLimits", "TorqueLimitsTask", "VariableLayout",
    "support_rectangle",
]
