"""Identification of k_u, k_x, the gains file, and the tuning's admissibility rule."""

import numpy as np

from drake_hid.actuators.hydraulic import HydraulicActuatorConfig, sarcos_joint_config
from drake_hid.actuators.tuning import (
    SARCOS_JOINT_LOADS, TunedActuatorGains, TunedJointGains, fit_force_gains, identify_joint,
    torque_bandwidth, tune_joint)


def test_fit_recovers_known_gains_from_simulated_excitation():
    """Fdot = k_u u - k_x xdot simulated with known gains, noisy force: both within 5 %."""
    rng = np.random.default_rng(7)
    k_u, k_x = 1.2e7, 1.5e7
    period, steps = 1e-4, 20000
    mass, stiffness = 5.0, 2e4
    u = np.convolve(rng.standard_normal(steps), np.ones(50) / 50, mode="same") * 0.01
    force = np.zeros(steps)
    x = np.zeros(steps)
    xdot = np.zeros(steps)
    for i in range(1, steps):
        # Piston on a mass-spring load driven by the actuator force (semi-implicit Euler).
        xdot[i] = xdot[i - 1] + period * (force[i - 1] - stiffness * x[i - 1]) / mass
        x[i] = x[i - 1] + period * xdot[i]
        force[i] = force[i - 1] + period * (k_u * u[i - 1] - k_x * xdot[i])
    force_measured = force + rng.standard_normal(steps) * 0.5
    fit_u, fit_x, _ = fit_force_gains(force_measured, u, xdot, period)
    assert abs(fit_u / k_u - 1) < 0.05
    assert abs(fit_x / k_x - 1) < 0.05


def test_identification_on_hydraulic_model_is_near_the_linearisation():
    """On the knee's hydraulic model, k_x within 10 % and k_u within 15 % of the small-signal
    values at half supply (the excitation moves the pressures and the joint off that point)."""
    joint = sarcos_joint_config("R_KFE")
    q = np.array([1.0])
    k_u, k_x, _ = identify_joint(joint, SARCOS_JOINT_LOADS["KFE"], q, seed=3)
    lin_u, lin_x = joint.linearised_force_gains(1.0)
    assert abs(k_x[0] / lin_x - 1) < 0.10
    assert abs(k_u[0] / lin_u - 1) < 0.15


def test_identified_velocity_compensation_matches_the_analytic_value_on_every_leg_joint():
    """K_vc = k_x / k_u identified at the tuner's five positions is within 0.5 % of the analytic
    value on every leg joint kind (at most 0.22 % measured; the regressors sampled at the
    central difference's midpoint instead of averaged over its window give 0.5-0.75 %). It was
    4-24 % above on the hips and up to 17 % on the knee: the joint-level model's resonance grew
    into a tank-to-supply limit cycle, and the fit lacked the valve's flow-pressure term."""
    from drake_hid.actuators.hydraulic import SARCOS_JOINT_KINDS
    for kind, load in SARCOS_JOINT_LOADS.items():
        assert kind in SARCOS_JOINT_KINDS
        joint = sarcos_joint_config(kind)
        positions = np.linspace(joint.joint_lower_limit, joint.joint_upper_limit, 7)[1:-1]
        k_u, k_x, _ = identify_joint(joint, load, positions)
        analytic = np.array([joint.analytic_velocity_compensation(q) for q in positions])
        np.testing.assert_allclose(k_x / k_u, analytic, rtol=0.005, err_msg=kind)


def test_open_loop_joint_model_damps_the_hydraulic_resonance():
    """The knee's joint-level model with the force loop open, after a 5 ms valve pulse: the
    force oscillation decays and the chambers stay near half supply (the load taking the torque
    of the pressures before their step made the coupling forward Euler, and the resonance grew
    from 0.5 to 16 kN peak to peak with the chambers at tank and supply)."""
    from drake_hid.actuators.tuning import simulate_joint_load
    joint, load = sarcos_joint_config("KFE"), SARCOS_JOINT_LOADS["KFE"]
    out = simulate_joint_load([joint], [load], np.array([1.0]), lambda t: np.zeros(1), 1.0,
                              open_loop_valve=lambda t: np.array([1e-3 if t < 5e-3 else 0.0]))
    force = out["torque"][:, 0] / joint.moment_arm(out["q"][:, 0])
    assert np.ptp(force[-100:]) < 0.5 * np.ptp(force[10:110])
    pressures = out["pressures"] / joint.supply_pressure
    assert np.all(np.abs(pressures - 0.5) < 0.05)


def test_gains_file_round_trip_and_apply(tmp_path):
    """to_file / from_file keep every field; apply sets the gains on joints of that kind."""
    gains = TunedActuatorGains(joints=[TunedJointGains(
        name="KFE", proportional_gain=1e-3, derivative_gain=1e-7,
        velocity_compensation_positions=[0.1, 1.0], velocity_compensation_gains=[1.2, 1.3])])
    path = tmp_path / "gains.yaml"
    gains.to_file(str(path))
    loaded = TunedActuatorGains.from_file(str(path))
    assert loaded == gains
    config = HydraulicActuatorConfig(joints=[sarcos_joint_config("L_KFE"),
                                             sarcos_joint_config("L_AFE")])
    tuned = loaded.apply(config)
    assert tuned.joints[0].proportional_gain == 1e-3
    assert tuned.joints[0].velocity_compensation_gains == [1.2, 1.3]
    assert tuned.joints[1].proportional_gain == config.joints[1].proportional_gain


