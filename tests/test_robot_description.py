"""Robot descriptions (drake_hid.robot.description): the Sarcos variants as descriptions, the
optimised stance, Talos from example-robot-data, and `drake-hid run`'s refusal of a
description that cannot work, one test per refusal, each naming what is missing."""

import pathlib

import numpy as np
import pytest
import yaml
from pydrake.multibody.plant import MultibodyPlant

from conftest import needs_distribution
from drake_hid import cli
from drake_hid.errors import ModelError, ScenarioError
from drake_hid.robot.description import add_described_robot, load_description
from drake_hid.robot.model import MODELS_DIR, variant_description
from drake_hid.robot.stance import find_stance
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario

ROOT = pathlib.Path(__file__).resolve().parents[1]
SARCOS = MODELS_DIR / "sarcos_lower_body"
TALOS = ROOT / "models" / "talos" / "talos.yaml"
SCENARIOS = ROOT / "diagrams" / "scenarios.yaml"
ROBOTS = ROOT / "diagrams" / "robots.yaml"

MIMIC_URDF = """<?xml version="1.0"?>
<robot name="mimic">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="finger"><inertial><mass value="0.1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"><inertial><mass value="0.1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="finger_joint" type="revolute"><parent link="base"/><child link="finger"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="finger"/><child link="tip"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/></joint>
</robot>
"""


needs_talos = needs_distribution("example-robot-data")


def sarcos_description_file(tmp_path, urdf=None, **changes):
    """A copy of the Sarcos lower body's description in tmp_path, with `changes` applied on its
    top-level keys and its URDF (and package) given by absolute paths."""
    data = yaml.safe_load((SARCOS / "lower_body.yaml").read_text())
    data["urdf"] = str(urdf or SARCOS / "sarcos_lower_body.urdf")
    data["packages"] = {"sarcos_lower_body": {"path": str(SARCOS)}}
    data.update(changes)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def refusal(capsys, description_file):
    """Runs `drake-hid run` on momentum_balance with the description; returns (exit code,
    stderr)."""
    code = cli.main(["run", str(SCENARIOS), "--scenario_name", "momentum_balance",
                     "--scenario_text", f"{{duration_s: 0.01, robot: {{description: "
                                        f"{description_file}}}}}", "--quiet"])
    return code, capsys.readouterr().err


def test_variants_map_to_their_descriptions():
    """`robot.variant` names the description beside its URDF: the lower body's has the soles
    l_sole/r_sole and no hands, the 25-DoF one the two hand frames; both use the Sarcos
    pitch search for the stance."""
    lower, arms = variant_description("lower_body"), variant_description("25dof")
    assert lower.sole_frames == ("l_sole", "r_sole") and lower.hand_frames == []
    assert arms.hand_frames == ["l_hand", "r_hand"]
    assert lower.stance.method == arms.stance.method == "sarcos_pitch_search"


def test_optimised_stance_on_the_sarcos_model(tmp_path):
    """The optimiser's stance on the Sarcos URDF (stance.method optimize, from its nominal
    knee bend): both soles flat on z = 0 (orientation to 1e-6, height to 1e-6 m), the CoM over
    the middle of the two contact rectangles (x, y to 1e-6 m), every joint 0.02 rad inside its
    range (to 1e-9)."""
    path = sarcos_description_file(tmp_path, stance={
        "method": "optimize", "joint_positions": {"L_HFE": 0.12, "L_KFE": 0.7, "R_HFE": 0.12,
                                                  "R_KFE": 0.7}})
    description = load_description(path)
    plant = MultibodyPlant(0.0)
    instance = add_described_robot(plant, description, weld_torso=True)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    find_stance(plant, context, instance, description)
    soles = [plant.GetFrameByName(name).CalcPoseInWorld(context) for name in ("l_sole", "r_sole")]
    for X_WS in soles:
        np.testing.assert_allclose(X_WS.rotation().matrix(), np.eye(3), atol=1e-6)
        assert abs(X_WS.translation()[2]) < 1e-6
    centres = [X_WS.translation()[:2] + [np.mean(f.contact_x_m), np.mean(f.contact_y_m)]
               for X_WS, f in zip(soles, description.feet)]
    com = plant.CalcCenterOfMassPositionInWorld(context)
    np.testing.assert_allclose(com[:2], np.mean(centres, axis=0), atol=1e-6)
    q = plant.GetPositions(context)
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        if joint.num_positions() == 1:
            value = q[joint.position_start()]
            assert joint.position_lower_limits()[0] + 0.02 - 1e-9 <= value
            assert value <= joint.position_upper_limits()[0] - 0.02 + 1e-9


