"""The seed's experiments with the hydraulic actuators and/or the state estimator in the loop
(issue 4: "and with `actuator: hydraulic` and an estimator where those exist"), experiment tier;
the 25-DoF model on hydraulic actuators, torso and arms included (default tier, and in the
robot's loop in the experiment tier)."""

import pathlib
import sys

import pytest

from drake_hid.errors import ScenarioError
from drake_hid.sim import experiments

REPO = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "examples"))


@pytest.mark.experiment
@pytest.mark.parametrize("name", ["squat_high", "squat_low"])
def test_squat_tracking_with_hydraulics_on_the_estimate(name):
    """Squatting with the hydraulic actuators, their sensors and the controller on the
    estimator's state: no fall, the true CoM's amplitude ratio within [0.9, 1.1] and its phase
    lag below 20 degrees (the ideal runs' acceptance)."""
    summary = experiments.run(name, variant="hydraulic+estimator").summary
    assert not summary["fell"], summary["fall_reason"]
    assert 0.9 <= summary["com_amplitude_ratio"] <= 1.1
    assert abs(summary["com_phase_lag_deg"]) < 20.0


@pytest.mark.experiment
@pytest.mark.parametrize("variant", ["hydraulic", "estimator"])
def test_single_support_with_hydraulics_or_estimator(variant):
    """Single support's whole sequence with the 5.0 Ns hip push, with the hydraulic actuators
    (true state) and with the estimator (ideal actuators): no fall, the CoM back within 1 cm of
    its reference after the push and within 2 cm of it throughout. (With the estimator it fell
    at the touch-down until the estimator left out flagged feet that carry little: now
    under 100 N.)"""
    from single_support import push_text

    summary = experiments.run("single_support", push_text(5.0), variant=variant).summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["pushes"][0]["recovery_time_s"] is not None
    assert summary["com_error_max_m"] < 0.02


# Touch-down of the swing foot at 12.3 s (the contact flag; diagrams/experiments.yaml).
TOUCHDOWN_S = 12.3


def robot_loop_run(seed, duration_s=None):
    """Single support with the 5.0 Ns push on the seed's robot loop (`loop: seed`: hydraulics
    with the integral term, the EKF, the one-tick delay), sensor noise `seed`.

    On the older robot loop (`--variant hydraulic+estimator`: the complementary filter, no
    delay) the whole sequence stood for seeds 0-3 while the force loops were P + D; with their
    integral term it falls for each of them (2026-12-23), so the robot's loop these tests hold
    is the seed's."""
    from single_support import push_text

    text = push_text(5.0)[:-1] + ", random_seed: %d" % seed
    if duration_s is not None:
        text += ", duration_s: %g" % duration_s
    return experiments.run("single_support", text + "}", variant="seed").summary


@pytest.mark.experiment
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_single_support_in_the_robots_loop_survives_the_push(seed):
    """With hydraulics and the estimator (the robot's loop), for sensor-noise seeds 0-3, run up
    to just before the swing foot is put down (12.2 s): the 5.0 Ns hip push on one foot is
    survived, the CoM back within 1 cm of its reference for good before then, and within 2 cm
    of it throughout."""
    summary = robot_loop_run(seed, duration_s=TOUCHDOWN_S - 0.1)
    assert not summary["fell"], summary["fall_reason"]
    assert summary["pushes"][0]["recovery_time_s"] is not None
    assert summary["com_error_max_m"] < 0.02


@pytest.mark.experiment
def test_single_support_in_the_robots_loop_survives_the_touchdown():
    """The whole sequence without a fall in the robot's loop, for every sensor-noise seed 0-3
    (5.0 Ns push). The runs are chaotic (58 N and 57.99999999999999 N differed), hence four
    seeds. With the estimator's stance threshold at 30 N, seed 0 fell here at 13.4 s (and 10
    of 24 runs over seeds 0-7 x 4.5 / 5.0 / 5.8 Ns): the put-down foot chatters on the
    hydraulic ankles and its F/T sensor, reading up to 67 N from the sole plate's inertia while
    the ground carried nothing, let it into the stance set (docs/results/single_support.md)."""
    falls = []
    for seed in (0, 1, 2, 3):
        summary = robot_loop_run(seed)
        if summary["fell"]:
            falls.append(f"seed {seed}: {summary['fall_reason']}")
    assert not falls, falls


@pytest.mark.experiment
@pytest.mark.parametrize("name", ["full_stack_25dof", "full_stack_25dof_reach"])
def test_full_stack_in_the_robots_loop(name):
    """The 25-DoF stack on hydraulic actuators (every joint) and the estimator (the EKF these
    stacks choose): the whole run without a fall or a failed tick, the CoM within 1.5 cm of its
    reference (measured 0.64 / 0.75 mm) and, when reaching, each hand's RMS error under 1 cm
    (measured 0.96 / 0.76 mm; ideal 0.30 / 0.35)."""
    summary = experiments.run(name, variant="hydraulic+estimator").summary
    assert not summary["fell"], summary["fall_reason"]
    assert summary["failed_ticks"] == 0
    assert summary["com_error_max_m"] < 0.015
    if "hand_error_rms_m" in summary:
        assert max(summary["hand_error_rms_m"]) < 0.01


