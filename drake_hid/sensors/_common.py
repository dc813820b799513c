"""Helpers shared by the sensors: seeded noise and list-valued config fields."""


import math

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.common.value import AbstractValue
from pydrake.systems.primitives import RandomSource

from drake_hid.errors import ScenarioError, SignalError
from drake_hid.validation import check_number

NOISE_SEED_PORT = "noise_seed"
# A uniform draw in [0, 1) to a seed integer: the draw's 53 bits of mantissa.
_DRAW_TO_INTEGER = 2.0 ** 53


def as_vector(values, size: int, key: str) -> np.ndarray:
    """A config list as an array of `size`: empty -> zeros, one value -> repeated."""
    values = np.asarray(values, float).ravel()
    if values.size == 0:
        return np.zeros(size)
    if values.size == 1:
        return np.full(size, float(values[0]))
    if values.size != size:
        raise ScenarioError(f"{key} needs 0, 1 or {size} values, got {values.size}")
    return values


def check_nonnegative(config, keys, where: str) -> None:
    """Each of `keys` of the sensor's `config` is a finite number >= 0."""
    for key in keys:
        check_number(f"{where}.{key}", getattr(config, key), 0.0)


def check_period(config, where: str) -> None:
    """The sensor's `update_period` is a finite number > 0 [s]."""
    check_number(f"{where}.update_period", config.update_period, 0.0, strict=True)


def check_finite(name: str, value: np.ndarray, time: float) -> None:
    if not np.all(np.isfinite(value)):
        raise SignalError(f"{name} got a non-finite input at t={time:.4f}: {value}")


class NoiseStream:
    """A numpy Generator and standard normals drawn from it ahead of their use, in blocks.

    A Generator's standard normals come one after the other from its bit stream, whatever the
    sizes asked for, so `take(n)` gives what `generator.standard_normal(n)` would have given
    at that point of the sequence: one call to the Generator every `BLOCK / n` ticks (73 for
    14 joints, 114 for the IMU's 9 numbers) instead of every tick. The Generator itself is then
    up to a block ahead of what was taken. (Deep-copied with the Context.)
    """

    BLOCK = 1024
    __slots__ = ("generator", "_buffer", "_position")

    def __init__(self, generator: np.random.Generator):
        self.generator = generator
        self.forget()

    def forget(self) -> None:
        """Drops what was drawn ahead (after the Generator's state was set)."""
        self._buffer = np.empty(0)
        self._position = 0

    def take(self, size: int) -> np.ndarray:
        """The next `size` standard normals of the sequence (a view of the block)."""
        start = self._position
        end = start + size
        if end > self._buffer.size:
            self._buffer = np.concatenate(
                (self._buffer[start:], self.generator.standard_normal(self.BLOCK + size)))
            start, end = 0, size
        self._position = end
        return self._buffer[start:end]


class SeededNoise:
    """Gaussian noise from a numpy Generator held in the Context, re-seeded at every simulation
    start, from the sensor's `seed` or from a Drake `RandomSource` that `SetRandomContext`
    draws.

    Declares the Generator (in a `NoiseStream`) as abstract state of `system`, so each Context
    draws from its own, and a `noise_seed` input port (one number). The sensors call `reset` in
    their initialization event, so one simulation draws the same sequence whatever ran before
    in that Context. Unless `add_noise_seed` connected the port, the sequence is the one of
    `seed`. When it did, the port carries the source's uniform draw: in a default Context that
    is the source's default draw and the sequence is still the one of `seed` (so `seed` alone
    fixes a scenario's noise); after `diagram.SetRandomContext(context, generator)` it is a new
    draw, and the sequence is the one of (`seed`, the draw). (A Python LeafSystem cannot override
    `SetRandomState`, hence the source.)

    The draws advance the Context's stream in place: a discrete update may not write
    abstract state, and an unrestricted update would run before the discrete updates of the
    same time and so change what they see. Nothing else reads the Generator, so no cache goes
    stale.
    """

    def __init__(self, system, seed: int):
        self.seed = int(seed)
        self._seeded_state = np.random.default_rng(self.seed).bit_generator.state
        self.index = system.DeclareAbstractState(
            AbstractValue.Make(NoiseStream(np.random.default_rng(self.seed))))
        self.seed_input = system.DeclareVectorInputPort(NOISE_SEED_PORT, 1)
        self._default_draw = None

    def use_source(self, default_draw: float) -> None:
        """Seeds from the `noise_seed` port from now on; `default_draw` is its source's draw in
        a default Context."""
        self._default_draw = float(default_draw)

    def stream(self, context) -> NoiseStream:
        """The `NoiseStream` of `context` (the system's own Context)."""
        return context.get_abstract_state(self.index).get_value()

    def reset(self, context) -> None:
        state = self._seeded_state
        if self._default_draw is not None:
            draw = float(self.seed_input.Eval(context)[0])
            if draw != self._default_draw:
                state = np.random.default_rng(
                    [self.seed, int(draw * _DRAW_TO_INTEGER)]).bit_generator.state
        stream = self.stream(context)
        stream.generator.bit_generator.state = state
        stream.forget()

    def normal(self, context, std, size) -> np.ndarray:
        """`size` normal draws of standard deviation `std` (a number or `size` of them): the
        stream's next standard normals times `std`."""
        # `stream` inlined: every sensor calls this every tick.
        return context.get_abstract_state(self.index).get_value().take(size) * std


def add_noise_seed(builder, sensors) -> RandomSource:
    """Adds one Drake `RandomSource` that seeds every sensor's noise (see `SeededNoise`), so that
    `diagram.SetRandomContext(context, generator)` draws new noise and `SetDefaultContext` gives
    back the sensors' own seeds. `sensors` are systems with a `noise` (`SeededNoise`) already
    added to `builder`. Returns the source."""
    # One draw at the initialization: the source's periodic update never comes.
    source = builder.AddNamedSystem(
        "noise_seed", RandomSource(RandomDistribution.kUniform, 1, math.inf))
    default_draw = float(source.get_output_port().Eval(source.CreateDefaultContext())[0])
    for sensor in sensors:
        sensor.noise.use_source(default_draw)
        builder.Connect(source.get_output_port(), sensor.noise.seed_input)
    return source
