"""Fault injection as scenario data, and the run's health limits.

`FaultsConfig` (scenario key `faults`) makes a run meet the failures a controller meets on a
robot, each seeded so that a run is reproduced exactly and a sweep can vary it:

- the cascade's solve reported as failed on a fraction of ticks (`solver_failure_rate`);
- a wrong solution marked as a success on a fraction of ticks (`corrupted_solution_rate`): the
  controller's solution check must catch every one;
- samples dropped (the previous one held) on a fraction of ticks, or stuck over a time window
  (`SampleFaults`): the joint sensors' samples before the state estimator when the scenario has
  one, else the plant state the controller reads;
- the torque command saturating below the model's torque limits (`torque_limit_fraction`; a
  Drake `Saturation` after the controller, before the hydraulic force loops if any).

The solver faults apply to the hierarchical controller; the state faults and the saturation to
any balance controller.

Which ticks fail is a function of the seed and the tick's time only (`FaultSchedule`), not of
state kept between ticks, so that two Contexts of one Diagram see the same faults.

`MonitorConfig` (scenario key `monitor`) sets when a run counts as a fall and how many failed
ticks a run may have before `drake-hid run` exits non-zero.
"""


import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_hid.errors import ScenarioError
from drake_hid.validation import check_integer, check_number


@dataclass
class FaultsConfig:
    """Injected faults (all off by default).

    Attributes:
        seed: Seed of every fault draw (an integer >= 0).
        solver_failure_rate: Fraction of ticks whose cascade solve is reported failed [0, 1].
        corrupted_solution_rate: Fraction of ticks whose solution is replaced by a wrong one
            (every entry of y off by a standard normal draw) still marked as a success [0, 1].
        state_dropout_rate: Fraction of ticks at which the state samples (the joint sensors'
            with an estimator, else the controller's state input) are not refreshed: the
            previous tick's sample is read again [0, 1].
        state_stuck_start_s: Start of a window in which the state input stays at the sample of
            the tick before the window [s]; with state_stuck_duration_s 0 there is none.
        state_stuck_duration_s: Length of that window [s].
        torque_limit_fraction: The torque command saturates at this fraction of the model's
            torque limits, whatever the controller commands (0, 1]; with hydraulic actuators
            the saturation is on their desired torque, before the force loops.
    """

    seed: int = 0
    solver_failure_rate: float = 0.0
    corrupted_solution_rate: float = 0.0
    state_dropout_rate: float = 0.0
    state_stuck_start_s: float = 0.0
    state_stuck_duration_s: float = 0.0
    torque_limit_fraction: float = 1.0

    def any_state_faults(self) -> bool:
        return self.state_dropout_rate > 0 or self.state_stuck_duration_s > 0

    def validate(self, key: str = "faults") -> None:
        """Raises ScenarioError naming the key, the value and what is valid."""
        check_integer(f"{key}.seed", self.seed, minimum=0)
        for name in ("solver_failure_rate", "corrupted_solution_rate", "state_dropout_rate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 <= value <= 1):
                raise ScenarioError(f"{key}.{name} must be a fraction in [0, 1], got {value!r}")
        if self.solver_failure_rate + self.corrupted_solution_rate > 1:
            raise ScenarioError(
                f"{key}.solver_failure_rate + corrupted_solution_rate must be <= 1 (a tick has "
                f"one fault at most), got {self.solver_failure_rate} + "
                f"{self.corrupted_solution_rate}")
        for name in ("state_stuck_start_s", "state_stuck_duration_s"):
            check_number(f"{key}.{name}", getattr(self, name), 0.0)
        fraction = self.torque_limit_fraction
        if not (isinstance(fraction, (int, float)) and math.isfinite(fraction)
                and 0 < fraction <= 1):
            raise ScenarioError(
                f"{key}.torque_limit_fraction must be in (0, 1], got {fraction!r}")


@dataclass
class MonitorConfig:
    """When a run counts as a fall, and how many failed ticks it may have.

    A fall is any robot body but the feet touching the ground, or any of: the pelvis below
    `min_height_fraction` of its initial height or above its initial height by more than
    `max_rise_m` (thrown), the pelvis's z axis tilted beyond `max_tilt_rad` from its initial
    direction, the CoM more than `max_com_distance_m` (horizontally) from the centre of the
    initial support, or no foot touching the ground for longer than `max_airborne_s`. The
    tilt bound is wide: the hip strategy pitches the pelvis (with the welded torso) by up to
    1.66 rad in the push table's torso-back-high 9.5 Ns push, which the robot survives.

    Attributes:
        min_height_fraction: (0, 1).
        max_rise_m: [m] > 0.
        max_tilt_rad: [rad] in (0, pi].
        max_com_distance_m: [m] > 0.
        max_airborne_s: [s] > 0.
        max_failed_tick_fraction: A run with more failed ticks than this fraction of its ticks
            is reported as unhealthy and `drake-hid run` exits with status 3, in [0, 1].
        recovery_hold_s: A push counts as recovered only if the CoM then stays within 1 cm of
            its reference for this long before the run ends; otherwise its recovery is unknown
            [s] >= 0.
        recovery_window_s: A push after which the CoM is still outside 1 cm at the run's end
            counts as not recovered only if the run went on this long after the push ended;
            otherwise its recovery is unknown [s] >= 0.
    """

    min_height_fraction: float = 0.5
    max_rise_m: float = 0.3
    max_tilt_rad: float = 2.0
    max_com_distance_m: float = 0.5
    max_airborne_s: float = 0.2
    max_failed_tick_fraction: float = 0.01
    recovery_hold_s: float = 0.2
    recovery_window_s: float = 2.0

    def validate(self, key: str = "monitor") -> None:
        """Raises ScenarioError naming the key, the value and what is valid."""
        checks = {
            "min_height_fraction": (lambda v: 0 < v < 1, "in (0, 1)"),
            "max_rise_m": (lambda v: v > 0, "> 0 [m]"),
            "max_tilt_rad": (lambda v: 0 < v <= math.pi, "in (0, pi] [rad]"),
            "max_com_distance_m": (lambda v: v > 0, "> 0 [m]"),
            "max_airborne_s": (lambda v: v > 0, "> 0 [s]"),
            "max_failed_tick_fraction": (lambda v: 0 <= v <= 1, "in [0, 1]"),
            "recovery_hold_s": (lambda v: v >= 0, ">= 0 [s]"),
            "recovery_window_s": (lambda v: v >= 0, ">= 0 [s]"),
        }
        for name, (ok, valid) in checks.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and ok(value)):
                raise ScenarioError(f"{key}.{name} must be a finite number {valid}, "
                                    f"got {value!r}")


