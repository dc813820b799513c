"""Joint position sensors with filtered-differentiation velocity, and joint load cells."""


from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_hid.sensors._common import (
    SeededNoise, as_vector, check_finite, check_nonnegative, check_period)
from drake_hid.sensors.filters import (
    butterworth_lowpass_coefficients, butterworth_steady_state, butterworth_step_matrix)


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
        # [measured q (N), measured v (N), previous raw q (N), velocity filter (2N),
        #  position filter (2N)]
        self._state = self.DeclareDiscreteState(7 * n)
        self._input = self.DeclareVectorInputPort("joint_state", 2 * n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        ticket = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("measured_position", n, self._calc_position,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("measured_velocity", n, self._calc_velocity,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("measured_state", 2 * n, self._calc_state,
                                     prerequisites_of_calc=ticket)

    def _quantise(self, q):
        res = self.config.position_resolution
        return np.round(q / res) * res if res > 0 else q

    def _initialize(self, context, discrete_state):
        self.noise.reset(context)
        n = self.num_joints
        x = self._input.Eval(context)
        check_finite("JointSensors.joint_state", x, context.get_time())
        q = self._quantise(x[:n])
        state = np.zeros(7 * n)
        state[:n] = q
        state[n:2 * n] = x[n:]
        state[2 * n:3 * n] = q
        if self._vb is not None:
            state[3 * n:5 * n] = butterworth_steady_state(self._vb, self._va, x[n:]).ravel()
        if self._pb is not None:
            state[5 * n:7 * n] = butterworth_steady_state(self._pb, self._pa, q).ravel()
        discrete_state.get_mutable_vector(self._state).SetFromVector(state)

    def _update(self, context, discrete_state):
        n = self.num_joints
        x = self._input.Eval(context)
        if not np.isfinite(x.sum()):
            check_finite("JointSensors.joint_state", x, context.get_time())
        state = context.get_discrete_state(self._state).value()
        new = state.copy()
        noise = self.noise.normal(context, self.config.position_noise_std, n)
        raw = self._quantise(x[:n] + noise)
        difference = (raw - state[2 * n:3 * n]) * self._rate
        new[2 * n:3 * n] = raw
        stacked = self._stacked
        if self._velocity_matrix is not None:
            stacked[0] = difference
            stacked[1:] = state[3 * n:5 * n].reshape(2, n)
            filtered = self._velocity_matrix @ stacked
            new[n:2 * n] = filtered[0]
            new[3 * n:5 * n] = filtered[1:].ravel()
        else:
            new[n:2 * n] = difference
        if self._position_matrix is not None:
            stacked[0] = raw
            stacked[1:] = state[5 * n:7 * n].reshape(2, n)
            filtered = self._position_matrix @ stacked
            new[:n] = filtered[0]
            new[5 * n:7 * n] = filtered[1:].ravel()
        else:
            new[:n] = raw
        discrete_state.get_mutable_vector(self._state).SetFromVector(new)

    def _calc_position(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[:self.num_joints])

    def _calc_velocity(self, context, output):
        n = self.num_joints
        output.SetFromVector(context.get_discrete_state(self._state).value()[n:2 * n])

    def _calc_state(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[:2 * self.num_joints])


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
        self._b, self._a = butterworth_lowpass_coefficients(
            config.filter_frequency, config.update_period) if config.filter_frequency > 0 \
            else (None, None)
        self._filter_matrix = (butterworth_step_matrix(self._b, self._a)
                               if self._b is not None else None)
        self._stacked = np.zeros((3, n))
        self._state = self.DeclareDiscreteState(3 * n)
        self._input = self.DeclareVectorInputPort("torque", n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "measured_torque", n, self._calc,
            prerequisites_of_calc={self.discrete_state_ticket(self._state)})

    def _initialize(self, context, discrete_state):
        self.noise.reset(context)
        n = self.num_joints
        reading = self._input.Eval(context) + self._bias
        state = np.zeros(3 * n)
        state[:n] = reading
        if self._b is not None:
            state[n:] = butterworth_steady_state(self._b, self._a, reading).ravel()
        discrete_state.get_mutable_vector(self._state).SetFromVector(state)

    def _update(self, context, discrete_state):
        n = self.num_joints
        torque = self._input.Eval(context)
        if not np.isfinite(torque.sum()):
            check_finite("LoadCell.torque", torque, context.get_time())
        raw = torque + self._bias + self.noise.normal(context, self.config.noise_std, n)
        state = context.get_discrete_state(self._state).value()
        out = discrete_state.get_mutable_vector(self._state)
        if self._filter_matrix is not None:
            # State [y (N); s0 (N); s1 (N)] is the filter's stacked [y; s0'; s1'].
            stacked = self._stacked
            stacked[0] = raw
            stacked[1:] = state[n:].reshape(2, n)
            out.SetFromVector((self._filter_matrix @ stacked).ravel())
        else:
            new = state.copy()
            new[:n] = raw
            out.SetFromVector(new)

    def _calc(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[:self.num_joints])
