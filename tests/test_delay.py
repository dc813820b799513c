"""SampleDelay and the scenario's delay_ticks: the robot's one tick between a state and the
torques made from it."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.sim.delay import SampleDelay
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario


@pytest.mark.parametrize("ticks", [1, 3])
def test_the_output_is_the_input_sampled_ticks_periods_earlier(ticks):
    """Input k at tick k: a system updating at tick k reads the sample of tick k - ticks (the
    initial value before there is one), exactly. Read here just after tick k - 1's update,
    which is what tick k's readers see."""
    delay = SampleDelay([7.0, -7.0], ticks, 1e-3)
    context = delay.CreateDefaultContext()
    simulator = Simulator(delay, context)
    for k in range(8):
        if k > 0:
            simulator.AdvanceTo((k - 1) * 1e-3 + 5e-4)  # tick k - 1's update done
        out = delay.get_output_port().Eval(context)
        expected = [7.0, -7.0] if k - ticks < 0 else [k - ticks, 2.0 * (k - ticks)]
        np.testing.assert_array_equal(out, expected, err_msg=f"tick {k}")
        delay.get_input_port().FixValue(context, [k, 2.0 * k])


def test_one_tick_of_delay_is_the_unsampled_plants_timing():
    """Independent check of the timing: with ideal actuators on the true state, delay_ticks: 1
    (the controller reads the state of its tick, sampled after the plant's step of the tick
    before) gives the same run as the plant's unsampled output ports (the controller reads the
    state beside the plant's step), a push included: states equal to 1e-9."""
    push = ("pushes: [{body: torso, start_s: 0.2, duration_s: 0.033, force_W: [150, 0, 0], "
            "p_BoBq_B: [0, 0, 0.1]}], duration_s: 0.6")
    delayed = run_scenario(load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                                         f"{{delay_ticks: 1, {push}}}"))
    unsampled = run_scenario(load_scenario(
        "diagrams/scenarios.yaml", "momentum_balance",
        f"{{plant: {{use_sampled_output_ports: false}}, {push}}}"))
    undelayed = run_scenario(load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                                           f"{{{push}}}"))
    a, b, c = (r.logs["state"] for r in (delayed, unsampled, undelayed))
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    # and the delay is there: without it the run differs by more than 1e-6
    assert np.abs(a - c).max() > 1e-6


@pytest.mark.parametrize("value", [-1, 1.5, "one"])
def test_a_bad_delay_names_the_key(value):
    from drake_hid.errors import ScenarioError
    with pytest.raises(ScenarioError, match="delay_ticks must be an integer"):
        load_scenario("diagrams/scenarios.yaml", "momentum_balance", f"{{delay_ticks: {value}}}")
