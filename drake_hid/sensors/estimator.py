"""Floating-base state estimation from the robot's own sensors (the seed's "naive" estimator).

The joints come from the joint sensors (encoder position, Butterworth-filtered velocity). The
pelvis orientation and angular velocity come from the IMU (its gyro bias, estimated while the
robot stands still at the start, is removed). The pelvis position and linear velocity come from
leg kinematics: stance feet are assumed not to move, so the pelvis sits where the stance soles'
anchored positions put it, and its velocity makes the stance soles' velocities zero.
"""

import math
from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import EventStatus, LeafSystem, ValueProducer

from drake_hid.errors import ScenarioError, SignalError
from drake_hid.geometry.kernels import all_finite
from drake_hid.validation import check_number


ESTIMATOR_KINDS = ("complementary", "ekf")
# Where the estimate's joint velocities come from (`estimator.joint_velocities`).
JOINT_VELOCITY_SOURCES = ("encoders", "stance")
# The parts of the floating-base state `estimator.true_state_parts` may take from the plant.
STATE_PARTS = ("base_pose", "base_velocity", "joint_positions", "joint_velocities")


@dataclass
class EkfConfig:
    """Noise model of the invariant EKF (`estimator.kind: ekf`, drake_hid/sensors/ekf_estimator.py).

    The IMU figures are per-sample standard deviations at the estimator's period, as
    `sensors.imu` states them (its defaults are the same numbers): the filter turns them into
    continuous densities (sigma^2 dt). [cfg] = the simulated sensor's configuration, [est] = an
    engineering estimate of this project.
    """

    # Gyro white noise per sample [rad/s] [cfg: sensors.imu.gyro_noise_std].
    gyro_noise_std: float = 0.003
    # Accelerometer white noise per sample [m/s^2] [cfg: sensors.imu.accelerometer_noise_std].
    accelerometer_noise_std: float = 0.02
    # Error of the IMU's own orientation reading, per axis [rad]
    # [cfg: sensors.imu.orientation_noise_std].
    orientation_noise_std: float = 0.002
    # Fuse the IMU's orientation reading (a Microstrain-class IMU reports one). Without it the
    # yaw and the gyro's yaw bias are unobservable (leg kinematics and gravity fix roll and
    # pitch only) and drift.
    fuse_orientation: bool = True
    # Random walk of the gyro bias [rad/s/sqrt(s)] [est: the simulated bias is constant by
    # default; a small walk keeps the bias estimate from freezing].
    gyro_bias_random_walk: float = 1e-4
    # Random walk of the accelerometer bias [m/s^2/sqrt(s)] [est].
    accelerometer_bias_random_walk: float = 1e-3
    # Prior standard deviation of the gyro bias [rad/s] [est: the simulated IMU's default bias
    # is 2e-3 rad/s per axis at most].
    initial_gyro_bias_std: float = 0.005
    # Prior standard deviation of the accelerometer bias [m/s^2] [est].
    initial_accelerometer_bias_std: float = 0.05
    # Prior standard deviation of the pelvis orientation [rad], velocity [m/s] and position [m]
    # at the start [est: the run starts from the known standing state].
    initial_orientation_std: float = 0.01
    initial_velocity_std: float = 0.01
    initial_position_std: float = 0.001
    # Standard deviation of a sole's position in the pelvis frame from the leg kinematics [m]
    # [est: 2e-4 rad encoder noise over a 0.9 m leg of 6 joints is 4.4e-4 m; the rest covers
    # the sole rolling about its edges and the contact spheres' penetration].
    kinematics_noise_m: float = 0.002
    # Velocity noise of a stance sole [m/s/sqrt(Hz)]: how far the filter lets a standing foot
    # drift (micro-slip, penetration changes) [est: the simulated soles drift 1e-5 to 5e-5
    # m/sqrt(s) while they stand; 1e-3 leaves the rest for the model's errors. Against the
    # true state, on identical sensor data: CoM RMS errors 2.2-2.9 times and base velocity
    # 1.3-1.4 times smaller than 1e-2's on squat_low, single_support and the reaching 25-DoF
    # stack, within 7 % on push_recovery, the orientation the same; docs/results/estimators.md].
    foot_velocity_noise: float = 1e-3

    def validate(self, where: str = "estimator.ekf") -> None:
        for name, value in vars(self).items():
            if name == "fuse_orientation":
                continue
            check_number(f"{where}.{name}", value, 0.0, strict=True)


