"""The closed balance loop, which Drake's `Linearize` cannot take (OSQP inside): its numerical
linearisation around the stance, and the clear error `Linearize` on the controller raises."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from drake_hid.errors import DrakeHidError
from drake_hid.sim.analysis import linearize_balance_loop, linearize_discrete_update
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario

UNSAMPLED = "{plant: {use_sampled_output_ports: false}}"


def test_standing_loop_has_no_growing_mode():
    """momentum_balance (ideal actuators, true state) after 1 s of standing: the central
    differences of the whole Diagram's update (plant, controller's held torques and CoM
    integral; diagnostics left out) have spectral radius at most 1 + 1e-5 (measured
    1 + 1.5e-7: the directions at 1 are held-torque patterns of the double support), and a
    mode other than those within 1e-5 of 1 decays."""
    scenario = load_scenario("diagrams/scenarios.yaml", "momentum_balance", UNSAMPLED)
    built = build_diagram(scenario)
    linear = linearize_balance_loop(built, settle_s=1.0)
    assert linear.jacobian.shape[0] == linear.kept.size
    assert linear.spectral_radius <= 1.0 + 1e-5
    moduli = np.abs(linear.eigenvalues)
    assert np.all(moduli[moduli < 1.0 - 1e-5] < 1.0)
    # the diagnostics are left out: the plant's 41 states, 14 held torques, the CoM integral
    assert linear.kept.size == built.plant.num_multibody_states() + 14 + 3


def test_sampled_plant_is_refused():
    """With the plant's sampled output ports (abstract state stepped by an unrestricted
    update, which the differences would not run) the linearisation raises a DrakeHidError
    naming the scenario key."""
    built = build_diagram(load_scenario("diagrams/scenarios.yaml", "momentum_balance"))
    context = built.diagram.CreateDefaultContext()
    with pytest.raises(DrakeHidError, match="plant.use_sampled_output_ports"):
        linearize_discrete_update(built.diagram, context)


def test_linearize_on_the_controller_raises_a_clear_error():
    """pydrake's `Linearize` on the balance controller raises DrakeHidError naming the
    numerical linearisation (it used to end the process with Drake's failed condition). In a
    subprocess, so that a regression ends that process, not pytest's."""
    code = textwrap.dedent("""
        from pydrake.systems.primitives import Linearize
        from drake_hid.errors import DrakeHidError
        from drake_hid.sim.builder import build_diagram
        from drake_hid.sim.scenario import load_scenario
        built = build_diagram(load_scenario("diagrams/scenarios.yaml", "momentum_balance"))
        controller = built.controller
        context = controller.CreateDefaultContext()
        try:
            Linearize(controller, context)
        except DrakeHidError as error:
            print("DrakeHidError:", error)
    """)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "DrakeHidError:" in result.stdout
    assert "linearize_discrete_update" in result.stdout
