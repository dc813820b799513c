"""HydraulicActuator: equilibrium, pressure bounds, signal checks and the 15 Hz bench."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.actuators.hydraulic import (
    SARCOS_JOINT_KINDS, HydraulicActuator, HydraulicActuatorConfig, HydraulicCore,
    HydraulicJointConfig, sarcos_joint_config)
from drake_hid.actuators.hydraulic import Hydraulic
from drake_hid.actuators.torque_bench import BenchRun, TorqueBench, run_torque_bench
from drake_hid.actuators.tuning import JointLoad, simulate_joint_load
from drake_hid.errors import ScenarioError, SignalError

LEG = ["R_HAA", "R_HFE", "R_HFR", "R_KFE", "R_AR", "R_AFE", "R_AAA"]


def leg_config(**kwargs):
    return HydraulicActuatorConfig(joints=[sarcos_joint_config(n) for n in LEG], **kwargs)


def test_zero_command_at_equal_pressures_holds_still():
    """Zero command, chambers at half supply, free load: |F| < 1e-6 N, drift < 1e-9 rad in 1 s."""
    joints = [sarcos_joint_config(n) for n in LEG]
    loads = [JointLoad(inertia=0.1, spring_frequency=0.0, damping=0.0)] * len(LEG)
    q0 = np.array([0.5 * (j.joint_lower_limit + j.joint_upper_limit) for j in joints])
    out = simulate_joint_load(joints, loads, q0, lambda t: np.zeros(len(LEG)), 1.0)
    force = out["torque"] / np.array([j.moment_arm(q) for j, q in zip(joints, q0)])
    assert np.max(np.abs(force)) < 1e-6
    assert np.max(np.abs(out["q"] - q0)) < 1e-9


def test_leaf_system_zero_command_keeps_pressures_equal():
    """The LeafSystem with fixed zero inputs keeps pa = pb = ps/2 (1e-6 Pa) and torque 0 over 1 s."""
    actuator = HydraulicActuator(leg_config())
    context = actuator.CreateDefaultContext()
    actuator.GetInputPort("desired_torque").FixValue(context, np.zeros(7))
    actuator.GetInputPort("joint_state").FixValue(context, np.zeros(14))
    simulator = Simulator(actuator, context)
    simulator.AdvanceTo(1.0)
    pressures = actuator.GetOutputPort("pressures").Eval(context)
    np.testing.assert_allclose(pressures, 10.5e6, atol=1e-6)
    assert np.max(np.abs(actuator.GetOutputPort("torque").Eval(context))) < 1e-9


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pressures_stay_within_tank_and_supply_under_saturated_commands(sign):
    """Saturated commands against fast piston motion both ways: tank <= p <= supply every tick."""
    actuator = HydraulicActuator(leg_config())
    context = actuator.CreateDefaultContext()
    desired = actuator.GetInputPort("desired_torque")
    state = actuator.GetInputPort("joint_state")
    simulator = Simulator(actuator, context)
    q = np.array([0.5 * (j.joint_lower_limit + j.joint_upper_limit)
                  for j in actuator.config.joints])
    lowest, highest = np.inf, -np.inf
    for k in range(400):
        phase = 1.0 if (k // 50) % 2 == 0 else -1.0
        desired.FixValue(context, sign * phase * 1e4 * np.ones(7))
        # Piston driven against the valve at 5 rad/s (4-9 times any torque-loop speed here).
        state.FixValue(context, np.concatenate([q, -sign * phase * 5.0 * np.ones(7)]))
        simulator.AdvanceTo((k + 1) * 1e-3)
        p = actuator.GetOutputPort("pressures").Eval(context)
        lowest, highest = min(lowest, p.min()), max(highest, p.max())
        assert np.all(np.isfinite(actuator.GetOutputPort("torque").Eval(context)))
    assert lowest >= 0.0 and highest <= 21e6
    # The commands did saturate the chambers.
    assert lowest < 0.5e6 and highest > 20.5e6


def test_non_finite_input_raises_signal_error():
    """A NaN torque command raises SignalError in the update."""
    actuator = HydraulicActuator(leg_config())
    context = actuator.CreateDefaultContext()
    actuator.GetInputPort("desired_torque").FixValue(context, np.full(7, np.nan))
    actuator.GetInputPort("joint_state").FixValue(context, np.zeros(14))
    simulator = Simulator(actuator, context)
    with pytest.raises(SignalError):
        simulator.AdvanceTo(2e-3)


def test_invalid_config_names_the_key():
    """A negative bulk modulus is a ScenarioError naming the key."""
    with pytest.raises(ScenarioError, match="bulk_modulus"):
        HydraulicActuator(HydraulicActuatorConfig(joints=[HydraulicJointConfig(bulk_modulus=-1)]))


def held_joints(integral: bool):
    """Every Sarcos joint kind on a joint held by a 5000 N m/rad spring (critically damped),
    commanded 30 % of the most its piston gives at mid-range; returns (delivered / command over
    the last 0.1 s of 1 s, the run)."""
    joints = [sarcos_joint_config(kind) for kind in SARCOS_JOINT_KINDS]
    if not integral:
        for joint in joints:
            joint.integral_gain = 0.0
    q0 = np.array([0.5 * (j.joint_lower_limit + j.joint_upper_limit) for j in joints])
    stiffness, inertia = 5000.0, 0.05
    load = JointLoad(inertia=inertia, spring_frequency=np.sqrt(stiffness / inertia) / (2 * np.pi),
                     damping=2 * np.sqrt(stiffness * inertia))
    most = np.array([j.moment_arm(q) * j.piston_area_a * j.supply_pressure
                     for j, q in zip(joints, q0)])
    command = 0.3 * most
    out = simulate_joint_load(joints, [load] * len(joints), q0,
                              lambda t: command * (t >= 0.05), 1.0)
    return out["torque"][-100:].mean(axis=0) / command, out


def test_force_loops_deliver_the_commanded_torque_in_steady_state():
    """Issue 17 item 2: with the integral term every joint kind delivers its command within
    0.5 % in steady state (the load cell's mean over the last 0.1 s of a 1 s hold); without it
    (P + D only, as before) each falls short by more than 1 %: the check tells the two apart."""
    with_integral, _ = held_joints(integral=True)
    without, _ = held_joints(integral=False)
    print("\ndelivered / command per kind", dict(zip(SARCOS_JOINT_KINDS, with_integral.round(5))),
          "\nwithout the integral", dict(zip(SARCOS_JOINT_KINDS, without.round(4))))
    np.testing.assert_allclose(with_integral, 1.0, atol=5e-3)
    assert np.all(without < 0.99)


def test_force_loop_integral_does_not_wind_up_against_the_supply():
    """A command the supply cannot give (3x the most the piston gives) for 0.3 s, then one it
    can: the integral stays within its limit (0.05 of the valve's travel) throughout, and 0.5 s
    after the command returns the knee delivers it within 0.5 %. The limit sets that time: the
    excess integral decays with the corner's time constant, 1 / (2 pi 2 Hz) = 80 ms, from 0.05
    to the 3.7e-4 that 0.5 % of the command is worth (Kp 0.5 % 148 N m): 4.9 of them, 0.39 s."""
    joint = sarcos_joint_config("KFE")
    q0 = np.array([0.7])
    most = joint.moment_arm(0.7) * joint.piston_area_a * joint.supply_pressure
    load = JointLoad(inertia=0.05, spring_frequency=np.sqrt(5000.0 / 0.05) / (2 * np.pi),
                     damping=2 * np.sqrt(5000.0 * 0.05))
    config = HydraulicActuatorConfig(joints=[joint], update_period=2.5e-4, substeps=1)
    core = HydraulicCore(config)
    state = core.initial_state(np.zeros(1), q0)
    q, v, integrals, torques = q0.copy(), np.zeros(1), [], []
    for k in range(int(0.9 / 2.5e-4)):
        t = k * 2.5e-4
        command = np.array([3.0 * most if t < 0.3 else 0.3 * most])
        core.step(state, command, q, v)
        torque = core.torque(state, q)
        v += 2.5e-4 * (torque - 5000.0 * (q - q0) - load.damping * v) / load.inertia
        q += 2.5e-4 * v
        integrals.append(state[7])
        torques.append((t, torque[0]))
    assert np.max(np.abs(integrals)) <= joint.integral_limit + 1e-12
    late = np.array([tau for t, tau in torques if t >= 0.8])
    np.testing.assert_allclose(late, 0.3 * most, rtol=5e-3)


def test_knee_bench_15hz_with_and_without_velocity_compensation():
    """Seed's bench, 15 Hz / 5 N m: with compensation ratio within 10 % and lag < 30 deg;
    without, the ratio is below 0.6 (visibly worse)."""
    with_vc = run_torque_bench(
        TorqueBench(), BenchRun(hydraulic=Hydraulic(velocity_compensation=True)))
    without = run_torque_bench(
        TorqueBench(), BenchRun(hydraulic=Hydraulic(velocity_compensation=False)))
    assert abs(with_vc.amplitude_ratio - 1.0) < 0.10
    assert with_vc.phase_lag_deg < 30.0
    assert without.amplitude_ratio < 0.6
    assert without.rms_error_nm > 1.5 * with_vc.rms_error_nm


def test_left_leg_linkages_mirror_the_right_ones():
    """The left leg's ab/adduction joints, whose ranges are the right's negated (HAA
    [-0.25, 0.51] vs [-0.51, 0.25], AAA [-0.26, 0.27] vs [-0.27, 0.26]), get the mirrored
    linkage: r_left(q) = r_right(-q) to 1e-15 m over the range. (AAA, only 0.01 rad off a
    symmetric range, used to keep the right's linkage: a 0.03 m/rad odd term the wrong way,
    about 20 % of its moment arm at the range's ends.) Every other joint keeps the same one."""
    from pydrake.multibody.plant import MultibodyPlant

    from drake_hid.actuators.hydraulic import sarcos_actuator_config
    from drake_hid.robot.model import add_robot

    plant = MultibodyPlant(0.0)
    add_robot(plant, "lower_body")
    plant.Finalize()
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    joints = {j.name: j for j in sarcos_actuator_config(plant, names).joints}
    for kind in ("HAA", "HFE", "HFR", "KFE", "AR", "AFE", "AAA"):
        left, right = joints[f"L_{kind}"], joints[f"R_{kind}"]
        q = np.linspace(right.joint_lower_limit, right.joint_upper_limit, 9)
        mirror = -q if kind in ("HAA", "AAA") else q
        np.testing.assert_allclose([left.moment_arm(x) for x in mirror],
                                   [right.moment_arm(x) for x in q], atol=1e-15, err_msg=kind)


def test_scheduled_velocity_compensation_is_np_interp_per_joint():
    """K_vc(q) from a position schedule (a tuned gains file's) equals np.interp joint by joint
    (1e-12), for schedules of different lengths and angles below, inside and above them; the
    compiled lookup on floats equals, bit for bit, the numpy one AutoDiffXd's object arrays
    take."""
    from drake_hid.actuators.hydraulic import HydraulicActuatorConfig, HydraulicCore

    joints = [sarcos_joint_config(name) for name in ("R_HFE", "R_KFE", "R_AFE")]
    schedules = [([0.0, 0.5, 1.0], [1.0, 2.0, 1.5]), ([0.2, 1.4], [0.7, 0.9]), ([0.1], [1.3])]
    for joint, (positions, gains) in zip(joints, schedules):
        joint.velocity_compensation_positions = positions
        joint.velocity_compensation_gains = gains
    core = HydraulicCore(HydraulicActuatorConfig(joints=joints))
    rng = np.random.default_rng(4)
    for q in [np.array([-1.0, 0.0, 0.1]), np.array([0.5, 1.4, 2.0])] + \
            [rng.uniform(-0.5, 2.0, 3) for _ in range(50)]:
        expected = [np.interp(qi, p, g) for qi, (p, g) in zip(q, schedules)]
        np.testing.assert_allclose(core.velocity_compensation_gain(q), expected, atol=1e-12)
        by_numpy = core.velocity_compensation_gain(q.astype(object)).astype(float)
        np.testing.assert_array_equal(core.velocity_compensation_gain(q), by_numpy)


@pytest.mark.parametrize("kind", ["KFE", "HFE", "AAA"])
@pytest.mark.parametrize("pressures", [(0.5, 0.5), (0.85, 0.2), (0.3, 0.75)])
def test_pressure_scaled_compensation_is_k_x_over_k_u_at_the_chambers_pressures(kind, pressures):
    """With `pressure_scaled_compensation` and the force loop's gains at zero, the valve command
    of a joint moving at constant velocity (0.4 rad/s, mid-range) is K_vc x' with K_vc = k_x / k_u
    at the chambers' pressures, k_u from `HydraulicJointConfig.linearised_force_gains` (the
    small-signal model written apart from the compiled step), to 1e-9 relative; at half-supply
    pressures that is the unscaled K_vc (the schedule's analytic value)."""
    joint = sarcos_joint_config(kind)
    joint.proportional_gain = joint.derivative_gain = joint.integral_gain = 0.0
    joint.velocity_compensation_lead = 0.0
    q = 0.5 * (joint.joint_lower_limit + joint.joint_upper_limit)
    velocity = 0.4
    pa, pb = (share * joint.supply_pressure for share in pressures)
    config = HydraulicActuatorConfig(joints=[joint], substeps=1,
                                     pressure_scaled_compensation=True)
    core = HydraulicCore(config)
    state = core.initial_state()
    state[2], state[3] = pa, pb
    piston_velocity = float(joint.moment_arm(q)) * velocity
    state[6] = piston_velocity  # no acceleration since the last period
    u = np.zeros(1)
    core.step(state, np.zeros(1), np.array([q]), np.array([velocity]), u)
    k_u, k_x = joint.linearised_force_gains(q, pa, pb)
    np.testing.assert_allclose(u[0], k_x / k_u * piston_velocity, rtol=1e-9)
    if pressures == (0.5, 0.5):
        np.testing.assert_allclose(u[0], joint.analytic_velocity_compensation(q)
                                   * piston_velocity, rtol=1e-12)
