"""The command line from a user's point of view: `drake-hid run --log --html`, `drake-hid plot`,
`drake-hid diagram` and `drake-hid list`, each run as a subprocess of the installed `drake-hid`
script."""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from conftest import require_tool

REPO = pathlib.Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "diagrams" / "scenarios.yaml"


def drake_hid(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "drake_hid.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=300, env=env, cwd=cwd)


def test_run_log_html_then_plot(tmp_path):
    """Property: `run --duration 0.2 --log --html` exits 0 without Drake's deformable-contact
    note and writes a non-empty .npz and an HTML file holding Meshcat's static viewer (> 1 MB, no http script); `plot` of that log
    exits 0 and writes its 6 PNGs."""
    log, html = tmp_path / "run.npz", tmp_path / "replay.html"
    run = drake_hid("run", SCENARIOS, "--scenario_name", "momentum_balance", "--duration",
                    "0.2", "--log", log, "--html", html, "--quiet")
    assert run.returncode == 0, run.stderr[-3000:]
    # Drake's note on half spaces and deformable contact is filtered (no deformable bodies).
    assert "deformable" not in run.stderr, run.stderr[-3000:]
    assert log.stat().st_size > 1000
    text = html.read_text()
    assert len(text) > 1_000_000 and "<script src=\"http" not in text
    plot = drake_hid("plot", log, "--out", tmp_path / "plots")
    assert plot.returncode == 0, plot.stderr[-3000:]
    assert sorted(p.name for p in (tmp_path / "plots").glob("*.png")) == sorted(
        ["com.png", "momentum.png", "cop.png", "contact_forces.png", "torques.png",
         "slacks.png", "solve_time.png"])


def test_run_streams_its_logs_to_a_directory(tmp_path):
    """Property: `run --log_dir DIR` exits 0 and leaves one .npy per log key in DIR, which
    np.load reads without pickles: the state at 100 Hz and the diagnostics at 1 kHz over the
    run's 0.05 s (plus the initial sample); `plot DIR` draws its 7 PNGs, and a directory that
    is no run log is refused naming what it lacks."""
    directory = tmp_path / "logs"
    run = drake_hid("run", SCENARIOS, "--scenario_name", "momentum_balance", "--duration",
                    "0.05", "--log_dir", directory, "--quiet")
    assert run.returncode == 0, run.stderr[-3000:]
    assert f"logs streamed to {directory}" in run.stdout
    state = np.load(directory / "state.npy", allow_pickle=False)
    times = np.load(directory / "state_time.npy", allow_pickle=False)
    assert state.shape[0] == times.shape[0] == 6 and state.shape[1] > 0
    np.testing.assert_allclose(times, np.arange(6) * 0.01, atol=1e-12)
    assert np.load(directory / "diagnostics.npy", allow_pickle=False).shape[0] == 51
    plot = drake_hid("plot", directory, "--out", tmp_path / "plots")
    assert plot.returncode == 0, plot.stderr[-3000:]
    assert len(list((tmp_path / "plots").glob("*.png"))) == 7
    empty = tmp_path / "empty"
    empty.mkdir()
    plot = drake_hid("plot", empty, "--out", tmp_path / "plots2")
    assert plot.returncode == 2 and "has no meta.json" in plot.stderr, plot.stderr[-2000:]


def test_diagram_svg_names_the_systems(tmp_path):
    """Property: `diagram --out diagram.svg` exits 0 and writes an SVG naming the controller,
    the plant and the references (skips without Graphviz's `dot`, fails under CI)."""
    require_tool("dot", "graphviz")
    out = tmp_path / "diagram.svg"
    result = drake_hid("diagram", SCENARIOS, "--scenario_name", "momentum_balance",
                       "--out", out)
    assert result.returncode == 0, result.stderr[-3000:]
    svg = out.read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    for name in ("hierarchical_controller", "plant", "references"):
        assert name in svg, name


def test_diagram_without_graphviz_says_how_to_install_it(tmp_path):
    """Property: with no `dot` on PATH, `diagram --out x.svg` exits 2 and the error says
    `apt-get install graphviz`; `--out x.dot` still works (DOT text, no Graphviz)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python").symlink_to(sys.executable)
    env = dict(os.environ, PATH=str(bin_dir))
    result = drake_hid("diagram", SCENARIOS, "--scenario_name", "momentum_balance",
                       "--out", tmp_path / "x.svg", env=env)
    assert result.returncode == 2 and "apt-get install graphviz" in result.stderr, result.stderr
    result = drake_hid("diagram", SCENARIOS, "--scenario_name", "momentum_balance",
                       "--out", tmp_path / "x.dot", env=env)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (tmp_path / "x.dot").read_text().lstrip().startswith("digraph")


def test_diagram_rejects_an_unknown_extension(tmp_path):
    """Property: `--out diagram.jpg` exits 2 naming the valid extensions."""
    result = drake_hid("diagram", SCENARIOS, "--scenario_name", "momentum_balance",
                       "--out", tmp_path / "diagram.jpg")
    assert result.returncode == 2 and ".svg" in result.stderr and ".jpg" in result.stderr


@pytest.mark.parametrize("args, message", [
    (["--duration", "inf"], "--duration must be a finite time"),
    (["--duration", "nan"], "--duration must be a finite time"),
    (["--summary", "/no/such/dir/out.json"], "--summary '/no/such/dir/out.json': directory"),
    (["--log", "."], "--log '.' is a directory"),
    (["--log_dir", str(SCENARIOS)], f"--log_dir '{SCENARIOS}' is a file, not a directory"),
])
def test_run_refuses_bad_arguments_before_running(args, message):
    """Bad `run` arguments exit with status 2 and a message naming the flag and the value,
    before anything is built (no Meshcat, no progress line, no summary)."""
    run = drake_hid("run", SCENARIOS, "--scenario_name", "momentum_balance", *args)
    assert run.returncode == 2, run.stderr[-2000:]
    assert message in run.stderr
    assert "scenario:" not in run.stdout


@pytest.mark.parametrize("args, message", [
    (["--duration", "0.2"], "run.settle_s (0.3) must be shorter than duration_s (0.2)"),
    (["--log", "run.npz"], "the torque bench (run: !TorqueBench) has no robot to show"),
    (["--scenario_text", "{run: !TorqueBench {joint: NOPE}}"], "valid joints: ['L_AAA'"),
    (["--scenario_text", "{run: !TorqueBench {initial_position: 5.0}}"],
     "initial position 5.0 rad is outside L_KFE's range"),
])
def test_the_torque_bench_refuses_what_it_cannot_do(args, message, tmp_path):
    """The bench scenario checks its settling time against `--duration`, refuses the balance
    run's outputs (--log, --html, --meshcat) and names the joint key and the valid joints."""
    run = drake_hid("run", SCENARIOS, "--scenario_name", "torque_tracking_15hz", *args,
                    cwd=tmp_path)
    assert run.returncode == 2, run.stderr[-2000:]
    assert message in run.stderr


def test_a_push_after_the_runs_end_is_reported_as_not_applied():
    """A run cut short by `--duration` before the scenario's push says the push was not
    applied instead of reporting an excursion and a recovery that never happened."""
    run = drake_hid("run", SCENARIOS, "--scenario_name", "push_recovery", "--duration", "0.05",
                    "--quiet")
    assert run.returncode == 0, run.stderr[-2000:]
    assert "push on pelvis at 1.00 s: not applied, the run ends at 0.05 s" in run.stdout
    assert "CoM excursion" not in run.stdout


def test_meshcat_run_is_recorded_and_exits_without_a_terminal():
    """`run --meshcat` paces the run (real time by default), records it for replay and says
    so; without an interactive terminal it does not wait for Enter and exits 0."""
    run = drake_hid("run", SCENARIOS, "--scenario_name", "momentum_balance", "--duration",
                    "0.2", "--meshcat", "--quiet")
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Meshcat: open http" in run.stdout
    assert "the run is recorded at http" in run.stdout
    bad = drake_hid("run", SCENARIOS, "--scenario_name", "momentum_balance",
                    "--realtime_rate", "-1")
    assert bad.returncode == 2 and "--realtime_rate must be a finite number >= 0" in bad.stderr


@pytest.mark.parametrize("name", ["scenarios.yaml", "experiments.yaml", "slope.yaml"])
def test_list_names_every_scenario_of_a_file_with_its_levels(name):
    """`drake-hid list FILE` exits 0 and prints one line per scenario, in the file's order,
    starting with its name, with its duration and its levels' names as the scenario loads them;
    each description on the line below."""
    from drake_hid.control.controller import Hierarchical
    from drake_hid.sim.scenario import Balance, load_scenario, scenario_names

    path = REPO / "diagrams" / name
    listed = drake_hid("list", path)
    assert listed.returncode == 0, listed.stderr[-3000:]
    heads = [line for line in listed.stdout.splitlines() if not line.startswith(" ")]
    names = scenario_names(path)
    assert [line.split(":")[0] for line in heads] == names
    for line, scenario_name in zip(heads, names):
        scenario = load_scenario(path, scenario_name)
        actuator = type(scenario.actuator).__name__.lower()
        assert f": {scenario.duration_s:g} s, {actuator} actuators" in line
        if isinstance(scenario.controller, Hierarchical) and isinstance(scenario.run, Balance):
            assert line.endswith(" | ".join(level.name for level in
                                            scenario.controller.levels))
        if scenario.description:
            assert f"\n    {scenario.description}\n" in listed.stdout + "\n"


def test_list_names_unnamed_levels_as_the_hierarchy_does(tmp_path):
    """A level without a name is listed as `level k`, the name the controller gives it."""
    path = tmp_path / "unnamed.yaml"
    path.write_text("a: {controller: !Hierarchical {levels: [{tasks: [!NewtonEuler {}]}, "
                    "{name: top, tasks: [!Posture {}]}, {tasks: [!ForceRegularizer {}]}]}}\n")
    listed = drake_hid("list", path)
    assert listed.returncode == 0, listed.stderr
    assert listed.stdout.splitlines()[0].endswith("levels level 1 | top | level 3")


def test_list_names_the_scenario_that_does_not_load(tmp_path):
    """A file with a bad scenario between two good ones: `list` still lists the good ones, names
    the bad one and its bad key on stderr, and exits 2."""
    good = "{controller: !Hierarchical {levels: [{name: a, tasks: [!NewtonEuler {}]}]}}"
    path = tmp_path / "bad.yaml"
    path.write_text(f"first: {good}\nbad: {{duration_s: 1.0, actuatr: ideal}}\nlast: {good}\n")
    listed = drake_hid("list", path)
    assert listed.returncode == 2
    assert [line.split(":")[0] for line in listed.stdout.splitlines()
            if not line.startswith(" ")] == ["first", "last"], listed.stdout
    assert listed.stderr.startswith("bad: does not load:") and "actuatr" in listed.stderr, \
        listed.stderr


@pytest.mark.parametrize("content, message", [
    (None, "does not exist"),
    ("dir", "is a directory; its YAML files: ['a.yaml']"),
    ("a: {duration_s: [1\n", "not valid YAML"),
    ("- a\n- b\n", "must map scenario names to scenarios"),
])
def test_list_refuses_a_file_it_cannot_read_with_a_clear_error(tmp_path, content, message):
    """A missing file, a directory, YAML that does not parse, a list: exit 2 with a one-line
    `drake-hid: error:` naming the path and the problem (they used to raise tracebacks)."""
    path = tmp_path / "scenarios.yaml"
    if content == "dir":
        path = tmp_path / "folder"
        path.mkdir()
        (path / "a.yaml").write_text("{}")
    elif content is not None:
        path.write_text(content)
    listed = drake_hid("list", path)
    assert listed.returncode == 2, listed.stderr
    assert listed.stderr.startswith("drake-hid: error:") and "Traceback" not in listed.stderr
    assert str(path) in listed.stderr and message in listed.stderr, listed.stderr


def test_diagram_of_a_torque_bench_scenario(tmp_path):
    """Property: a torque-bench scenario's `diagram` is the bench's own Diagram (a leg joint,
    its hydraulic actuator and the sine command), not a refusal about hierarchy levels it does
    not have; a missing output directory is refused before anything is built (exit 2)."""
    out = tmp_path / "bench.dot"
    result = drake_hid("diagram", SCENARIOS, "--scenario_name", "torque_tracking_15hz",
                       "--out", out)
    assert result.returncode == 0, result.stderr[-3000:]
    dot = out.read_text()
    for name in ("torque_bench", "hydraulic_actuator", "torque_sine", "plant"):
        assert name in dot, name
    result = drake_hid("diagram", SCENARIOS, "--scenario_name", "torque_tracking_15hz",
                       "--out", tmp_path / "missing" / "bench.dot")
    assert result.returncode == 2 and "does not exist" in result.stderr, result.stderr
