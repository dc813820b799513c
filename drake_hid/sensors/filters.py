"""Discrete 2nd-order Butterworth low-pass filters, vectorised over channels.

Design: the analog prototype ``H(s) = wc^2 / (s^2 + sqrt(2) wc s + wc^2)`` mapped by the bilinear
transform ``s = (2/T) (z - 1)/(z + 1)`` with the cut-off pre-warped,
``wc = (2/T) tan(pi f_c T)``, so the discrete filter is -3 dB exactly at f_c. With
``K = tan(pi f_c T)`` and ``n = 1 + sqrt(2) K + K^2``::

    b = K^2 / n * [1, 2, 1]
    a = [1, 2 (K^2 - 1) / n, (1 - sqrt(2) K + K^2) / n]

The state update is the transposed direct form II: two state values per channel.
"""


import numpy as np

from drake_hid.errors import ScenarioError


def butterworth_lowpass_coefficients(cutoff_frequency: float, sample_period: float):
    """(b, a), each shape (3,), of the discrete 2nd-order Butterworth low-pass (a[0] = 1).

    Args:
        cutoff_frequency: -3 dB frequency [Hz], below the Nyquist frequency.
        sample_period: [s].
    """
    if not (cutoff_frequency > 0 and sample_period > 0
            and cutoff_frequency < 0.5 / sample_period):
        raise ScenarioError(
            f"Butterworth cut-off must be in (0, {0.5 / sample_period:g}) Hz for a sample "
            f"period of {sample_period:g} s, got {cutoff_frequency}")
    k = np.tan(np.pi * cutoff_frequency * sample_period)
    norm = 1.0 + np.sqrt(2.0) * k + k * k
    b = np.array([1.0, 2.0, 1.0]) * (k * k / norm)
    a = np.array([1.0, 2.0 * (k * k - 1.0) / norm, (1.0 - np.sqrt(2.0) * k + k * k) / norm])
    return b, a


def butterworth_step(b: np.ndarray, a: np.ndarray, state: np.ndarray,
                     x: np.ndarray) -> np.ndarray:
    """One sample of the filter for every channel (transposed direct form II).

    Args:
        b, a: coefficients from `butterworth_lowpass_coefficients`.
        state: shape (2, C), updated in place.
        x: input sample, shape (C,).
    Returns:
        y, shape (C,).
    """
    y = b[0] * x + state[0]
    state[0] = b[1] * x - a[1] * y + state[1]
    state[1] = b[2] * x - a[2] * y
    return y


def butterworth_step_matrix(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The (3, 3) matrix of one filter sample on stacked rows: ``[y; s0'; s1'] = M [x; s0; s1]``.

    The same recursion as `butterworth_step` (y = b0 x + s0, s0' = b1 x - a1 y + s1,
    s1' = b2 x - a2 y) with y substituted; one matrix product advances every channel of an
    array of shape (3, C), which is cheaper than nine small array operations per sample.
    """
    return np.array([[b[0], 1.0, 0.0],
                     [b[1] - a[1] * b[0], -a[1], 1.0],
                     [b[2] - a[2] * b[0], -a[2], 0.0]])


def butterworth_steady_state(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The state (2, C) of a filter that has seen the constant input x for ever (output x)."""
    x = np.asarray(x, float)
    # DC gain is 1, so y = x: state[1] = (b2 - a2) x, state[0] = (b1 - a1) x + state[1].
    s1 = (b[2] - a[2]) * x
    s0 = (b[1] - a[1]) * x + s1
    return np.stack([s0, s1])


def butterworth_frequency_response(b: np.ndarray, a: np.ndarray, frequency,
                                   sample_period: float):
    """Complex response of the discrete filter at `frequency` [Hz]."""
    z = np.exp(1j * 2 * np.pi * np.asarray(frequency, float) * sample_period)
    return (b[0] + b[1] / z + b[2] / z ** 2) / (a[0] + a[1] / z + a[2] / z ** 2)


class ButterworthFilter:
    """A 2nd-order Butterworth low-pass over C channels, with its own state."""

    def __init__(self, cutoff_frequency: float, sample_period: float, channels: int):
        self.b, self.a = butterworth_lowpass_coefficients(cutoff_frequency, sample_period)
        self.state = np.zeros((2, channels))

    def reset(self, x) -> None:
        """Sets the state as if x had been the input for ever."""
        self.state[:] = butterworth_steady_state(self.b, self.a, x)

    def step(self, x) -> np.ndarray:
        return butterworth_step(self.b, self.a, self.state, np.asarray(x, float))


class FilteredReading:
    """A sensor's reading of C channels through the 2nd-order Butterworth (none at a cut-off of
    0), its state in `system`'s Context as two discrete groups: the reading y (C), which the
    system outputs with `DeclareStateOutputPort(name, self.reading)` (no Python per tick), and
    the filter's [s0; s1] (2 C); together the filter's stacked [y; s0'; s1']."""

    def __init__(self, system, channels: int, cutoff_frequency: float, sample_period: float):
        self.channels = int(channels)
        self.b, self.a = (butterworth_lowpass_coefficients(cutoff_frequency, sample_period)
                          if cutoff_frequency > 0 else (None, None))
        self._matrix = butterworth_step_matrix(self.b, self.a) if self.b is not None else None
        self._stacked = np.zeros((3, self.channels))
        self.reading = system.DeclareDiscreteState(self.channels)
        self.filter = system.DeclareDiscreteState(2 * self.channels)

    def initialize(self, discrete_state, reading) -> None:
        """The reading, and the filter as if it had read it for ever."""
        discrete_state.get_mutable_vector(self.reading).SetFromVector(reading)
        memory = discrete_state.get_mutable_vector(self.filter)
        if self.b is not None:
            memory.SetFromVector(butterworth_steady_state(self.b, self.a, reading).ravel())
        else:
            memory.SetZero()

    def update(self, context, discrete_state, raw) -> None:
        """One sample: the filter of `context` advanced on `raw` into `discrete_state`."""
        if self._matrix is None:
            discrete_state.get_mutable_vector(self.reading).SetFromVector(raw)
            return
        stacked = self._stacked
        stacked[0] = raw
        stacked[1:] = context.get_discrete_state(self.filter).value().reshape(2, self.channels)
        filtered = self._matrix @ stacked
        discrete_state.get_mutable_vector(self.reading).SetFromVector(filtered[0])
        discrete_state.get_mutable_vector(self.filter).SetFromVector(filtered[1:].ravel())
