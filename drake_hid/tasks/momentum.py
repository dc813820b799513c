"""Momentum PD (Orin & Goswami 2008): the centroidal momentum follows a PD law.

``A_G qdd + Adot_G v = mdot_ref`` with, for the linear part,
``l_dot_ref = P m (x_des - x) + D_l (m xd_des - l) + m xdd_des`` (plus, when its gain is set, an
integral term ``I m int(x_des - x) dt`` whose state the controller keeps in its Context) and, for
the angular part about the CoM, ``k_dot_ref = -D_k k`` (6 rows, angular first as in Drake).

With ``feedback: lqr`` the linear gains P and D are not taken from the scenario but computed once
by an LQR (`pydrake.systems.controllers.LinearQuadraticRegulator`) on the double integrator of
each CoM axis, state ``[x - x_des; xd - xd_des]``, input ``xdd - xdd_des = l_dot / m - xdd_des``:
``u = -[k_p, k_d] e`` is the PD law above with ``P = k_p`` and ``D = k_d``.
"""

from dataclasses import dataclass, field
from typing import List

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import Task, check_gains
from drake_hid.tasks.kernels import momentum_rows

FEEDBACK_LAWS = ("pd", "lqr")


@dataclass
class Momentum:
    """Scenario entry for the momentum PD task. Gains from the robot's configuration.

    Attributes:
        position_gain: P on the CoM position error, per axis x, y, z [1/s^2].
        linear_damping: D on the linear momentum error, per axis [1/s].
        angular_damping: D on the angular momentum about the CoM, per axis [1/s].
        feedback: `pd` (position_gain, linear_damping as given) or `lqr` (gains from an LQR on
            the CoM double integrator of each axis, with the costs below).
        lqr_position_cost: LQR state cost on the CoM position error per axis [1/m^2]. The
            defaults follow Bryson's rule: 2 cm, 0.2 m/s and, horizontally, the 0.73 m/s^2 a CoP
            5 cm off the CoM allows at 0.67 m height (g 0.05 / 0.67); vertically 1 m/s^2.
        lqr_velocity_cost: LQR state cost on the CoM velocity error per axis [s^2/m^2].
        lqr_input_cost: LQR cost on the CoM acceleration per axis [s^4/m^2].
        angular_weight: Extra factor on the three angular rows (relative to the linear rows):
            below 1 the level gives up angular momentum first when the CoP saturates, so the
            hips may swing to keep the linear momentum (the hip strategy).
        position_integral_gain: I on the integral of the CoM position error, per axis
            [1/s^3]: ``l_dot_ref += I m int(x_des - x) dt``, which removes the steady error a
            model error leaves (a heavier robot sinks under the PD alone). 0 turns it off; for
            stability with the PD gains, I < P D per axis.
        integral_window_m: The error is integrated only while its norm is below this [m]:
            a push's excursion does not wind the integral up.
        integral_limit_m_s2: The integral term's largest CoM acceleration per axis [m/s^2]
            (anti-windup: the integral is clamped to this / I).
    """

    position_gain: List[float] = field(default_factory=lambda: [20.0, 20.0, 40.0])
    linear_damping: List[float] = field(default_factory=lambda: [8.0, 8.0, 12.0])
    angular_damping: List[float] = field(default_factory=lambda: [8.0, 8.0, 8.0])
    feedback: str = "pd"
    lqr_position_cost: List[float] = field(default_factory=lambda: [2500.0, 2500.0, 2500.0])
    lqr_velocity_cost: List[float] = field(default_factory=lambda: [25.0, 25.0, 25.0])
    lqr_input_cost: List[float] = field(default_factory=lambda: [1.9, 1.9, 1.0])
    angular_weight: float = 1.0
    position_integral_gain: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    integral_window_m: float = 0.02
    integral_limit_m_s2: float = 2.0
    weight: float = 1.0


def lqr_gains(position_cost, velocity_cost, input_cost):
    """Per-axis (k_p, k_d) of the LQR on the double integrator ``e_dd = u``, arrays of shape (3,)."""
    from pydrake.systems.controllers import LinearQuadraticRegulator

    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    kp, kd = np.zeros(3), np.zeros(3)
    for j in range(3):
        K, _ = LinearQuadraticRegulator(A, B, np.diag([position_cost[j], velocity_cost[j]]),
                                        np.array([[input_cost[j]]]))
        kp[j], kd[j] = K[0, 0], K[0, 1]
    return kp, kd


class MomentumTask(Task):
    kind = "momentum"
    num_eq = 6

    def __init__(self, config, layout, name=""):
        super().__init__(config, layout, name)
        self.kp = check_gains(self.name, "position_gain", config.position_gain, 3)
        self.kd_linear = check_gains(self.name, "linear_damping", config.linear_damping, 3)
        self.kd_angular = check_gains(self.name, "angular_damping", config.angular_damping, 3)
        if config.feedback not in FEEDBACK_LAWS:
            raise ScenarioError(
                f"task {self.name!r}: feedback must be one of {list(FEEDBACK_LAWS)}, "
                f"got {config.feedback!r}")
        if config.feedback == "lqr":
            position = check_gains(self.name, "lqr_position_cost", config.lqr_position_cost, 3)
            velocity = check_gains(self.name, "lqr_velocity_cost", config.lqr_velocity_cost, 3)
            effort = check_gains(self.name, "lqr_input_cost", config.lqr_input_cost, 3)
            if np.any(position <= 0) or np.any(effort <= 0):
                raise ScenarioError(
                    f"task {self.name!r}: lqr_position_cost and lqr_input_cost must be > 0, got "
                    f"{config.lqr_position_cost} and {config.lqr_input_cost}")
            self.kp, self.kd_linear = lqr_gains(position, velocity, effort)
        self.ki = check_gains(self.name, "position_integral_gain", config.position_integral_gain, 3)
        if np.any(self.ki >= self.kp * self.kd_linear):
            raise ScenarioError(
                f"task {self.name!r}: position_integral_gain {config.position_integral_gain} must "
                f"be below position gain x linear damping ({[float(g) for g in self.kp * self.kd_linear]}) per "
                f"axis, or the CoM loop is unstable")
        # The integral's clamp per axis [m s] (inf where the gain is 0: nothing to clamp).
        with np.errstate(divide="ignore"):
            self.integral_bound = np.where(self.ki > 0, config.integral_limit_m_s2 / self.ki,
                                           np.inf)
        self.negative_integral_bound = -self.integral_bound
        self.integrates = bool(np.any(self.ki > 0))
        self.mdot_ref = np.zeros(6)

    def write(self, inputs):
        robot, refs = inputs.robot, inputs.references
        momentum_rows(robot.A_G, robot.Adot_G_v, robot.momentum, robot.p_WCcm,
                      refs.com_position, refs.com_velocity, refs.com_acceleration,
                      inputs.com_error_integral, self.kp, self.kd_linear, self.kd_angular,
                      self.ki, self.integrates, robot.mass, self.weight,
                      float(self.config.angular_weight), self.B, self.b, self.mdot_ref)