def test_refuses_a_sole_frame_that_does_not_exist(tmp_path, capsys):
    """A sole frame the URDF does not have: `drake-hid run` exits 2 before simulating, naming
    the frame and the key."""
    data = yaml.safe_load((SARCOS / "lower_body.yaml").read_text())
    feet = data["feet"]
    feet[0]["sole_frame"] = "l_soel"
    code, err = refusal(capsys, sarcos_description_file(tmp_path, feet=feet))
    assert code == 2
    assert "sole frame 'l_soel' (feet[0].sole_frame) is not a frame of the model" in err


def test_refuses_a_stance_that_cannot_be_found(tmp_path, capsys):
    """Feet asked 3 m apart: no stance within the joint ranges; the refusal says which
    constraints could not be met and what to check."""
    path = sarcos_description_file(tmp_path, stance={"method": "optimize",
                                                     "foot_separation_m": 3.0})
    code, err = refusal(capsys, path)
    assert code == 2
    assert "no standing pose found" in err and "3.000 m apart" in err
    assert "stance.joint_positions" in err


def test_refuses_a_robot_without_actuated_joints(tmp_path, capsys):
    """The Sarcos URDF without its <transmission> elements gives no actuators: refused, naming
    the key that adds them (actuated_joints)."""
    text = (SARCOS / "sarcos_lower_body.urdf").read_text()
    start, end = text.index("<transmission"), text.rindex("</transmission>")
    urdf = tmp_path / "no_transmissions.urdf"
    urdf.write_text(text[:start] + text[end + len("</transmission>"):])
    code, err = refusal(capsys, sarcos_description_file(tmp_path, urdf=urdf))
    assert code == 2
    assert "no actuated joints" in err and "actuated_joints" in err


def test_listed_joints_without_transmissions_get_actuators(tmp_path):
    """The same URDF with `actuated_joints` listed: one actuator per listed joint, in that
    order, with the URDF's effort limit (or the description's torque_limits)."""
    text = (SARCOS / "sarcos_lower_body.urdf").read_text()
    start, end = text.index("<transmission"), text.rindex("</transmission>")
    urdf = tmp_path / "no_transmissions.urdf"
    urdf.write_text(text[:start] + text[end + len("</transmission>"):])
    joints = ["R_KFE", "L_KFE", "L_HFE"]
    description = load_description(sarcos_description_file(
        tmp_path, urdf=urdf, actuated_joints=joints, torque_limits={"L_HFE": 12.5}))
    plant = MultibodyPlant(0.0)
    add_described_robot(plant, description, weld_torso=True)
    plant.Finalize()
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    assert [a.joint().name() for a in actuators] == joints
    reference = MultibodyPlant(0.0)
    from drake_hid.robot.model import add_robot

    add_robot(reference, "lower_body")
    reference.Finalize()
    limit = reference.get_joint_actuator(next(
        i for i in reference.GetJointActuatorIndices()
        if reference.get_joint_actuator(i).joint().name() == "R_KFE")).effort_limit()
    assert actuators[0].effort_limit() == limit and actuators[2].effort_limit() == 12.5


def test_refuses_a_mimic_joint_and_says_what_to_weld(tmp_path):
    """Drake's 'has 0 DOF cannot mimic' is translated: the joint, the one it mimics, and the
    keys that weld it (weld_mimic_joints, weld_joints); with weld_mimic_joints the same URDF
    parses."""
    urdf = tmp_path / "mimic.urdf"
    urdf.write_text(MIMIC_URDF)
    data = {"name": "mimic", "urdf": str(urdf), "base_link": "base",
            "feet": [{"sole_frame": "base"}, {"sole_frame": "tip"}]}
    path = tmp_path / "mimic.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ModelError, match=r"joint 'tip_joint' mimics joint 'finger_joint'.*"
                                         r"weld_mimic_joints: true.*weld_joints"):
        add_described_robot(MultibodyPlant(0.0), load_description(path))
    data["weld_mimic_joints"] = True
    data["actuated_joints"] = ["finger_joint"]
    path.write_text(yaml.safe_dump(data))
    plant = MultibodyPlant(0.0)
    add_described_robot(plant, load_description(path))
    plant.Finalize()
    assert plant.num_actuators() == 1 and plant.num_velocities() == 7