def test_hydraulics_drive_the_25dof_models_torso_and_arms():
    """With `actuator: !Hydraulic {}` the 25-DoF model gets a piston on every joint, the torso's
    and the arms' included (parameters [est], sized from their torque limits): a 1.5 s run of
    full_stack_25dof stands with the CoM within 1 cm of its reference, and every joint whose
    mean command after 0.5 s exceeds 0.5 N m (torso flexion, shoulders, elbows, the legs) gets
    its mean command from its piston within 3 %. The force loops' integral brings a held command
    within 0.5 % (tests/test_hydraulic_actuator.py; measured here over 0.5-3 s: 0.9998-1.0002 on
    every such joint), but over this short window the ankles' commands still drift (L_AAA from
    -5.2 to -6.7 N m) and the pistons' mean lags them: L_AAA 0.976 at worst. Before the
    integral every joint fell 3-4 % short."""
    import numpy as np

    result = experiments.run("full_stack_25dof", "{duration_s: 1.5}", variant="hydraulic")
    assert not result.summary["fell"], result.summary["fall_reason"]
    assert result.summary["com_error_max_m"] < 0.01
    logs = result.logs
    plant = result.built.plant
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    assert len(names) == 25
    after = logs["actuation_time"] > 0.5
    command = logs["actuation"][after].mean(axis=0)
    applied = logs["applied_torque"][after].mean(axis=0)
    driven = np.abs(command) > 0.5
    assert {"B_TFE", "L_SFE", "R_SFE", "L_EB", "R_EB"} <= {n for n, d in zip(names, driven) if d}
    ratio = applied[driven] / command[driven]
    print("\ndelivered / commanded", dict(zip(np.array(names)[driven], ratio.round(4))))
    assert np.all(np.abs(ratio - 1.0) < 0.03), dict(zip(np.array(names)[driven], ratio))


def test_a_joint_without_a_hydraulic_model_is_refused_by_name():
    """A joint name that is none of the Sarcos joint kinds gets no piston: sarcos_joint_kind
    raises ScenarioError naming the joint and the valid kinds (the builder asks it for every
    actuated joint before the Diagram is built)."""
    from drake_hid.actuators.hydraulic import sarcos_joint_kind

    with pytest.raises(ScenarioError, match=r"'L_WRIST'.*HFE.*EB"):
        sarcos_joint_kind("L_WRIST")
    # A name that only contains a kind is none of them (it used to match by substring).
    with pytest.raises(ScenarioError, match=r"'L_STRUT'"):
        sarcos_joint_kind("L_STRUT")
    assert [sarcos_joint_kind(n) for n in ("R_HR", "l_knee", "B_TAA", "KFE")] == \
        ["HR", "KFE", "TAA", "KFE"]


def test_variant_text_keeps_the_overrides():
    """`with_variant` puts the variant's keys in front of the given overrides, and refuses an
    unknown variant by name."""
    text = experiments.with_variant("{duration_s: 1.0}", "estimator")
    assert text == "{sensors: {enabled: true}, estimator: {enabled: true}, duration_s: 1.0}"
    assert experiments.with_variant("{}", "ideal") == "{}"
    with pytest.raises(ScenarioError, match="variant must be one of .*'hydraulic'"):
        experiments.with_variant("{}", "pneumatic")
    text = experiments.with_keys("{loop: seed}", "robot: {stance_method: sarcos_upright}")
    assert text == "{robot: {stance_method: sarcos_upright}, loop: seed}"
    with pytest.raises(ScenarioError, match="YAML flow mapping"):
        experiments.with_keys("loop: seed", "robot: {}")
    assert experiments.with_stance("{loop: seed}", "leaning") == "{loop: seed}"
    assert experiments.with_stance("{loop: seed}", "upright") == \
        "{robot: {stance_method: sarcos_upright}, loop: seed}"
    with pytest.raises(ScenarioError, match="stance must be one of .*'upright'"):
        experiments.with_stance("{}", "crouched")


def test_cop_shrink_study_is_checked_and_reaches_the_rows():
    """`experiments.run(cop_shrink=...)` refuses a factor outside (0, 1] before it runs, and a
    valid one reaches every CoP task: on a 0.01 s run the controller's rectangles are the
    unshrunk x range [-0.065, 0.08] m at 1.0."""
    with pytest.raises(ScenarioError, match=r"cop_shrink must be in \(0, 1\], got 1.5"):
        experiments.run("push_recovery", "{duration_s: 0.01}", cop_shrink=1.5)
    result = experiments.run("push_recovery", "{duration_s: 0.01}", cop_shrink=1.0)
    for x_min, x_max, _, _ in result.built.controller.rectangles:
        assert (x_min, x_max) == pytest.approx((-0.065, 0.08), abs=1e-12)
