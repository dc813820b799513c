"""The system that produces the controller's reference vector (`drake_hid.tasks.base.ReferenceLayout`)
from a scenario."""

import bisect
import math
from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_hid.errors import ScenarioError
from drake_hid.tasks.base import ReferenceLayout


@dataclass
class Keyframe:
    """A waypoint of the references; values blend smoothly (quintic) into the next keyframe.

    Attributes:
        time_s: When the keyframe's values are reached [s].
        com_offset_m: CoM reference relative to the initial CoM, World [m].
        force_share: Share of the weight each foot should carry (left, right), normalised over
            the stance feet by the force regulariser.
        contact: Whether each foot (left, right) is a stance foot from this keyframe on (switches
            happen at the keyframe's time, not blended).
        left_foot_offset_m: Left sole position relative to its initial position [m].
        right_foot_offset_m: Right sole position relative to its initial position [m].
        left_hand_offset_m: Left hand frame's position relative to its initial position, World
            [m] (read by a `HandPosition` task; models with arms only).
        right_hand_offset_m: The same for the right hand [m].
    """

    time_s: float = 0.0
    com_offset_m: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    force_share: List[float] = field(default_factory=lambda: [0.5, 0.5])
    contact: List[bool] = field(default_factory=lambda: [True, True])
    left_foot_offset_m: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    right_foot_offset_m: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    left_hand_offset_m: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    right_hand_offset_m: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class ComSine:
    """A sine added to the CoM reference, starting at rest at its top and moving down first.

    ``offset(t) = amplitude (cos(2 pi f (t - start_s)) - 1)`` for t >= start_s, so the CoM moves
    between its start and start - 2 amplitude.

    Attributes:
        amplitude_m: Per axis [m] (x, y, z). frequency_hz: [Hz]. start_s: [s].
    """

    amplitude_m: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    frequency_hz: float = 0.0
    start_s: float = 0.0


@dataclass
class ReferenceConfig:
    """What the references do over a run: keyframes and an optional CoM sine."""

    keyframes: List[Keyframe] = field(default_factory=list)
    com_sine: ComSine = field(default_factory=ComSine)


def _check_vector(key, values, size):
    if len(values) != size or not all(math.isfinite(float(v)) for v in values):
        raise ScenarioError(f"{key} must be {size} finite numbers, got {values}")


def validate_references(config: ReferenceConfig, num_feet: int = 2) -> None:
    """Raises ScenarioError naming the key if a reference setting is not valid."""
    previous = -math.inf
    for k, frame in enumerate(config.keyframes):
        key = f"references.keyframes[{k}]"
        if not math.isfinite(frame.time_s) or frame.time_s < 0 or frame.time_s <= previous:
            raise ScenarioError(
                f"{key}.time_s must be >= 0 and increasing, got {frame.time_s} after {previous}")
        previous = frame.time_s
        _check_vector(f"{key}.com_offset_m", frame.com_offset_m, 3)
        _check_vector(f"{key}.force_share", frame.force_share, num_feet)
        if any(s < 0 for s in frame.force_share):
            raise ScenarioError(f"{key}.force_share must be >= 0, got {frame.force_share}")
        if len(frame.contact) != num_feet or not any(frame.contact):
            raise ScenarioError(
                f"{key}.contact must be {num_feet} booleans with at least one stance foot, "
                f"got {frame.contact}")
        if not sum(share for share, stance in zip(frame.force_share, frame.contact) if stance) > 0:
            raise ScenarioError(
                f"{key}.force_share {frame.force_share} gives the stance feet (contact "
                f"{frame.contact}) no share of the weight: at least one stance foot's must be > 0")
        _check_vector(f"{key}.left_foot_offset_m", frame.left_foot_offset_m, 3)
        _check_vector(f"{key}.right_foot_offset_m", frame.right_foot_offset_m, 3)
        _check_vector(f"{key}.left_hand_offset_m", frame.left_hand_offset_m, 3)
        _check_vector(f"{key}.right_hand_offset_m", frame.right_hand_offset_m, 3)
    sine = config.com_sine
    _check_vector("references.com_sine.amplitude_m", sine.amplitude_m, 3)
    if not math.isfinite(sine.frequency_hz) or sine.frequency_hz < 0:
        raise ScenarioError(
            f"references.com_sine.frequency_hz must be >= 0, got {sine.frequency_hz}")
    if not math.isfinite(sine.start_s) or sine.start_s < 0:
        raise ScenarioError(
            f"references.com_sine.start_s must be a finite time >= 0 [s], got {sine.start_s}")


def _quintic(tau):
    """Smoothstep 10t^3 - 15t^4 + 6t^5 and its first two derivatives in tau."""
    t2, t3 = tau * tau, tau * tau * tau
    return (10 * t3 - 15 * t3 * tau + 6 * t3 * t2,
            30 * t2 - 60 * t3 + 30 * t2 * t2,
            60 * tau - 180 * t2 + 120 * t3)


