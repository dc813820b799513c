"""The seed's 15 Hz / 5 N m torque-tracking test as a scenario (`torque_tracking_15hz`)."""

import pytest

from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario


def run(text="{}"):
    return run_scenario(load_scenario("diagrams/scenarios.yaml", "torque_tracking_15hz", text))


def test_tracking_with_velocity_compensation_meets_the_seed_target():
    """With velocity compensation the load-cell torque tracks the 15 Hz, 5 N m sine with an
    amplitude within 10 % of the command and a phase lag under 30 degrees (sine fit after the
    settling time, against the commanded sine)."""
    summary = run().summary
    assert abs(summary["torque_amplitude_ratio"] - 1.0) <= 0.10
    assert 0.0 <= summary["torque_phase_lag_deg"] < 30.0


def test_tracking_without_velocity_compensation_is_worse():
    """Without velocity compensation the amplitude error and the RMS error are both larger than
    with it (the seed's point that the compensation is key); the amplitude error by at least a
    factor 2."""
    with_compensation = run().summary
    without = run("{actuator: !Hydraulic {velocity_compensation: false}}").summary
    error_with = abs(with_compensation["torque_amplitude_ratio"] - 1.0)
    error_without = abs(without["torque_amplitude_ratio"] - 1.0)
    assert error_without >= 2.0 * error_with
    assert without["torque_rms_error_nm"] > with_compensation["torque_rms_error_nm"]


def test_the_bench_uses_the_scenarios_hydraulic_settings(tmp_path):
    """`hydraulic.gains_file` and `hydraulic.substeps` reach the bench's piston (they were
    once ignored): zero force-loop gains leave the load cell at the hold torque, so the
    fitted amplitude ratio falls from about 1 to under 0.05; 20 sub-steps instead of 4 move
    the fit (the force loop runs at 20 kHz)."""
    gains = tmp_path / "zero.yaml"
    gains.write_text("joints:\n  - name: KFE\n    proportional_gain: 0.0\n"
                     "    derivative_gain: 0.0\n    velocity_compensation_positions: [0.0, 1.0]\n"
                     "    velocity_compensation_gains: [0.0, 0.0]\n")
    default = run().summary
    zero = run(f"{{actuator: !Hydraulic {{gains_file: '{gains}'}}}}").summary
    fine = run("{actuator: !Hydraulic {substeps: 20}}").summary
    assert default["torque_amplitude_ratio"] > 0.9
    assert zero["torque_amplitude_ratio"] < 0.05
    assert fine["torque_rms_error_nm"] != pytest.approx(default["torque_rms_error_nm"], rel=1e-6)


@pytest.mark.parametrize("sampled", [True, False])
def test_the_bench_builds_its_plant_with_the_scenarios_output_port_mode(sampled, monkeypatch):
    """`plant.use_sampled_output_ports` reaches the bench's MultibodyPlant as it does the
    balance diagrams' (it used to be dropped: only the time step was passed)."""
    from drake_hid.actuators.torque_bench import build_torque_bench, run_torque_bench
    from drake_hid.sim import simulation

    built = []

    def spy(config, run):
        diagram, parts = build_torque_bench(config, run)
        built.append(parts["plant"].has_sampled_output_ports())
        return run_torque_bench(config, run)

    monkeypatch.setattr(simulation, "run_torque_bench", spy)
    summary = run(f"{{plant: {{use_sampled_output_ports: {str(sampled).lower()}}}}}").summary
    assert built == [sampled]
    assert abs(summary["torque_amplitude_ratio"] - 1.0) <= 0.10
