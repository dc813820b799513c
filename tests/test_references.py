"""Tier 1/2: the reference vector and its source (drake_hid.control.references)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.control.references import (
    ComSine, Keyframe, ReferenceConfig, ReferenceLayout, ReferenceSource)
from drake_hid.errors import ScenarioError

INITIAL_COM = np.array([0.01, 0.0, 0.85])
KEYFRAMES = [
    Keyframe(time_s=0.5, com_offset_m=[0.0, 0.04, -0.02], force_share=[0.8, 0.2]),
    Keyframe(time_s=1.5, com_offset_m=[0.0, 0.08, -0.02], force_share=[1.0, 0.0],
             right_foot_offset_m=[0.0, 0.0, 0.0]),
    Keyframe(time_s=2.0, com_offset_m=[0.0, 0.08, -0.02], force_share=[1.0, 0.0],
             contact=[True, False], right_foot_offset_m=[0.02, 0.0, 0.05]),
    Keyframe(time_s=3.0, com_offset_m=[0.01, 0.06, -0.01], force_share=[1.0, 0.0],
             contact=[True, False], right_foot_offset_m=[0.05, -0.01, 0.1],
             left_hand_offset_m=[0.2, 0.05, 0.3]),
    Keyframe(time_s=4.0, com_offset_m=[0.01, 0.06, -0.01], force_share=[1.0, 0.0],
             contact=[True, False], right_foot_offset_m=[0.05, -0.01, 0.1],
             left_hand_offset_m=[0.1, 0.0, 0.1], right_hand_offset_m=[0.15, -0.05, 0.2]),
]
LAYOUT = ReferenceLayout(2)


def source(keyframes=KEYFRAMES, sine=None):
    config = ReferenceConfig(keyframes=list(keyframes), com_sine=sine or ComSine())
    return ReferenceSource(config, INITIAL_COM)


def at(src, t):
    return src.evaluate(t).copy()


def blended(src):
    """The blended channels: CoM, force shares, both foot and both hand offsets (positions)."""
    lay = LAYOUT
    return lambda r: np.r_[r[lay.com_position], r[lay.force_share], r[lay.foot_offset[0]],
                           r[lay.foot_offset[1]], r[lay.hand_offset[0]], r[lay.hand_offset[1]]]


def test_layout_is_contiguous():
    """The layout's slices tile [0, size) without gaps or overlaps
    (9 + 2 + 2 + 2 x 9 feet + 2 x 9 hands = 49)."""
    lay = ReferenceLayout(2)
    used = np.zeros(lay.size, dtype=int)
    for s in [lay.com_position, lay.com_velocity, lay.com_acceleration, lay.contact,
              lay.force_share, *lay.foot_offset, *lay.foot_velocity, *lay.foot_acceleration,
              *lay.hand_offset, *lay.hand_velocity, *lay.hand_acceleration]:
        used[s] += 1
    assert lay.size == 49 and np.all(used == 1)


def test_keyframe_values_are_reached_and_blending_is_continuous():
    """At each keyframe time the positions equal the keyframe's values (1e-12), with zero
    velocity and acceleration there (quintic: 1e-9); across every keyframe the positions change
    by at most 1e-9 over +-1e-9 s (continuous). Before the first keyframe the blend starts from
    the defaults at t = 0; after the last it holds."""
    src = source()
    lay = LAYOUT
    for frame in KEYFRAMES:
        r = at(src, frame.time_s)
        np.testing.assert_allclose(r[lay.com_position], INITIAL_COM + frame.com_offset_m,
                                   atol=1e-12)
        np.testing.assert_allclose(r[lay.force_share], frame.force_share, atol=1e-12)
        np.testing.assert_allclose(r[lay.foot_offset[1]], frame.right_foot_offset_m, atol=1e-12)
        np.testing.assert_allclose(r[lay.hand_offset[0]], frame.left_hand_offset_m, atol=1e-12)
        np.testing.assert_allclose(r[lay.hand_offset[1]], frame.right_hand_offset_m, atol=1e-12)
        for s in [lay.com_velocity, lay.com_acceleration, *lay.foot_velocity,
                  *lay.foot_acceleration, *lay.hand_velocity, *lay.hand_acceleration]:
            np.testing.assert_allclose(r[s], 0.0, atol=1e-9)
        before, after = at(src, frame.time_s - 1e-9), at(src, frame.time_s + 1e-9)
        np.testing.assert_allclose(blended(src)(before), blended(src)(after), atol=1e-9)
    r0 = at(src, 0.0)
    np.testing.assert_allclose(r0[lay.com_position], INITIAL_COM, atol=1e-12)
    np.testing.assert_allclose(r0[lay.force_share], [0.5, 0.5], atol=1e-12)
    late = at(src, 10.0)
    np.testing.assert_allclose(late[lay.com_position], INITIAL_COM + KEYFRAMES[-1].com_offset_m,
                               atol=1e-12)
    np.testing.assert_allclose(late[lay.com_velocity], 0.0, atol=0)


@pytest.mark.parametrize("t", [0.1, 0.37, 0.9, 1.2, 1.77, 2.4, 2.95, 3.3, 3.8])
def test_rates_match_finite_differences(t):
    """Between keyframes, CoM, foot and hand velocities equal central differences (dt = 1e-6 s) of
    the positions to 1e-6, accelerations central differences of the velocities to 1e-5."""
    src = source()
    lay = LAYOUT
    dt = 1e-6
    plus, minus, now = at(src, t + dt), at(src, t - dt), at(src, t)
    for position, velocity, acceleration in [
            (lay.com_position, lay.com_velocity, lay.com_acceleration),
            *zip(lay.foot_offset, lay.foot_velocity, lay.foot_acceleration),
            *zip(lay.hand_offset, lay.hand_velocity, lay.hand_acceleration)]:
        np.testing.assert_allclose(now[velocity], (plus[position] - minus[position]) / (2 * dt),
                                   rtol=0, atol=1e-6)
        np.testing.assert_allclose(now[acceleration],
                                   (plus[velocity] - minus[velocity]) / (2 * dt),
                                   rtol=0, atol=1e-5)


def test_contact_flags_switch_at_keyframe_times():
    """Contact flags are the latest keyframe's: [1, 1] until 2 s (1e-9 s before it too), [1, 0]
    from 2 s exactly on; they are not blended (only 0 or 1)."""
    src = source()
    lay = LAYOUT
    for t in [0.0, 1.0, 2.0 - 1e-9]:
        np.testing.assert_array_equal(at(src, t)[lay.contact], [1.0, 1.0])
    for t in [2.0, 2.0 + 1e-9, 2.5, 5.0]:
        np.testing.assert_array_equal(at(src, t)[lay.contact], [1.0, 0.0])
    for t in np.linspace(0, 4, 41):
        assert set(at(src, t)[lay.contact]) <= {0.0, 1.0}


@pytest.mark.parametrize("t", [1.01, 1.13, 1.4, 2.77])
def test_com_sine_rates_match_finite_differences(t):
    """The CoM sine (amplitude a, frequency f from start_s) adds a (cos(2 pi f (t - t0)) - 1) to
    the CoM, 0 before its start; its velocity and acceleration equal central differences
    (dt = 1e-6 s) to 1e-6 m/s and 1e-4 m/s^2."""
    sine = ComSine(amplitude_m=[0.0, 0.01, 0.03], frequency_hz=0.5, start_s=1.0)
    src = source(keyframes=[], sine=sine)
    lay = LAYOUT
    dt = 1e-6
    plus, minus, now = at(src, t + dt), at(src, t - dt), at(src, t)
    expected = INITIAL_COM + np.array(sine.amplitude_m) * (np.cos(np.pi * (t - 1.0)) - 1.0)
    np.testing.assert_allclose(now[lay.com_position], expected, atol=1e-12)
    np.testing.assert_allclose(
        now[lay.com_velocity], (plus[lay.com_position] - minus[lay.com_position]) / (2 * dt),
        rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        now[lay.com_acceleration],
        (plus[lay.com_velocity] - minus[lay.com_velocity]) / (2 * dt), rtol=0, atol=1e-4)
    before = at(src, 0.99)
    np.testing.assert_allclose(before[lay.com_position], INITIAL_COM, atol=1e-15)


def test_com_sine_starts_at_rest():
    """At start_s the sine's offset and velocity are continuous (zero on both sides, 1e-9 over
    +-1e-9 s); its acceleration steps from 0 to -a (2 pi f)^2 (it starts at the top of a cosine)."""
    sine = ComSine(amplitude_m=[0.0, 0.01, 0.03], frequency_hz=0.5, start_s=1.0)
    src = source(keyframes=[], sine=sine)
    lay = LAYOUT
    before, after = at(src, 1.0 - 1e-9), at(src, 1.0 + 1e-9)
    for s in (lay.com_position, lay.com_velocity):
        np.testing.assert_allclose(before[s], after[s], atol=1e-9)
    np.testing.assert_allclose(after[lay.com_acceleration],
                               -np.array(sine.amplitude_m) * np.pi ** 2, atol=1e-9)
    np.testing.assert_allclose(before[lay.com_acceleration], 0.0, atol=0)


def test_output_port_equals_evaluate():
    """The system's `references` output at a context's time equals evaluate(t) exactly."""
    src = source()
    context = src.CreateDefaultContext()
    for t in [0.0, 0.7, 2.0, 3.5]:
        context.SetTime(t)
        np.testing.assert_array_equal(src.get_output_port().Eval(context), at(src, t))
    simulator = Simulator(src)
    simulator.AdvanceTo(1.25)
    np.testing.assert_array_equal(
        src.get_output_port().Eval(simulator.get_context()), at(src, 1.25))


@pytest.mark.parametrize("keyframes, key", [
    ([Keyframe(time_s=1.0), Keyframe(time_s=0.5)], "time_s"),
    ([Keyframe(time_s=-1.0)], "time_s"),
    ([Keyframe(com_offset_m=[0.0, 0.0])], "com_offset_m"),
    ([Keyframe(force_share=[-0.1, 1.0])], "force_share"),
    ([Keyframe(contact=[False, False])], "contact"),
    ([Keyframe(right_foot_offset_m=[0.0, float("nan"), 0.0])], "right_foot_offset_m"),
    ([Keyframe(left_hand_offset_m=[0.0, 0.1])], "left_hand_offset_m"),
    ([Keyframe(right_hand_offset_m=[float("inf"), 0.0, 0.0])], "right_hand_offset_m"),
])
def test_bad_keyframes_raise(keyframes, key):
    """Each bad keyframe value is a ScenarioError naming its key."""
    with pytest.raises(ScenarioError, match=key):
        source(keyframes=keyframes)


def test_bad_sine_raises():
    """A negative sine frequency is a ScenarioError naming frequency_hz."""
    with pytest.raises(ScenarioError, match="frequency_hz"):
        source(keyframes=[], sine=ComSine(frequency_hz=-1.0))
