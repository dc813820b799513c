"""The discrete Butterworth design and the velocity filter of the joint sensors."""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Sine, Multiplexer, ConstantVectorSource

from drake_hid.actuators.tuning import sine_fit
from drake_hid.sensors import JointSensors, JointSensorsConfig
from drake_hid.sensors.filters import (
    ButterworthFilter, butterworth_frequency_response, butterworth_lowpass_coefficients)

PERIOD = 1e-3
CUTOFF = 50.0


def analytic_butterworth(frequency, cutoff=CUTOFF, period=PERIOD):
    """The continuous prototype wc^2/(s^2 + sqrt2 wc s + wc^2), bilinear map with pre-warping."""
    z = np.exp(1j * 2 * np.pi * frequency * period)
    s = (2 / period) * (z - 1) / (z + 1)
    wc = (2 / period) * np.tan(np.pi * cutoff * period)
    return wc ** 2 / (s ** 2 + np.sqrt(2) * wc * s + wc ** 2)


def test_design_matches_bilinear_prototype():
    """The coefficients' response equals the pre-warped bilinear prototype to 1e-12, -3 dB at f_c."""
    b, a = butterworth_lowpass_coefficients(CUTOFF, PERIOD)
    f = np.array([1.0, 10.0, 50.0, 200.0])
    np.testing.assert_allclose(butterworth_frequency_response(b, a, f, PERIOD),
                               analytic_butterworth(f), atol=1e-12)
    assert abs(abs(analytic_butterworth(CUTOFF)) - 2 ** -0.5) < 1e-12


def test_filter_state_update_matches_design_at_10hz():
    """Filtering a 10 Hz sine sample by sample gives the design's gain (1e-4) and phase (0.01 deg)."""
    filt = ButterworthFilter(CUTOFF, PERIOD, channels=2)
    t = np.arange(3000) * PERIOD
    x = np.stack([np.sin(2 * np.pi * 10 * t), np.cos(2 * np.pi * 10 * t)], axis=1)
    y = np.array([filt.step(xi) for xi in x])
    keep = t > 1.0
    amp, ph, _ = sine_fit(t[keep], y[keep], 10.0)
    expected = analytic_butterworth(10.0)
    np.testing.assert_allclose(amp, abs(expected), rtol=1e-4)
    np.testing.assert_allclose(np.degrees(ph - np.array([0, np.pi / 2])),
                               np.degrees(np.angle(expected)), atol=0.01)


def test_joint_velocity_filter_gain_and_phase_at_10hz():
    """JointSensors' velocity of a 10 Hz position sine matches Butterworth x backward difference.

    Expected response to the true velocity: H(z) (1 - 1/z) / (T j w), with H the analytic
    pre-warped bilinear Butterworth. Gain within 0.2 %, phase within 0.2 deg (noise and
    quantisation off).
    """
    f = 10.0
    builder = DiagramBuilder()
    sensors = builder.AddSystem(JointSensors(1, JointSensorsConfig(
        position_resolution=0.0, position_noise_std=0.0)))
    sine = builder.AddSystem(Sine(0.1, 2 * np.pi * f, 0.0, 1))
    # [q; v]: the sensor differentiates q; v only initialises the filter.
    mux = builder.AddSystem(Multiplexer([1, 1]))
    zero = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(sine.get_output_port(0), mux.get_input_port(0))
    builder.Connect(zero.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), sensors.GetInputPort("joint_state"))
    log = LogVectorOutput(sensors.GetOutputPort("measured_velocity"), builder, PERIOD)
    true_log = LogVectorOutput(sine.get_output_port(1), builder, PERIOD)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2.0)
    context = simulator.get_context()
    t = log.FindLog(context).sample_times()
    v = log.FindLog(context).data().T
    v_true = true_log.FindLog(context).data().T
    keep = t > 0.5
    amp, ph, _ = sine_fit(t[keep], v[keep], f)
    amp_true, ph_true, _ = sine_fit(t[keep], v_true[keep], f)
    z = np.exp(1j * 2 * np.pi * f * PERIOD)
    expected = analytic_butterworth(f) * (1 - 1 / z) / (PERIOD * 1j * 2 * np.pi * f)
    # The state output is read before the tick's update: one more sample of delay.
    expected = expected / z
    assert abs(amp[0] / amp_true[0] - abs(expected)) < 2e-3 * abs(expected)
    phase = np.degrees(np.angle(np.exp(1j * (ph[0] - ph_true[0]))))
    assert abs(phase - np.degrees(np.angle(expected))) < 0.2