# Streams of the fault draws: one per kind, so that enabling one kind leaves the others' ticks.
_SOLVER_STREAM, _STATE_STREAM, _CORRUPTION_STREAM = 1, 2, 3


class FaultSchedule:
    """Which ticks fault, as a function of (seed, stream, tick index) only.

    The draws for a block of 4096 ticks are made at once and kept, so that a tick costs an
    index; a Context asking about any time gets the same answer.
    """

    BLOCK = 4096

    def __init__(self, seed: int, stream: int, period_s: float):
        self.seed, self.stream, self.period_s = int(seed), int(stream), float(period_s)
        self._blocks = {}

    def tick(self, time_s: float) -> int:
        return int(round(time_s / self.period_s))

    def uniform(self, time_s: float) -> float:
        """The tick's uniform draw in [0, 1)."""
        k = self.tick(time_s)
        block, offset = divmod(k, self.BLOCK)
        draws = self._blocks.get(block)
        if draws is None:
            rng = np.random.default_rng([self.seed, self.stream, block])
            draws = self._blocks.setdefault(block, rng.random(self.BLOCK))
        return float(draws[offset])

    def normal(self, time_s: float, size: int) -> np.ndarray:
        """A standard normal vector of `size` for the tick (drawn when asked; used rarely)."""
        rng = np.random.default_rng([self.seed, self.stream, 1 << 20, self.tick(time_s)])
        return rng.standard_normal(size)


class SolverFaults:
    """The controller's side of `FaultsConfig`: for a tick, whether its solve is to be
    reported failed, and a corrupted y for the ticks chosen to get one."""

    def __init__(self, config: FaultsConfig, period_s: float):
        self.config = config
        self.enabled = config.solver_failure_rate > 0 or config.corrupted_solution_rate > 0
        self._draw = FaultSchedule(config.seed, _SOLVER_STREAM, period_s)
        self._noise = FaultSchedule(config.seed, _CORRUPTION_STREAM, period_s)

    def fault(self, time_s: float) -> str:
        """'' (none), 'failure' or 'corruption' for the tick at `time_s`."""
        if not self.enabled:
            return ""
        u = self._draw.uniform(time_s)
        if u < self.config.solver_failure_rate:
            return "failure"
        if u < self.config.solver_failure_rate + self.config.corrupted_solution_rate:
            return "corruption"
        return ""

    def corrupt(self, time_s: float, y: np.ndarray) -> None:
        """Makes y wrong in place: every entry off by a standard normal draw."""
        y += self._noise.normal(time_s, y.size)


class SampleFaults(LeafSystem):
    """Passes a vector signal through, with dropped and stuck samples at a period.

    Input port `signal`, output port `signal`. At a dropped tick (`state_dropout_rate`) the
    output is the value it had at the previous tick; within the stuck window it stays at the
    value of the tick before the window; otherwise it is the input. The first tick (t = 0, at
    initialisation too) always passes the input. The value kept is discrete state, stored at
    each tick; the output is a direct function of the input, that state and the time, so that a
    system reading it at initialisation sees the signal itself.
    """

    def __init__(self, size: int, config: FaultsConfig, period_s: float):
        super().__init__()
        self.config = config
        self._schedule = FaultSchedule(config.seed, _STATE_STREAM, period_s)
        self._input = self.DeclareVectorInputPort("signal", size)
        self._held = self.DeclareDiscreteState(size)
        self.DeclareVectorOutputPort("signal", size, self._calc)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)

    def holds(self, time_s: float) -> bool:
        """Whether the tick at `time_s` keeps the previous value (dropped, or stuck). The
        first tick never does: there is no earlier value to keep."""
        config = self.config
        # Compared as tick indices: the Simulator's time is a sum of steps, not k * period.
        tick = self._schedule.tick
        if tick(time_s) <= 0:
            return False
        if config.state_stuck_duration_s > 0 and tick(config.state_stuck_start_s) <= \
                tick(time_s) < tick(config.state_stuck_start_s + config.state_stuck_duration_s):
            return True
        return config.state_dropout_rate > 0 and \
            self._schedule.uniform(time_s) < config.state_dropout_rate

    def _value(self, context):
        if self.holds(context.get_time()):
            return context.get_discrete_state(self._held).get_value()
        return self._input.Eval(context)

    def _calc(self, context, output):
        output.SetFromVector(self._value(context))

    def _initialize(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._held).SetFromVector(self._input.Eval(context))

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._held).SetFromVector(self._value(context))


__all__ = ["FaultsConfig", "MonitorConfig", "FaultSchedule", "SolverFaults", "SampleFaults"]
