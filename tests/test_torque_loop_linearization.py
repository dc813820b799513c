"""Drake's `Linearize` on the hydraulic torque loop: the actuator's scalar-generic step against the
compiled one, the linear model against finite differences of the float Diagram's update, and its
15 Hz response against the simulated bench's."""


import numpy as np
import pytest

from drake_hid.actuators.hydraulic import (
    HydraulicActuatorConfig, HydraulicCore, sarcos_joint_config)
from drake_hid.actuators.torque_bench import (
    BenchRun, TorqueBench, _bench_simulator, linearize_torque_loop, run_torque_bench)
from drake_hid.sim.analysis import linearize_discrete_update

SETTLE_S = 2.0


@pytest.mark.parametrize("pressure_scaled", [False, True])
def test_scalar_step_equals_compiled_step(pressure_scaled):
    """`HydraulicCore.step_scalar` (plain Python, what AutoDiffXd runs) equals the compiled
    `step` on floats to 1e-12 of each state's scale, over 50 random periods of three joints."""
    config = HydraulicActuatorConfig(
        joints=[sarcos_joint_config(kind) for kind in ("KFE", "HFE", "AFE")],
        pressure_scaled_compensation=pressure_scaled)
    core = HydraulicCore(config)
    rng = np.random.default_rng(0)
    q0 = np.array([0.7, 0.1, 0.2])
    state = core.initial_state(np.array([20.0, -30.0, 5.0]), q0)
    for _ in range(50):
        torque, q, v = rng.normal(0, 30, 3), q0 + rng.normal(0, 0.05, 3), rng.normal(0, 1, 3)
        scalar_state, scalar_u = core.step_scalar(state.copy(), torque, q, v)
        u = np.zeros(3)
        core.step(state, torque, q, v, u)
        scale = np.maximum(np.abs(state), 1.0)
        assert np.max(np.abs(np.array(scalar_state) - state) / scale) <= 1e-12
        assert np.max(np.abs(np.array(scalar_u) - u)) <= 1e-12


@pytest.fixture(scope="module")
def linearization():
    return linearize_torque_loop(TorqueBench(), settle_s=SETTLE_S)


@pytest.fixture(scope="module")
def finite_differences():
    """Central differences of the float bench Diagram's whole update (the compiled actuator
    step and the plant), at the same operating point, with A, B, C in the Diagram's order."""
    config = TorqueBench(amplitude_nm=0.0)
    simulator, parts = _bench_simulator(config, BenchRun(use_sampled_output_ports=False))
    simulator.AdvanceTo(SETTLE_S)
    diagram, root = simulator.get_system(), simulator.get_mutable_context()
    update = linearize_discrete_update(diagram, root)
    # B: the hold torque is the ConstantVectorSource's parameter.
    hold = diagram.GetSubsystemByName("hold_torque")
    hold_context = hold.GetMyMutableContextFromRoot(root)

    def set_command(value):
        # get_mutable_* invalidates the caches when called, so once per change
        hold.get_mutable_source_value(hold_context).SetAtIndex(0, value)

    command = hold.get_source_value(hold_context).GetAtIndex(0)
    step = 1e-3
    columns = []
    for sign in (1.0, -1.0):
        set_command(command + sign * step)
        values = diagram.EvalUniquePeriodicDiscreteUpdate(root)
        columns.append(np.concatenate([values.get_vector(i).CopyToVector()
                                       for i in range(values.num_groups())]))
    set_command(command)
    B = (columns[0] - columns[1]) / (2 * step)
    # C: the load-cell torque over the state.
    actuator = parts["actuator"]
    port = actuator.GetOutputPort("measured_torque")
    x0 = update.state.copy()
    C = np.zeros(x0.size)
    for j in range(x0.size):
        h = max(1e-6 * abs(x0[j]), 1e-7)
        values = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * h
            for i, part in update.group_slices.items():
                root.SetDiscreteState(i, x[part])
            values.append(port.Eval(actuator.GetMyContextFromRoot(root))[0])
        C[j] = (values[0] - values[1]) / (2 * h)
    for i, part in update.group_slices.items():
        root.SetDiscreteState(i, x0[part])
    return update, B, C