def test_bandwidth_interpolates_the_minus_3db_crossing():
    """A first-order response with a 40 Hz pole gives a 40 Hz bandwidth (2 % with 30 points)."""
    f = np.geomspace(1, 400, 30)
    ratio = 1 / np.abs(1 + 1j * f / 40.0)
    bandwidth, peak = torque_bandwidth(f, ratio)
    assert abs(bandwidth / 40.0 - 1) < 0.02
    assert peak <= 0.0


def test_spool_response_is_the_spool_at_the_end_of_each_period(monkeypatch):
    """`spool_response`'s sample k is the valve spool at the end of period k, where the force and
    velocity samples it is regressed with are taken: recorded from the hydraulic core's own
    state while `simulate_joint_load` runs the open-loop excitation (1e-15 m; it was one period
    late, off by up to half the spool's RMS, which biased K_vc by up to 3.5 %)."""
    from drake_hid.actuators import tuning as actuator_tuning
    from drake_hid.actuators.hydraulic import HydraulicCore

    joint, load = sarcos_joint_config("R_AFE"), SARCOS_JOINT_LOADS["AFE"]
    substeps = 4
    valve = actuator_tuning._excitation(1, 0, 1e-3, 0.003, 5.0)
    spool_at_end, calls, step = [], [0], HydraulicCore.step

    def recording_step(self, state, *args, **kwargs):
        result = step(self, state, *args, **kwargs)
        calls[0] += 1
        if calls[0] % substeps == 0:
            spool_at_end.append(float(state[0]))
        return result

    monkeypatch.setattr(HydraulicCore, "step", recording_step)
    out = actuator_tuning.simulate_joint_load([joint], [load], np.array([0.08]),
                                              lambda t: np.zeros(1), 0.5, substeps=substeps,
                                              open_loop_valve=valve)
    monkeypatch.undo()
    spool = actuator_tuning.spool_response(joint, out["valve_command"], 1e-3)[:, 0]
    assert np.sqrt(np.mean(np.square(spool_at_end))) > 1e-3
    np.testing.assert_allclose(spool, spool_at_end, rtol=0, atol=1e-15)


def test_tuned_knee_gains_do_not_degrade_the_15hz_bench(tmp_path):
    """The knee's tuned gains, written to a gains file and used by the seed's 15 Hz / 5 N m
    bench, track at least as well as the hand-set ones (RMS error within 5 %, amplitude ratio
    within 0.9-1.1). Judged at q0 only, the tuner once picked an identified K_vc schedule
    4-10 % above the analytic value (a biased identification since fixed) and past the loop's
    over-compensation cliff at the stance's 0.7 rad: ratio 0.86, RMS 5.2 N m against 1.4."""
    from drake_hid.sim.scenario import load_scenario
    from drake_hid.sim.simulation import run_scenario
    from drake_hid.actuators.torque_bench import leg_joint_loads

    joint = sarcos_joint_config("L_KFE")
    tuned = tune_joint(joint, leg_joint_loads(["L_KFE"])["L_KFE"])
    path = tmp_path / "gains.yaml"
    TunedActuatorGains(joints=[tuned]).to_file(str(path))

    def bench(text):
        return run_scenario(load_scenario("diagrams/scenarios.yaml", "torque_tracking_15hz",
                                          text)).summary

    hand = bench("{}")
    with_tuned = bench(f"{{actuator: !Hydraulic {{gains_file: '{path}'}}}}")
    assert with_tuned["torque_rms_error_nm"] <= 1.05 * hand["torque_rms_error_nm"]
    assert abs(with_tuned["torque_amplitude_ratio"] - 1.0) <= 0.1


def test_joint_loads_are_the_distal_bodies_inertia_about_each_axis():
    """A joint's load (the fixed-base mass matrix's diagonal entry) against the spatial inertia
    of the bodies outboard of it, about the joint's axis through its frame (Drake's
    CalcSpatialInertia, a second computation): within 1e-9 kg m^2 for a leg, the torso and an
    arm joint. A torso joint of the 25-DoF model carries the arms: its load exceeds the lower
    body's by more than 0.1 kg m^2."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import JointIndex
    from drake_hid.actuators.torque_bench import leg_joint_loads
    from drake_hid.robot.model import BASE_LINK, add_robot, nominal_joint_positions

    names = ["R_KFE", "B_TFE", "L_SFE", "R_EB"]
    loads = leg_joint_loads(names, variant="25dof")
    plant = MultibodyPlant(0.0)
    instance = add_robot(plant, variant="25dof", weld_torso=False)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, instance))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for name, value in nominal_joint_positions("25dof").items():
        if plant.HasJointNamed(name):
            plant.GetJointByName(name).set_angle(context, value)
    for name in names:
        joint = plant.GetJointByName(name)
        outboard = plant.GetBodiesKinematicallyAffectedBy([joint.index()])
        frame = joint.frame_on_child()
        inertia = plant.CalcSpatialInertia(context, frame, outboard)
        axis = joint.revolute_axis()
        about_axis = axis @ inertia.CalcRotationalInertia().CopyToFullMatrix3() @ axis
        # The rotor's reflected inertia sits on the joint's diagonal, not in a body.
        actuator = next(plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()
                        if plant.get_joint_actuator(i).joint().index() == joint.index())
        reflected = actuator.default_reflected_inertia()
        assert abs(loads[name].inertia - (about_axis + reflected)) <= 1e-9, name
    lower = leg_joint_loads(["B_TFE"])
    assert loads["B_TFE"].inertia > lower["B_TFE"].inertia + 0.1