@needs_talos
def test_talos_parses_with_welds_and_its_stance_is_found():
    """Talos (example-robot-data): the legs and torso are its 14 actuated joints (the arms,
    head and grippers welded, the mimic joints with them), 6 + 12 velocities with the torso
    welded; its mass is 90.27 kg (to 0.01 kg, the URDF's links less nothing); the stance puts
    the soles 0.17 m apart (to 1e-6 m) and the base at 1.0186 m (to 1 mm)."""
    description = load_description(TALOS)
    plant = MultibodyPlant(0.0)
    instance = add_described_robot(plant, description, weld_torso=True)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    assert plant.num_velocities() == 18 and plant.num_actuators() == 12
    assert abs(plant.CalcTotalMass(context) - 90.27) < 0.01
    find_stance(plant, context, instance, description)
    left, right = (plant.GetFrameByName(f).CalcPoseInWorld(context).translation()
                   for f in description.sole_frames)
    assert abs(left[1] - right[1] - 0.17) < 1e-6
    base = plant.GetBodyByName("base_link").EvalPoseInWorld(context).translation()
    assert abs(base[2] - 1.0186) < 1e-3


@needs_talos
def test_talos_refuses_the_hydraulic_actuators():
    """`actuator: !Hydraulic {}` models the Sarcos pistons: on Talos it is refused, naming the
    robot and `actuator: !Ideal {}`."""
    scenario = load_scenario(ROBOTS, "talos_standing", "{actuator: !Hydraulic {}}")
    with pytest.raises(ScenarioError,
                       match=r"Sarcos robot's pistons.*'Talos'.*actuator: !Ideal \{\}"):
        build_diagram(scenario)


@needs_talos
def test_talos_scenarios_load_and_build():
    """Every scenario of diagrams/robots.yaml builds: the controller has Talos's 12 actuated
    joints and its feet are the sole links."""
    for name in ("talos_standing", "talos_com_sine", "talos_push"):
        built = build_diagram(load_scenario(ROBOTS, name))
        assert built.controller.robot.foot_names == ("left_sole_link", "right_sole_link")
        assert len(built.controller.robot.actuator_names) == 12


@needs_talos
def test_talos_stands_briefly():
    """talos_standing for 0.5 s: no fall, no failed tick, the CoM within 1 mm of its
    reference."""
    from drake_hid.sim.simulation import run_scenario

    summary = run_scenario(load_scenario(ROBOTS, "talos_standing", "{duration_s: 0.5}")).summary
    assert not summary["fell"] and summary["failed_ticks"] == 0
    assert summary["com_error_max_m"] < 1e-3


@needs_talos
@pytest.mark.experiment
def test_talos_balances_the_sine_and_the_push():
    """Issue 21's acceptance runs in full: talos_com_sine (10 s) tracks the 2 cm, 0.3 Hz sine
    with an amplitude ratio within 0.95-1.05 and a lag under 5 degrees; talos_push (4 s) does
    not fall and its CoM is back within 1 cm of the reference."""
    from drake_hid.sim.simulation import run_scenario

    sine = run_scenario(load_scenario(ROBOTS, "talos_com_sine")).summary
    assert not sine["fell"]
    assert 0.95 < sine["com_amplitude_ratio"] < 1.05 and abs(sine["com_phase_lag_deg"]) < 5.0
    push = run_scenario(load_scenario(ROBOTS, "talos_push")).summary
    assert not push["fell"] and push["pushes"][0]["recovery"] == "recovered"
    assert push["com_error_final_m"] < 0.01


@needs_distribution("icub-models")
def test_icub_stands_briefly_from_its_optimised_stance():
    """iCub (icub-models, no transmissions: its listed 12 leg actuators with the torso
    welded): icub_standing for 0.5 s does not fall, its CoM within 1 mm of the reference; the
    stance turned the base (whose x points backwards) so that the soles face World x (the
    sole's x axis along World x to 1e-9)."""
    from drake_hid.sim.simulation import run_scenario

    result = run_scenario(load_scenario(ROBOTS, "icub_standing", "{duration_s: 0.5}"))
    assert not result.summary["fell"] and result.summary["com_error_max_m"] < 1e-3
    built = result.built
    assert len(built.controller.robot.actuator_names) == 12
    context = built.plant.CreateDefaultContext()
    built.plant.SetPositionsAndVelocities(context, built.initial_state)
    R_WS = built.plant.GetFrameByName("l_sole").CalcPoseInWorld(context).rotation().matrix()
    np.testing.assert_allclose(R_WS[:, 0], [1.0, 0.0, 0.0], atol=1e-9)
