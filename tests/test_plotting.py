"""Plots of a saved run log: a short real run saved with save_run_log, read back and plotted."""

import json
import pathlib

import numpy as np
import pytest
from matplotlib.image import imread

from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.viz.plotting import PLOT_NAMES, plot_run_log
from drake_hid.viz.replay import LogFileError, load_run_log, save_run_log

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    """A 0.3 s push_recovery run (push moved to 0.1 s) saved as .npz."""
    scenario = load_scenario(SCENARIOS, "push_recovery",
                             "{duration_s: 0.3, pushes: [{body: pelvis, start_s: 0.1, "
                             "duration_s: 0.1, force_W: [50.0, 0.0, 0.0]}]}")
    result = run_scenario(scenario)
    path = tmp_path_factory.mktemp("log") / "run.npz"
    save_run_log(result, path, scenario)
    return path, result


def test_log_round_trip_keeps_the_logs_and_the_layout(run_log):
    """Property: every array of RunResult.logs reads back bit-identical, the layout indices
    equal the controller's DiagnosticsLayout, and the sole poses have one row per state sample
    with rotation matrices orthonormal to 1e-12."""
    path, result = run_log
    arrays, meta = load_run_log(path)
    for key, value in result.logs.items():
        assert np.array_equal(arrays[key], value), key
    lay = result.built.controller.diagnostics_layout
    assert meta["diagnostics_layout"]["com"] == [lay.com.start, lay.com.stop]
    assert meta["diagnostics_layout"]["size"] == lay.size
    assert meta["level_names"] == ["constraints", "motion"]
    R = arrays["sole_rotations"]
    assert R.shape == (len(result.logs["state"]), 2, 3, 3)
    assert np.max(np.abs(np.einsum("nfij,nfkj->nfik", R, R) - np.eye(3))) <= 1e-12
    assert meta["pushes"][0]["start_s"] == 0.1


def test_plot_run_log_writes_every_png(run_log, tmp_path):
    """Property: plot_run_log writes the 7 PNGs (com, momentum, cop, contact_forces, torques,
    slacks, solve_time), each at least 300 x 300 pixels and not blank (pixel std > 0.01)."""
    path, _ = run_log
    written = plot_run_log(path, tmp_path / "plots")
    assert [p.stem for p in written] == list(PLOT_NAMES)
    for png in written:
        image = imread(png)
        assert image.shape[0] >= 300 and image.shape[1] >= 300, png
        assert float(np.std(image[:, :, :3])) > 0.01, png


def test_ideal_actuators_apply_the_command_and_the_log_names_the_joints(run_log):
    """Property: with ideal actuators the torques the plant applied (its net actuation output,
    logged separately) equal the controller's command to 1e-9 N m at every tick: the sample at
    t_k is the actuation of the plant's step that ended at t_k, i.e. the command of t_(k-1)
    (plant step = controller period = 1 ms). And the log names the 14 actuated joints in that
    order."""
    path, result = run_log
    arrays, meta = load_run_log(path)
    assert np.array_equal(arrays["applied_torque_time"], arrays["actuation_time"])
    assert np.max(np.abs(arrays["applied_torque"][1:] - arrays["actuation"][:-1])) <= 1e-9
    plant = result.built.plant
    joints = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    assert meta["actuator_names"] == joints and len(joints) == 14


