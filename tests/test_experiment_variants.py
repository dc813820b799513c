"""The seed's experiments with the hydraulic actuators and/or the state estimator in the loop
(issue 4: "and with `actuator: hydraulic` and an estimator where those exist"), experiment tier;
and the 25-DoF model's refusal of hydraulics it has no model for (default tier)."""

import pathlib
import sys

import pytest

from drake_hid import experiments
from drake_hid.errors import ScenarioError
from drake_hid.scenario import load_scenario
from drake_hid.simulation import run_scenario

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
    """Single support with the 5.0 Ns push, hydraulics + estimator, sensor noise `seed`."""
    from single_support import push_text

    text = push_text(5.0)[:-1] + ", random_seed: %d" % seed
    if duration_s is not None:
        text += ", duration_s: %g" % duration_s
    return experiments.run("single_support", text + "}", variant="hydraulic+estimator").summary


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
    the ground carried nothing, let it into the stance set (docs/experiments.md)."""
    falls = []
    for seed in (0, 1, 2, 3):
        summary = robot_loop_run(seed)
        if summary["fell"]:
            falls.append(f"seed {seed}: {summary['fall_reason']}")
    assert not falls, falls


def test_hydraulics_on_the_25dof_model_are_refused_with_the_joint_named():
    """The hydraulic actuator model exists for the leg joints' kinds only: the 25-DoF model
    with `actuator: hydraulic` is refused before anything runs, naming the first torso joint
    and the valid kinds."""
    scenario = load_scenario(experiments.EXPERIMENTS_FILE, "full_stack_25dof",
                             experiments.with_variant("{}", "hydraulic"))
    with pytest.raises(ScenarioError, match=r"B_TR.*HFE"):
        run_scenario(scenario, duration_s=0.01)


def test_variant_text_keeps_the_overrides():
    """`with_variant` puts the variant's keys in front of the given overrides, and refuses an
    unknown variant by name."""
    text = experiments.with_variant("{duration_s: 1.0}", "estimator")
    assert text == "{sensors: {enabled: true}, estimator: {enabled: true}, duration_s: 1.0}"
    assert experiments.with_variant("{}", "ideal") == "{}"
    with pytest.raises(ScenarioError, match="variant must be one of .*'hydraulic'"):
        experiments.with_variant("{}", "pneumatic")


def test_cop_shrink_study_is_checked_and_reaches_the_rows():
    """`experiments.run(cop_shrink=...)` refuses a factor outside (0, 1] before it runs, and a
    valid one reaches every CoP task: on a 0.01 s run the controller's rectangles are the
    unshrunk x range [-0.065, 0.08] m at 1.0."""
    with pytest.raises(ScenarioError, match=r"cop_shrink must be in \(0, 1\], got 1.5"):
        experiments.run("push_recovery", "{duration_s: 0.01}", cop_shrink=1.5)
    result = experiments.run("push_recovery", "{duration_s: 0.01}", cop_shrink=1.0)
    for x_min, x_max, _, _ in result.built.controller.rectangles:
        assert (x_min, x_max) == pytest.approx((-0.065, 0.08), abs=1e-12)