@dataclass
class EstimatorConfig:
    """The state estimator.

    Attributes:
        enabled: Feed the controller the estimate instead of the true state (needs
            `sensors.enabled`).
        kind: Which estimator: `complementary` (`StateEstimator`: complementary filter on the
            IMU's orientation, pelvis position and velocity from the stance legs' kinematics)
            or `ekf` (`InvariantEkfEstimator`: an invariant EKF on the IMU and the stance
            soles' positions; its noise model is `ekf`). `update_period`, `output` and
            `stance_force_threshold_n` apply to both; `base_velocity`,
            `orientation_time_constant_s` and `gyro_bias_calibration_s` to `complementary` only.
        update_period: Estimation period [s] (the 1 kHz loop).
        gyro_bias_calibration_s: Time at the start over which the gyro's mean is taken as its
            bias (the robot stands still) [s]; 0 = no calibration.
        joint_velocities: `encoders`: the joint sensors' velocities (the encoders' filtered
            differences) as they are; `stance` (`kind: ekf` only): those velocities corrected,
            by the least change, to keep every stance sole still at the filter's base
            velocity (J_q qd = -J_b v_b, the soles' spatial velocity Jacobians at the estimated
            pose): the filter's base velocity comes from the IMU without the velocity filter's
            lag, which the joints' then share.
        true_state_parts: Parts of the state the controller and the capture planner read
            that come from the plant instead of the estimate, any of `STATE_PARTS`
            (base_pose = the pelvis's quaternion and position, base_velocity = its angular and
            linear velocity, joint_positions, joint_velocities): to find which part of the
            estimate a result depends on (examples/fall_causes.py). Empty on the robot's loop.
    """

    enabled: bool = False
    kind: str = "complementary"
    ekf: EkfConfig = field(default_factory=EkfConfig)
    update_period: float = 1e-3
    # Off by default: the robot sways while it settles at the start, and a mean taken then
    # biases the orientation more (4.6e-3 rad) than the gyro's own bias does through the
    # complementary filter (time constant x bias, about 1e-3 rad).
    gyro_bias_calibration_s: float = 0.0
    # Time constant of the complementary filter that integrates the gyro and pulls the result
    # towards the IMU's orientation reading [s]; 0 = use the reading as it is.
    orientation_time_constant_s: float = 0.5
    # Where the pelvis velocity comes from while a foot stands: `kinematics` = all six
    # components from the stance soles' velocity being zero (angular and linear, so the base
    # velocity carries the same filter lag as the joint velocities it is computed from), `imu` =
    # the gyro for the angular part and the stance soles for the linear part only. Mixing the
    # unfiltered gyro with the 50 Hz-filtered joint velocities gives a pelvis linear velocity
    # error of about (pelvis height) x (angular acceleration) x (filter delay), which
    # destabilises momentum control; see tests/test_estimator_loop.py.
    base_velocity: str = "kinematics"
    # Compute the output from the current inputs (`direct`: the sensors' sample of this tick
    # reaches the controller in the same tick) or hold the last update's estimate (`held`:
    # one more tick of delay).
    output: str = "direct"
    # A foot the references flag as in contact takes part in the leg kinematics only while its
    # F/T sensor reads at least this normal force [N]; 0 = the flags alone. A flagged foot that
    # carries nothing (touched down but not yet loaded, or lifting) may move, and one moving
    # "stance" foot corrupts the pelvis velocity of both. The threshold must lie above what an
    # unloaded foot's sensor reads: put down on hydraulic ankles, the foot chatters on the ground
    # and its F/T sensor reads up to 67 N from the sole plate's own inertia at ticks where the
    # ground carries nothing (single support in the robot's loop, seed 0); at 30 N such a foot
    # joined the stance set and 10 of 24 seeded runs fell after the touch-down (seeds 0-7 x
    # 4.5 / 5.0 / 5.8 Ns), at 100 N none (docs/results/single_support.md). 100 N is 23 % of the
    # 14-DoF robot's weight (44.9 kg), 19 % of the 25-DoF model's. When no flagged foot reads
    # it, the flags alone decide.
    stance_force_threshold_n: float = 100.0
    joint_velocities: str = "encoders"
    true_state_parts: List[str] = field(default_factory=list)

    def validate(self, where: str = "estimator") -> None:
        if self.kind not in ESTIMATOR_KINDS:
            raise ScenarioError(f"{where}.kind must be one of "
                                f"{', '.join(repr(k) for k in ESTIMATOR_KINDS)}, got "
                                f"{self.kind!r}")
        self.ekf.validate(f"{where}.ekf")
        if not self.update_period > 0:
            raise ScenarioError(f"{where}.update_period must be > 0, got {self.update_period}")
        if not self.orientation_time_constant_s >= 0:
            raise ScenarioError(f"{where}.orientation_time_constant_s must be >= 0, got "
                                f"{self.orientation_time_constant_s}")
        if self.base_velocity not in ("kinematics", "imu"):
            raise ScenarioError(f"{where}.base_velocity must be 'kinematics' or 'imu', got "
                                f"{self.base_velocity!r}")
        if self.output not in ("direct", "held"):
            raise ScenarioError(f"{where}.output must be 'direct' or 'held', got "
                                f"{self.output!r}")
        if not (np.isfinite(self.stance_force_threshold_n)
                and self.stance_force_threshold_n >= 0):
            raise ScenarioError(f"{where}.stance_force_threshold_n must be a finite number >= 0, "
                                f"got {self.stance_force_threshold_n}")
        if not self.gyro_bias_calibration_s >= 0:
            raise ScenarioError(f"{where}.gyro_bias_calibration_s must be >= 0, got "
                                f"{self.gyro_bias_calibration_s}")
        if self.joint_velocities not in JOINT_VELOCITY_SOURCES:
            raise ScenarioError(f"{where}.joint_velocities must be one of "
                                f"{', '.join(repr(k) for k in JOINT_VELOCITY_SOURCES)}, got "
                                f"{self.joint_velocities!r}")
        if self.joint_velocities == "stance" and self.kind != "ekf":
            raise ScenarioError(
                f"{where}.joint_velocities 'stance' needs {where}.kind 'ekf' (the complementary "
                f"filter's base velocity is made from the joint velocities), got "
                f"{self.kind!r}; with kind {self.kind!r} write joint_velocities: encoders "
                f"(`loop: seed` sets stance with its EKF)")
        valid = ", ".join(repr(p) for p in STATE_PARTS)
        for k, part in enumerate(self.true_state_parts):
            if part not in STATE_PARTS:
                raise ScenarioError(f"{where}.true_state_parts[{k}] must be one of {valid}, got "
                                    f"{part!r}")
            if part in self.true_state_parts[:k]:
                raise ScenarioError(f"{where}.true_state_parts[{k}] {part!r} is listed twice")
        if self.true_state_parts and not self.enabled:
            raise ScenarioError(
                f"{where}.true_state_parts {list(self.true_state_parts)} needs {where}.enabled: "
                f"true (without the estimator the whole state is the plant's)")


