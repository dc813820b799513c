"""The robot's loop delay: the controller reads the state a whole number of ticks late.

On the robot the state measured at one tick reaches the controller, and its torques the
actuators, a tick later. `SampleDelay` models that delay on the controller's state input. It
leaves the plant's and the actuators' coupling alone: with the plant's sampled output ports
(Drake's default) the hydraulic actuators integrate each period with the joint velocity the
plant moves with over it. Delaying through `plant.use_sampled_output_ports: false` instead makes
that coupling explicit (the actuators step with the velocity one period old, against the stiff
chambers) and it destabilised the unloaded ankle of a foot rolling on its edge: on the seed's
loop the torso-right 9.5 Ns push fell at 2.4 s with it, and stands with this delay
(docs/results/seed_loop.md).
"""


import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class SampleDelay(LeafSystem):
    """A vector signal sampled every `period_s` and output `ticks` samples later.

    Input port `signal`, output port `signal` (a state output: no direct feedthrough). The
    samples are discrete state, all `initial` before the first update, so that a system reading
    the output at initialisation sees `initial` (the run's initial state), not zeros.

    Args:
        initial: The signal's value before the run (its size is the signal's).
        ticks: Samples of delay, >= 1.
        period_s: The sampling period (the controller's tick).
    """

    def __init__(self, initial, ticks: int, period_s: float):
        super().__init__()
        initial = np.asarray(initial, dtype=float)
        if int(ticks) != ticks or ticks < 1:
            raise ValueError(f"SampleDelay needs ticks >= 1, got {ticks}")
        self.ticks = int(ticks)
        self.size = n = initial.size
        self._input = self.DeclareVectorInputPort("signal", n)
        # [oldest, ..., newest]: the output is the oldest sample.
        self._samples = self.DeclareDiscreteState(BasicVector(np.tile(initial, self.ticks)))
        if self.ticks == 1:
            # the one sample is the whole group: Drake's own state output (no Python per tick)
            self.DeclareStateOutputPort("signal", self._samples)
        else:
            self.DeclareVectorOutputPort("signal", n, self._calc,
                                         prerequisites_of_calc={self.xd_ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)

    def _calc(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._samples).value()[:self.size])

    def _update(self, context, discrete_state):
        samples = discrete_state.get_mutable_vector(self._samples).get_mutable_value()
        n = self.size
        samples[:-n] = context.get_discrete_state(self._samples).value()[n:]
        samples[-n:] = self._input.Eval(context)
