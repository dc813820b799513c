"""Joint position sensors with filtered-differentiation velocity, and joint load cells."""


from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_hid.geometry.kernels import all_finite
from drake_hid.sensors._common import (
    SeededNoise, as_vector, check_finite, check_nonnegative, check_period)
from drake_hid.sensors.filters import (
    FilteredReading, butterworth_lowpass_coefficients, butterworth_steady_state,
    butterworth_step_matrix)


@dataclass
class JointSensorsConfig:
    """Joint position sensors; the velocity is the filtered difference of the position."""

    # Quantisation step of the position reading [rad] [est: 16-bit over one turn].
    position_resolution: float = 2 * np.pi / 65536
    # Standard deviation of the position noise [rad] [est].
    position_noise_std: float = 2e-4
    # Cut-off of the 2nd-order Butterworth on the position reading [Hz]; 0 = off [est: off,
    # the robot's 50 Hz position filter would add lag to the balance loop].
    position_filter_frequency: float = 0.0
    # Cut-off of the 2nd-order Butterworth on the differentiated position [Hz] [cfg: 50 Hz].
    velocity_filter_frequency: float = 50.0
    # Sample period [s] (the 1 kHz loop [seed]).
    update_period: float = 1e-3
    # Seed of the noise.
    seed: int = 0

    def validate(self, where: str = "sensors.joints") -> None:
        check_period(self, where)
        check_nonnegative(self, ["position_resolution", "position_noise_std",
                                 "position_filter_frequency", "velocity_filter_frequency"], where)


class JointSensors(LeafSystem):
    """Position readings (noise, then quantisation) and velocity by filtered differentiation.

    Each tick: ``q_raw = quantise(q + noise)``; ``v = Butterworth((q_raw - q_raw_prev) / T)``;
    the position output is q_raw, Butterworth-filtered if `position_filter_frequency` > 0.

    Input ports:
        joint_state: true [q; v] [rad; rad/s], size 2N.
    Output ports:
        measured_position [rad], size N; measured_velocity [rad/s], size N;
        measured_state [q; v], size 2N.
    """

    def __init__(self, num_joints: int, config: JointSensorsConfig = JointSensorsConfig()):
        super().__init__()
        config.validate()
        self.config = config
        n = self.num_joints = int(num_joints)
        period = config.update_period
        self.noise = SeededNoise(self, config.seed)
        self._vb, self._va = butterworth_lowpass_coefficients(
            config.velocity_filter_frequency, period) if config.velocity_filter_frequency > 0 \
            else (None, None)
        self._pb, self._pa = butterworth_lowpass_coefficients(
            config.position_filter_frequency, period) if config.position_filter_frequency > 0 \
            else (None, None)
        # Filters as one matrix product per sample on stacked [x; s0; s1] (3, N) arrays.
        self._velocity_matrix = (butterworth_step_matrix(self._vb, self._va)
                                 if self._vb is not None else None)
        self._position_matrix = (butterworth_step_matrix(self._pb, self._pa)
                                 if self._pb is not None else None)
        self._stacked = np.zeros((3, n))
        self._rate = 1.0 / period
        # Two groups: [measured q (N), measured v (N)], which `measured_state` is (Drake's state
        # output: no Python per tick), and [previous raw q (N), velocity filter (2N), position
        # filter (2N)].
        self._measured = self.DeclareDiscreteState(2 * n)
        self._memory = self.DeclareDiscreteState(5 * n)
        self._input = self.DeclareVectorInputPort("joint_state", 2 * n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        ticket = {self.discrete_state_ticket(self._measured)}
        self.DeclareVectorOutputPort("measured_position", n, self._calc_position,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("measured_velocity", n, self._calc_velocity,
                                     prerequisites_of_calc=ticket)
        self.DeclareStateOutputPort("measured_state", self._measured)
        self._new_measured = np.zeros(2 * n)
        self._new_memory = np.zeros(5 * n)

    def _quantise(self, q):
        res = self.config.position_resolution
        return np.round(q / res) * res if res > 0 else q

    def _initialize(self, context, discrete_state):
        self.noise.reset(context)
        n = self.num_joints
        x = self._input.Eval(context)
        check_finite("JointSensors.joint_state", x, context.get_time())
        q = self._quantise(x[:n])
        measured = np.concatenate([q, x[n:]])
        memory = np.zeros(5 * n)
        memory[:n] = q
        if self._vb is not None:
            memory[n:3 * n] = butterworth_steady_state(self._vb, self._va, x[n:]).ravel()
        if self._pb is not None:
            memory[3 * n:5 * n] = butterworth_steady_state(self._pb, self._pa, q).ravel()
        discrete_state.get_mutable_vector(self._measured).SetFromVector(measured)
        discrete_state.get_mutable_vector(self._memory).SetFromVector(memory)

    def _update(self, context, discrete_state):
        n = self.num_joints
        x = self._input.Eval(context)
        if not all_finite(x):
            check_finite("JointSensors.joint_state", x, context.get_time())
        memory = context.get_discrete_state(self._memory).value()
        measured, new = self._new_measured, self._new_memory
        new[:] = memory
        noise = self.noise.normal(context, self.config.position_noise_std, n)
        raw = self._quantise(x[:n] + noise)
        difference = (raw - memory[:n]) * self._rate
        new[:n] = raw
        stacked = self._stacked
        if self._velocity_matrix is not None:
            stacked[0] = difference
            stacked[1:] = memory[n:3 * n].reshape(2, n)
            filtered = self._velocity_matrix @ stacked
            measured[n:] = filtered[0]
            new[n:3 * n] = filtered[1:].ravel()
        else:
            measured[n:] = difference
        if self._position_matrix is not None:
            stacked[0] = raw
            stacked[1:] = memory[3 * n:5 * n].reshape(2, n)
            filtered = self._position_matrix @ stacked
            measured[:n] = filtered[0]
            new[3 * n:5 * n] = filtered[1:].ravel()
        else:
            measured[:n] = raw
        discrete_state.get_mutable_vector(self._measured).SetFromVector(measured)
        discrete_state.get_mutable_vector(self._memory).SetFromVector(new)

    def _calc_position(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._measured).value()[:self.num_joints])

    def _calc_velocity(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._measured).value()[self.num_joints:])


