"""Helpers shared by the sensors: seeded noise and list-valued config fields."""


import numpy as np
from pydrake.common.value import AbstractValue

from drake_hid.errors import ScenarioError, SignalError
from drake_hid.validation import check_number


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


class SeededNoise:
    """Gaussian noise from a numpy Generator held in the Context, re-seeded at every simulation
    start.

    Declares the Generator as abstract state of `system`, so each Context draws from its own.
    The sensors call `reset` in their initialization event, so one simulation draws the same
    sequence whatever ran before in that Context. The draws advance the Context's Generator in
    place: a discrete update may not write abstract state, and an unrestricted update would run
    before the discrete updates of the same time and so change what they see. Nothing else
    reads the Generator, so no cache goes stale. (A Python system cannot take part in
    `SetRandomContext`: the scenario's `seed` fixes the noise.)
    """

    def __init__(self, system, seed: int):
        self.seed = int(seed)
        self._seeded_state = np.random.default_rng(self.seed).bit_generator.state
        self.index = system.DeclareAbstractState(
            AbstractValue.Make(np.random.default_rng(self.seed)))

    def generator(self, context) -> np.random.Generator:
        """The Generator of `context` (the system's own Context)."""
        return context.get_abstract_state(self.index).get_value()

    def reset(self, context) -> None:
        self.generator(context).bit_generator.state = self._seeded_state

    def normal(self, context, std, size) -> np.ndarray:
        return self.generator(context).standard_normal(size) * std