def declare_step_cache(system, description, sizes, step, tickets):
    """Declares on `system` the tick's estimation step as a cache entry of the Context: arrays
    of `sizes` that `step(context)` (a tuple of arrays the system may reuse) is copied into,
    recomputed by Drake when one of `tickets` changes. The direct output and the update both
    read it (`entry.EvalAbstract(context).get_value()`, arrays of the cache: copy to keep)."""
    def calc(context, value):
        for kept, computed in zip(value.get_mutable_value(), step(context)):
            kept[:] = computed

    return system.DeclareCacheEntry(description, ValueProducer(
        allocate=lambda: AbstractValue.Make(tuple(np.zeros(k) for k in sizes)), calc=calc),
        prerequisites_of_calc=tickets)


def stance_flags(estimator, context, contact):
    """Fills `contact` (one entry per foot) with 1 for the feet that stand, 0 otherwise; returns
    it.

    A foot stands when the `references` input flags it in contact and, with the
    `foot_wrenches` input connected and `config.stance_force_threshold_n` > 0, its F/T sensor
    reads at least that normal force (the reading's f_z). When no flagged foot reads it (a
    stance foot's reading dipping), the flags alone decide, not every foot.

    Args:
        estimator: A system with `references_port`, `foot_wrenches_port`, `contact_slice`
            (the flags' slice of the references) and `config` (an `EstimatorConfig`).
        context: Its Context.
        contact: Output, shape (number of feet,).
    """
    contact[:] = estimator.references_port.Eval(context)[estimator.contact_slice]
    threshold = estimator.config.stance_force_threshold_n
    if threshold > 0 and estimator.foot_wrenches_port.HasValue(context):
        below = estimator.foot_wrenches_port.Eval(context)[5::6] < threshold
        if below.any():
            kept = np.where(below, 0.0, contact)
            if kept.max() > 0.5:
                contact[:] = kept
    return contact