def _diagram_order(linearization, update):
    """Indices that reorder the linearisation's [actuator; plant] state as the Diagram's
    groups (plant, then actuator)."""
    na = linearization.actuator_from_command.A().shape[0]
    plant_part, actuator_part = update.group_slices[0], update.group_slices[1]
    assert actuator_part.stop - actuator_part.start == na
    order = np.empty(linearization.A.shape[0], int)
    order[plant_part] = np.arange(na, linearization.A.shape[0])
    order[actuator_part] = np.arange(na)
    return order


def test_linearize_matches_finite_differences(linearization, finite_differences):
    """The loop closed from Drake's `Linearize` (AutoDiffXd through `step_scalar` and the
    plant) equals central differences of the float Diagram's update (compiled step): A, B and
    C in the states' own scales, S^-1 M S with S = diag(max(|x|, 1)), to 1e-6 of each matrix's
    largest entry (measured 1e-9); D = 0 (the load cell reads the state)."""
    update, B_fd, C_fd = finite_differences
    order = _diagram_order(linearization, update)
    A = linearization.A[np.ix_(order, order)]
    B = linearization.B[order, 0]
    C = linearization.C[0, order]
    scale = np.maximum(np.abs(update.state), 1.0)
    A_scaled = A * scale[None, :] / scale[:, None]
    A_fd_scaled = update.jacobian * scale[None, :] / scale[:, None]
    assert np.max(np.abs(A_scaled - A_fd_scaled)) <= 1e-6 * np.max(np.abs(A_fd_scaled))
    assert np.max(np.abs((B - B_fd) / scale)) <= 1e-6 * np.max(np.abs(B_fd / scale))
    assert np.max(np.abs((C - C_fd) * scale)) <= 1e-6 * np.max(np.abs(C_fd * scale))
    assert np.all(linearization.D == 0.0)
    # the same modes: spectral radii to 1e-8
    assert abs(max(abs(np.linalg.eigvals(linearization.A))) - update.spectral_radius) <= 1e-8


def test_operating_point_is_near_equilibrium(linearization):
    """After 2 s at the hold torque the parts' updates move each state by at most 1e-3 of its
    scale (the leg's slow, lightly damped swing is still decaying), and the loop has unit DC
    gain to 1e-5 (the force loop's integral)."""
    assert linearization.equilibrium_residual <= 1e-3
    gain, lag = linearization.gain_and_lag(0.0)
    assert abs(gain - 1.0) <= 1e-5 and abs(lag) <= 1e-6


def test_15hz_response_beside_the_simulated_bench(linearization):
    """The linear model's 15 Hz gain and lag against the simulated bench (plant without sampled
    ports, as linearised). At 0.1 N m the simulation is nearly linear: gain within 0.5 %, lag
    within 1 deg. At the seed's 5 N m the amplitude's nonlinearity shows (the spool crosses
    null, where the metering edges switch, and the orifices' square-root law): gain within
    1.5 %, lag within 2.5 deg, with and without the sampled ports (measured: 1.043 and 20.9 deg
    beside 1.031 / 22.8 and 1.039 / 22.6)."""
    gain, lag = linearization.gain_and_lag(15.0)
    small = run_torque_bench(TorqueBench(amplitude_nm=0.1),
                             BenchRun(use_sampled_output_ports=False))
    assert abs(gain / small.amplitude_ratio - 1.0) <= 0.005
    assert abs(lag - small.phase_lag_deg) <= 1.0
    seed = run_torque_bench(TorqueBench(amplitude_nm=5.0),
                            BenchRun(use_sampled_output_ports=False))
    assert abs(gain / seed.amplitude_ratio - 1.0) <= 0.015
    assert abs(lag - seed.phase_lag_deg) <= 2.5
    # the measured figure (docs/results/torque_tracking.md: 1.039, 22.6 deg), sampled ports
    measured = run_torque_bench(TorqueBench())
    assert abs(gain / measured.amplitude_ratio - 1.0) <= 0.015
    assert abs(lag - measured.phase_lag_deg) <= 2.5
