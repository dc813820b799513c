"""Helpers shared by the sensors: seeded noise and list-valued config fields."""


import numpy as np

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
    """Gaussian noise from a numpy Generator re-seeded at every simulation start.

    The sensors call `reset` in their initialization event, so one simulation draws the same
    sequence whatever ran before. A system holding one must not be simulated in two contexts
    at the same time (the Generator is a Python attribute, not Drake state).
    """

    def __init__(self, seed: int):
        self.seed = int(seed)
        self.generator = np.random.default_rng(self.seed)

    def reset(self) -> None:
        self.generator = np.random.default_rng(self.seed)

    def normal(self, std, size) -> np.ndarray:
        return self.generator.standard_normal(size) * std