class StateEstimator(LeafSystem):
    """Estimates [q; v] of the floating-base robot from joint sensors, the IMU and contacts.

    Input ports:
        joint_state: measured [q_j; v_j] of the actuated joints, actuator order (2 n).
        imu_orientation: quaternion [w, x, y, z] of the pelvis in World (4).
        imu_angular_velocity: the pelvis angular velocity in the pelvis frame [rad/s] (3).
        references: the controller's reference vector (its contact flags say which feet stand).
        foot_wrenches: optional, the feet's F/T readings [torque; force] in their sensor
            frames, 6 per foot; when connected, a flagged foot stands only while its normal
            force (the reading's f_z) is at least `stance_force_threshold_n`.
    Output port:
        estimated_state: [q; v] in the plant's layout. With `output: direct` it is computed
            from this tick's inputs (direct feedthrough: no delay beyond the sensors' own);
            with `output: held` it is the last update's estimate (one tick more).

    The filter memory (complementary-filter quaternion, gyro-bias sums, sole anchors, which
    feet stood) is discrete state; each periodic update advances it with the same step the
    direct output computes, so the output is a function of the context only.

    Args:
        plant: A finalized MultibodyPlant of the robot (the controller's copy will do).
        robot: The `RobotQuantities` of that plant (joint indices, sole frames).
        config: `EstimatorConfig`.
        initial_state: The state at the start: the stance soles are anchored where it puts them.
        reference_layout: Layout of the `references` input.
    """

    def __init__(self, plant, robot, config: EstimatorConfig, initial_state, reference_layout):
        super().__init__()
        config.validate()
        self.config = config
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.robot = robot
        self.base = robot.base
        self.soles = robot.foot_frames
        self.contact_slice = reference_layout.contact
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        n = len(robot.actuated_q)
        self._q_index = robot.actuated_q
        self._v_index = robot.actuated_v
        self._initial_state = np.array(initial_state, dtype=float)
        plant.SetPositionsAndVelocities(self.context, self._initial_state)
        anchors = np.array([frame.CalcPoseInWorld(self.context).translation()
                            for frame in self.soles])
        nf = self._num_feet = len(self.soles)
        # Memory layout: [q_WB (4), q_WB valid (1), gyro sum (3), gyro count (1),
        #                 anchors (3 nf), stood (nf)].
        self._m_quat, self._m_valid, self._m_sum, self._m_count = (
            slice(0, 4), 4, slice(5, 8), 8)
        self._m_anchors = slice(9, 9 + 3 * nf)
        self._m_stood = slice(9 + 3 * nf, 9 + 4 * nf)
        memory = np.zeros(9 + 4 * nf)
        memory[self._m_quat] = [1.0, 0.0, 0.0, 0.0]
        memory[self._m_anchors] = anchors.ravel()
        memory[self._m_stood] = 1.0
        self._zero3 = np.zeros(3)
        self._world = plant.world_frame()

        self.joint_port = self.DeclareVectorInputPort("joint_state", 2 * n)
        self.orientation_port = self.DeclareVectorInputPort("imu_orientation", 4)
        self.gyro_port = self.DeclareVectorInputPort("imu_angular_velocity", 3)
        self.references_port = self.DeclareVectorInputPort("references",
                                                           reference_layout.size)
        self.foot_wrenches_port = self.DeclareVectorInputPort("foot_wrenches", 6 * len(self.soles))
        self._contact = np.zeros(len(self.soles))
        self._state_index = self.DeclareDiscreteState(self._initial_state)
        self._memory_index = self.DeclareDiscreteState(memory)
        tickets = {self.input_port_ticket(port.get_index()) for port in (
            self.joint_port, self.orientation_port, self.gyro_port, self.references_port,
            self.foot_wrenches_port)}
        tickets |= {self.discrete_state_ticket(self._memory_index), self.time_ticket()}
        self._step_entry = declare_step_cache(self, "estimation step",
                                              (self.nq + self.nv, memory.size),
                                              self._step_of, tickets)
        if config.output == "held":
            self.DeclareStateOutputPort("estimated_state", self._state_index)
        else:
            self.DeclareVectorOutputPort("estimated_state", self.nq + self.nv,
                                         self._calc_output,
                                         prerequisites_of_calc={self._step_entry.ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)

    def _inputs(self, context):
        joints = self.joint_port.Eval(context)
        quaternion = self.orientation_port.Eval(context)
        gyro = self.gyro_port.Eval(context)
        contact = stance_flags(self, context, self._contact)
        return joints, quaternion, gyro, contact

    def _step_of(self, context):
        """`step` on `context`'s inputs, memory and time."""
        joints, quaternion, gyro, contact = self._inputs(context)
        return self.step(context.get_time(), joints, quaternion, gyro, contact,
                         context.get_discrete_state(self._memory_index).value())

    def _evaluate(self, context):
        """(estimate, new memory) from the context's inputs and memory: the Context's cached
        estimation step (arrays of its cache; copy to keep)."""
        return self._step_entry.EvalAbstract(context).get_value()

    def _calc_output(self, context, output):
        output.SetFromVector(self._evaluate(context)[0])

    def _update(self, context, discrete_state):
        x, memory = self._evaluate(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(x)
        discrete_state.get_mutable_vector(self._memory_index).SetFromVector(memory)
        return EventStatus.Succeeded()

    def _filter_orientation(self, previous, measured, omega_B):
        """Complementary filter: gyro integration, pulled towards the measured quaternion."""
        # |x| as np.linalg.norm computes it for a vector, sqrt(x . x), without its wrapper
        measured = measured / math.sqrt(measured.dot(measured))
        tau = self.config.orientation_time_constant_s
        if tau <= 0 or previous is None:
            return measured.copy()
        dt = self.config.update_period
        w, x, y, z = previous
        p, q, r = omega_B
        # q_dot = 1/2 q * (0, omega_B) (body-frame rate).
        q_dot = 0.5 * np.array([-x * p - y * q - z * r, w * p + y * r - z * q,
                                w * q - x * r + z * p, w * r + x * q - y * p])
        predicted = previous + dt * q_dot
        if predicted @ measured < 0:
            measured = -measured
        alpha = min(1.0, dt / tau)
        blended = (1.0 - alpha) * predicted + alpha * measured
        return blended / math.sqrt(blended.dot(blended))

    def step(self, t, joints, quaternion, gyro, contact, memory):
        """One estimation step: returns ([q; v], the memory after this step); pure."""
        joints, quaternion, gyro = (np.asarray(value, dtype=float)
                                    for value in (joints, quaternion, gyro))
        if not (all_finite(joints) and all_finite(quaternion) and all_finite(gyro)):
            for name, value in (("joint_state", joints), ("imu_orientation", quaternion),
                                ("imu_angular_velocity", gyro)):
                if not np.all(np.isfinite(value)):
                    raise SignalError(f"state estimator input {name} is not finite at t = "
                                      f"{t}: {value}")
        memory = np.array(memory, dtype=float)
        if not quaternion.any():
            # The sensors' outputs before their initialization events ran (another system's
            # initialization may evaluate the direct output then): report the initial state.
            return self._initial_state.copy(), memory
        n = len(self._q_index)
        nf = self._num_feet
        if t < self.config.gyro_bias_calibration_s:
            memory[self._m_sum] += gyro
            memory[self._m_count] += 1
        count = memory[self._m_count]
        gyro_bias = memory[self._m_sum] / count if count > 0 else self._zero3
        anchors = memory[self._m_anchors].reshape(nf, 3)
        stood = memory[self._m_stood] > 0.5
        plant, ctx = self.plant, self.context
        x = self._initial_state.copy()
        q, v = x[:self.nq], x[self.nq:]
        q[self._q_index] = joints[:n]
        v[self._v_index] = joints[n:]
        omega_B = gyro - gyro_bias
        previous = memory[self._m_quat] if memory[self._m_valid] > 0.5 else None
        q_WB = self._filter_orientation(previous, np.asarray(quaternion, dtype=float), omega_B)
        memory[self._m_quat] = q_WB
        memory[self._m_valid] = 1.0
        R_WB = RotationMatrix(Quaternion(q_WB))
        omega_W = R_WB @ omega_B
        # Place the pelvis at the origin with the estimated orientation, then shift it so the
        # stance soles sit at their anchors on average.
        plant.SetPositions(ctx, q)
        plant.SetFreeBodyPose(ctx, self.base, RigidTransform(R_WB, np.zeros(3)))
        stance = [i for i in range(nf) if contact[i] > 0.5] or list(range(nf))
        # Feet that stood last tick locate the pelvis; a foot that just touched down is
        # anchored where that puts it.
        standing = [i for i in stance if stood[i]] or stance
        offset = np.zeros(3)
        for i in standing:
            offset += anchors[i] - self.soles[i].CalcPoseInWorld(ctx).translation()
        offset /= len(standing)
        plant.SetFreeBodyPose(ctx, self.base, RigidTransform(R_WB, offset))
        for i in stance:
            if not stood[i]:
                anchors[i] = self.soles[i].CalcPoseInWorld(ctx).translation()
        stood[:] = False
        stood[stance] = True
        memory[self._m_anchors] = anchors.ravel()
        memory[self._m_stood] = stood
        q[:] = plant.GetPositions(ctx)
        # Pelvis velocity: stance soles do not move. With v = [omega; v_B; v_j], a sole's
        # spatial velocity is J_b [omega; v_B] + J_j v_j.
        v[0:3] = omega_W
        v[3:6] = 0.0
        plant.SetVelocities(ctx, v)
        world = self._world
        if self.config.base_velocity == "kinematics":
            # Least squares over the stance soles: sum_i J_bi^T (J_bi v_b + J_ji v_j) = 0.
            normal, rhs = np.zeros((6, 6)), np.zeros(6)
            v_joints = v.copy()
            v_joints[:6] = 0.0
            for i in stance:
                J = plant.CalcJacobianSpatialVelocity(
                    ctx, JacobianWrtVariable.kV, self.soles[i], self._zero3, world, world)
                J_b = J[:, :6]
                normal += J_b.T @ J_b
                rhs -= J_b.T @ (J @ v_joints)
            v[0:6] = np.linalg.solve(normal, rhs)
        else:
            # Angular velocity from the gyro; a sole's translational velocity is
            # J_w omega + v_B + J_j v_j (its Jacobian's v_B block is I).
            linear = np.zeros(3)
            for i in stance:
                J = plant.CalcJacobianTranslationalVelocity(
                    ctx, JacobianWrtVariable.kV, self.soles[i], self._zero3, world, world)
                linear -= J @ v
            v[3:6] = linear / len(stance)
        return x, memory