def test_reading_a_file_that_is_not_a_run_log_names_the_problem(tmp_path):
    """Property: a missing file, a non-npz file and an npz without metadata raise LogFileError
    naming the path (for a non-npz file, without numpy's advice to unpickle it; an empty or
    truncated file too, not numpy's EOFError or BadZipFile)."""
    with pytest.raises(LogFileError, match="does not exist"):
        load_run_log(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    with pytest.raises(LogFileError, match="not an .npz run log") as error:
        load_run_log(bad)
    assert "allow_pickle" not in str(error.value)  # numpy's advice does not apply to a log
    for name, content in (("empty.npz", b""), ("truncated.npz", b"PK\x03\x04 truncated")):
        (tmp_path / name).write_bytes(content)
        with pytest.raises(LogFileError, match="not an .npz run log"):
            load_run_log(tmp_path / name)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(LogFileError, match="no meta_json"):
        load_run_log(other)
    old = tmp_path / "old.npz"
    np.savez(old, meta_json=np.array(json.dumps({"format_version": 0})))
    with pytest.raises(LogFileError, match="format_version 0"):
        load_run_log(old)


def test_experiment_figures_are_the_log_figures_under_the_examples_prefix(run_log, tmp_path):
    """Property: experiments.plot_run (the examples' figures) builds in memory the arrays the
    saved log holds (run_log_arrays, bit-identical) and writes the figures of plot_run_log, one
    per PLOT_NAMES entry, named <prefix>_<name>.png, each at least 300 x 300 pixels and not
    blank (pixel std > 0.01)."""
    from drake_hid.sim.experiments import plot_run
    from drake_hid.viz.replay import run_log_arrays

    path, result = run_log
    saved, saved_meta = load_run_log(path)
    arrays, meta = run_log_arrays(result)
    assert sorted(arrays) == sorted(saved)
    for key, value in arrays.items():
        assert np.array_equal(value, saved[key]), key
    assert meta == saved_meta
    written = plot_run(result, tmp_path / "figures", "push")
    assert [p.name for p in written] == [f"push_{name}.png" for name in PLOT_NAMES]
    for png in written:
        image = imread(png)
        assert image.shape[0] >= 300 and image.shape[1] >= 300, png
        assert float(np.std(image[:, :, :3])) > 0.01, png


def test_logged_com_reference_velocity_is_the_derivative_of_the_logged_reference():
    """Property: in a squat (CoM sine of 2.5 cm at 0.3 Hz from 0.5 s), the CoM reference
    velocity the log carries equals the central finite difference of the CoM reference the
    controller logged, to 2e-5 m/s (peak velocity 0.047 m/s; a one-tick misalignment would
    show as the acceleration times 1 ms, up to 8.9e-5 m/s; the difference's own error at 1 ms,
    A w^3 h^2 / 6, is 2.8e-8 m/s)."""
    from drake_hid.sim.experiments import EXPERIMENTS_FILE
    from drake_hid.viz.replay import run_log_arrays

    scenario = load_scenario(EXPERIMENTS_FILE, "squat_low", "{duration_s: 1.2}")
    result = run_scenario(scenario)
    arrays, meta = run_log_arrays(result)
    t = arrays["diagnostics_time"]
    ref = arrays["diagnostics"][:, slice(*meta["diagnostics_layout"]["com_reference"])]
    fd = (ref[2:] - ref[:-2]) / (t[2:] - t[:-2])[:, None]
    velocity = arrays["com_reference_velocity"][1:-1]
    moving = t[1:-1] > 0.6
    assert np.max(np.abs(velocity[moving, 2])) > 0.02
    assert np.max(np.abs(fd[moving] - velocity[moving])) <= 2e-5


def test_torque_figure_puts_one_limb_per_column():
    """The torque figure's columns are the 25-DoF model's limbs, each joint once, in the
    plant's actuator order: torso 3, legs 7 each, arms 4 each."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from drake_hid.viz.plotting import _limb_columns

    urdf = SCENARIOS.parents[1] / "models" / "sarcos_lower_body" / "sarcos_25dof.urdf"
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(urdf))
    plant.Finalize()
    names = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    columns = [[names[i] for i in column] for column in _limb_columns(names)]
    assert sorted(i for column in _limb_columns(names) for i in column) == list(range(25))
    assert sorted(len(c) for c in columns) == [3, 4, 4, 7, 7]
    for column in columns:
        sides = {n.split("_")[0] for n in column}
        assert len(sides) == 1, column
        kinds = {n.split("_")[1] in ("SFE", "SAA", "HR", "EB") for n in column}
        assert len(kinds) == 1, column
    # Names without a side prefix: seven per column.
    assert [len(c) for c in _limb_columns([f"joint {i}" for i in range(9)])] == [7, 2]


def test_nearest_sample_is_the_nearest():
    """The CoP figure takes each tick's sole pose from the state sample nearest in time (it
    took the first one at or after the tick, up to a whole state period away)."""
    from drake_hid.viz.plotting import _nearest

    samples = np.array([0.0, 0.01, 0.02])
    ticks = np.array([-0.003, 0.001, 0.004, 0.005, 0.006, 0.009, 0.011, 0.03])
    brute = [int(np.argmin(np.abs(samples - t))) for t in ticks]
    assert list(_nearest(samples, ticks)) == brute
    assert list(_nearest(np.array([0.5]), ticks)) == [0] * len(ticks)


PUSH_LEVELS = ("{{controller: !Hierarchical {{levels: [{{name: constraints, tasks: ["
               "!NewtonEuler {{}}, !TorqueLimits {{}}, !Contact {{}}, "
               "!CenterOfPressure {{frame: {cop}}}, !Friction {{coefficient: 0.8, "
               "frame: {friction}}}, !JointAccelerationLimits {{}}]}}, "
               "{{name: motion, tasks: [!Momentum {{}}, !Posture {{weight: 0.1}}, "
               "!ForceRegularizer {{weight: 0.01}}]}}]}}, duration_s: 0.1}}")


@pytest.mark.parametrize("cop, friction", [("ground", "ground"), ("sole", "ground"),
                                           ("ground", "sole"), ("sole", "sole")])
def test_the_logged_cop_frame_is_the_frame_of_the_cop_rows(cop, friction):
    """With the left ankle pitched 0.08 rad (the sole tilted 4.6 deg from the ground), the
    planned CoP the controller reports lies in the x-y plane of the log's CoP frame for that
    foot (|z| < 1e-12 m) and inside its rectangle; that frame is the surface frame exactly when
    the CoP rows say `frame: ground`, whatever the friction rows say (with CoP rows in the sole
    frame and friction in the ground's, the reported CoP used to be the surface frame's, 0.45
    mm off the sole's plane). Off the rows' plane in the other frame by > 0.1 mm."""
    from drake_hid.sim.builder import build_diagram
    from drake_hid.robot.model import SOLE_FRAMES
    from drake_hid.viz.replay import cop_frame_rotations

    text = PUSH_LEVELS.format(cop=cop, friction=friction)
    built = build_diagram(load_scenario(SCENARIOS, "push_recovery", text))
    plant, controller = built.plant, built.controller
    assert controller.check_ground_frame == [cop == "ground", friction == "ground"]
    x = built.initial_state.copy()
    x[plant.GetJointByName("L_AFE", built.robot_instance).position_start()] += 0.08
    _, diagnostics = controller.compute(x, built.references.evaluate(0.0))
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    X_WS = plant.GetFrameByName(SOLE_FRAMES[0], built.robot_instance).CalcPoseInWorld(context)
    sole = X_WS.rotation().matrix()
    R_cop = cop_frame_rotations(controller, np.array([[sole, sole]]))[0, 0]
    R_surface = controller.inputs.surface_rotation(0)
    # The same frame to round-off (1e-15 on entries of at most 1): the plots compute it with
    # numpy, the tick with its compiled kernel.
    np.testing.assert_allclose(R_cop, R_surface if cop == "ground" else sole, rtol=0, atol=1e-15)
    other = sole if cop == "ground" else R_surface
    cop_W = diagnostics[controller.diagnostics_layout.cops][:3]
    in_rows = R_cop.T @ (cop_W - X_WS.translation())
    x_min, x_max, y_min, y_max = controller.rectangles[0]
    assert abs(in_rows[2]) < 1e-12
    assert x_min - 1e-9 <= in_rows[0] <= x_max + 1e-9 and y_min - 1e-9 <= in_rows[1] <= y_max + 1e-9
    assert abs((other.T @ (cop_W - X_WS.translation()))[2]) > 1e-4


def test_the_cop_figure_takes_the_logs_cop_frames(run_log):
    """The run log carries the CoP frames (`cop_rotations`, the surface frames of push_recovery's
    `frame: ground` rows) and the CoP figure's per-foot traces (`cops_in_row_frames`) use them:
    at every tick whose state is logged (the diagnostics sample at t holds the tick that read the
    state logged at t), each loaded foot's CoP lies in its frame's x-y plane (|z| < 1e-12 m);
    in the soles' own frames, which tilt on the contact's compliance, it does not (> 1e-7 m)."""
    from drake_hid.viz.plotting import cops_in_row_frames
    from drake_hid.viz.replay import cop_frame_rotations

    path, result = run_log
    arrays, meta = load_run_log(path)
    np.testing.assert_array_equal(arrays["cop_rotations"], cop_frame_rotations(
        result.built.controller, arrays["sole_rotations"]))
    t, cops, loaded = cops_in_row_frames(arrays, meta)
    logged = np.isin(np.round(t, 9), np.round(arrays["state_time"], 9))
    assert np.count_nonzero(logged) >= 20 and loaded[logged].all()
    assert np.max(np.abs(cops[logged, :, 2])) < 1e-12
    old = dict(arrays)
    old.pop("cop_rotations")
    _, cops_sole, _ = cops_in_row_frames(old, meta)
    assert np.max(np.abs(cops_sole[logged, :, 2])) > 1e-7


def test_the_slack_figure_names_the_tasks_that_conflicted(tmp_path):
    """Standing on 1 % of the torque limits (tests/test_controller.py): the slack figure's
    per-task panel shows exactly the constraint level's torque-limit and joint-acceleration
    rows, whose logged slack passes the solver's tolerance; a standing run without a conflict
    shows none. Both figures are written."""
    from drake_hid.viz.plotting import plot_slacks, tasks_with_slack
    from drake_hid.viz.replay import run_log_arrays
    from test_controller import STARVED

    starved = run_log_arrays(run_scenario(load_scenario(SCENARIOS, "momentum_balance",
                                                        STARVED)))
    tolerance, tasks = tasks_with_slack(*starved)
    assert tolerance > 0
    assert [label for label, _ in tasks] == ["1. torque_limits", "1. joint_acceleration_limits"]
    assert all(np.max(slack) > 100 * tolerance for _, slack in tasks)
    calm = run_log_arrays(run_scenario(load_scenario(SCENARIOS, "momentum_balance",
                                                     "{duration_s: 0.05}")))
    assert tasks_with_slack(*calm)[1] == []
    for name, (arrays, meta) in (("starved", starved), ("calm", calm)):
        assert plot_slacks(arrays, meta, tmp_path / f"{name}.png").stat().st_size > 10000