class ReferenceSource(LeafSystem):
    """Produces the controller's `references` vector from a scenario's `ReferenceConfig`.

    Output port `references`: the `ReferenceLayout` vector at the context's time.

    Args:
        config: Keyframes and CoM sine.
        initial_com: CoM position of the initial state [m]; offsets are relative to it.
    """

    def __init__(self, config: ReferenceConfig, initial_com, num_feet: int = 2):
        super().__init__()
        validate_references(config, num_feet)
        self.config = config
        self.layout = ReferenceLayout(num_feet)
        self.initial_com = np.asarray(initial_com, dtype=float).copy()
        frames = list(config.keyframes) or [Keyframe()]
        if frames[0].time_s > 0:
            frames.insert(0, Keyframe(time_s=0.0))
        self.times = np.array([f.time_s for f in frames])
        self.values = np.array([
            list(f.com_offset_m) + list(f.force_share) + list(f.left_foot_offset_m)
            + list(f.right_foot_offset_m) + list(f.left_hand_offset_m)
            + list(f.right_hand_offset_m) for f in frames])
        self.contacts = np.array([[1.0 if c else 0.0 for c in f.contact] for f in frames])
        self._vector = np.zeros(self.layout.size)
        self._time_list = self.times.tolist()
        self._maps = self._index_maps()
        self._sine_amplitude = np.asarray(config.com_sine.amplitude_m, dtype=float)
        # The vector after the last keyframe while no sine runs (it does not change then),
        # once computed.
        self._held = None
        self.DeclareVectorOutputPort("references", self.layout.size, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _index_maps(self):
        """Where value, rate and acceleration entries of a keyframe go in the output vector:
        (output indices, keyframe-value indices) for each of the three, and the CoM's."""
        lay = self.layout

        def indices(part):
            return np.arange(part.start, part.stop)

        value_out, rate_out, accel_out, source = [], [], [], []
        for i in range(lay.num_feet):
            base = 5 + 3 * i
            value_out.append(indices(lay.foot_offset[i]))
            rate_out.append(indices(lay.foot_velocity[i]))
            accel_out.append(indices(lay.foot_acceleration[i]))
            source.append(np.arange(base, base + 3))
        for i in range(lay.num_hands):
            base = 5 + 3 * lay.num_feet + 3 * i
            value_out.append(indices(lay.hand_offset[i]))
            rate_out.append(indices(lay.hand_velocity[i]))
            accel_out.append(indices(lay.hand_acceleration[i]))
            source.append(np.arange(base, base + 3))
        value_out.append(indices(lay.force_share))
        source_values = np.concatenate(source + [np.arange(3, 5)])
        source_rates = np.concatenate(source)
        return (np.concatenate(value_out), source_values, np.concatenate(rate_out),
                np.concatenate(accel_out), source_rates)

    def evaluate(self, t: float) -> np.ndarray:
        """Returns the reference vector at time t."""
        lay, out = self.layout, self._vector
        value_out, value_source, rate_out, accel_out, rate_source = self._maps
        k = max(bisect.bisect_right(self._time_list, t) - 1, 0)
        sine = self.config.com_sine
        held = (k + 1 >= len(self._time_list)
                and not (sine.frequency_hz > 0 and t >= sine.start_s))
        if held and self._held is not None:
            out[:] = self._held
            return out
        out[:] = 0.0
        value = self.values[k]
        out[lay.contact] = self.contacts[k]
        if k + 1 < len(self._time_list):
            duration = self._time_list[k + 1] - self._time_list[k]
            tau = (t - self._time_list[k]) / duration
            s, ds, dds = _quintic(tau)
            delta = self.values[k + 1] - value
            value = value + s * delta
            rate = ds / duration * delta
            accel = dds / duration ** 2 * delta
            out[lay.com_velocity] = rate[0:3]
            out[lay.com_acceleration] = accel[0:3]
            out[rate_out] = rate[rate_source]
            out[accel_out] = accel[rate_source]
        out[lay.com_position] = self.initial_com + value[0:3]
        out[value_out] = value[value_source]
        if sine.frequency_hz > 0 and t >= sine.start_s:
            w = 2 * math.pi * sine.frequency_hz
            phase = w * (t - sine.start_s)
            amplitude = self._sine_amplitude
            out[lay.com_position] += amplitude * (math.cos(phase) - 1.0)
            out[lay.com_velocity] += -amplitude * w * math.sin(phase)
            out[lay.com_acceleration] += -amplitude * w * w * math.cos(phase)
        if held:
            self._held = out.copy()
        return out

    def _calc(self, context, output: BasicVector):
        output.SetFromVector(self.evaluate(context.get_time()))