@dataclass
class LoadCellConfig:
    """Joint load cells (torque readings)."""

    # Standard deviation of the torque noise [N m] [est].
    noise_std: float = 0.3
    # Constant bias per joint [N m]: empty = none, one value = all joints [est].
    bias: List[float] = field(default_factory=list)
    # Cut-off of the 2nd-order Butterworth on the reading [Hz]; 0 = off [cfg: 50 Hz on load].
    filter_frequency: float = 50.0
    # Sample period [s].
    update_period: float = 1e-3
    # Seed of the noise.
    seed: int = 1

    def validate(self, where: str = "sensors.load_cells") -> None:
        check_period(self, where)
        check_nonnegative(self, ["noise_std", "filter_frequency"], where)


class LoadCell(LeafSystem):
    """Noisy, biased, filtered load-cell torque readings of N joints.

    Input ports:
        torque: true joint torque (e.g. HydraulicActuator.measured_torque) [N m], size N.
    Output ports:
        measured_torque: reading [N m], size N.
    """

    def __init__(self, num_joints: int, config: LoadCellConfig = LoadCellConfig()):
        super().__init__()
        config.validate()
        self.config = config
        n = self.num_joints = int(num_joints)
        self._bias = as_vector(config.bias, n, "sensors.load_cells.bias")
        self.noise = SeededNoise(self, config.seed)
        self._filtered = FilteredReading(self, n, config.filter_frequency, config.update_period)
        self._input = self.DeclareVectorInputPort("torque", n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)
        self.DeclareStateOutputPort("measured_torque", self._filtered.reading)

    def _initialize(self, context, discrete_state):
        self.noise.reset(context)
        self._filtered.initialize(discrete_state, self._input.Eval(context) + self._bias)

    def _update(self, context, discrete_state):
        n = self.num_joints
        torque = self._input.Eval(context)
        if not all_finite(torque):
            check_finite("LoadCell.torque", torque, context.get_time())
        raw = torque + self._bias + self.noise.normal(context, self.config.noise_std, n)
        self._filtered.update(context, discrete_state, raw)
