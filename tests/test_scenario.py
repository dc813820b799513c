"""Tier 1: scenario schema and validation (drake_hid.sim.scenario), push bodies (drake_hid.sim.pushes)."""

import pathlib
import re

import pytest
from pydrake.multibody.plant import MultibodyPlant

from drake_hid.actuators.hydraulic import Hydraulic
from drake_hid.errors import ScenarioError
from drake_hid.robot.model import add_robot
from drake_hid.sim.pushes import PushSource
from drake_hid.sim.scenario import Ideal, Push, load_scenario, scenario_names

DIAGRAMS = pathlib.Path(__file__).resolve().parent.parent / "diagrams"
SCENARIOS = DIAGRAMS / "scenarios.yaml"
ALL_SCENARIOS = [(path.name, name) for path in sorted(DIAGRAMS.glob("*.yaml"))
                 for name in scenario_names(path)]


@pytest.mark.parametrize("filename, name", ALL_SCENARIOS)
def test_every_named_scenario_loads(filename, name):
    """Each named scenario of every diagrams/*.yaml file loads and validates."""
    scenario = load_scenario(DIAGRAMS / filename, name)
    assert scenario.duration_s > 0


def test_the_plant_is_drakes_config_with_the_projects_defaults():
    """`plant` is Drake's MultibodyPlantConfig: Drake's defaults but for SAP, point contact and
    a 0.5 mm penetration allowance; an override merges field by field; `simulator` is Drake's
    SimulatorConfig with its defaults; a copy of a scenario equals it, shares neither struct
    with it, and differs once one of their fields does."""
    import copy

    from pydrake.multibody.plant import MultibodyPlantConfig
    from pydrake.systems.analysis import SimulatorConfig

    scenario = load_scenario(SCENARIOS, "momentum_balance", "{plant: {time_step: 5e-4}}")
    assert isinstance(scenario.plant, MultibodyPlantConfig)
    expected = MultibodyPlantConfig(time_step=5e-4, discrete_contact_approximation="sap",
                                    contact_model="point", penetration_allowance=5e-4)
    assert repr(scenario.plant) == repr(expected)
    assert repr(scenario.simulator) == repr(SimulatorConfig())
    assert (scenario.ground.friction_coefficient, scenario.ground.slope_rad) == (1.0, 0.0)
    twin = copy.deepcopy(scenario)
    assert twin == scenario
    twin.plant.time_step, twin.simulator.accuracy = 1e-4, 1e-2
    assert (scenario.plant.time_step, scenario.simulator.accuracy) == (5e-4, 1e-4)
    assert twin != scenario


def test_the_controller_solves_with_the_scenarios_cascade_options():
    """`controller.solver` is the CascadeOptions the controller's cascade solves
    with: the controller's defaults (OSQP eps 1e-6, 1000 iterations, no polishing, violation
    tolerance max(1e-6, 10 eps_abs)), and a scenario's values, OSQP options included (an int
    stays an int, as OSQP needs)."""
    from drake_hid.control.controller import default_solver_options
    from drake_hid.hqp import CascadeOptions
    from drake_hid.sim.builder import build_diagram

    scenario = load_scenario(SCENARIOS, "momentum_balance")
    assert scenario.controller.solver == default_solver_options()
    assert default_solver_options().violation_bound() == max(1e-6, 10.0 * 1e-6)
    assert CascadeOptions().violation_bound() == 1e-6
    text = ("{controller: !Hierarchical {solver: {eps_abs: 1e-8, violation_tolerance: 3e-6, "
            "osqp_options: {max_iter: 50, rho: 0.2}}}}")
    scenario = load_scenario(SCENARIOS, "momentum_balance", text)
    options = build_diagram(scenario).controller.solver.options
    assert options is not None and options == scenario.controller.solver
    assert (options.eps_abs, options.violation_bound()) == (1e-8, 3e-6)
    assert options.osqp_options == {"max_iter": 50, "rho": 0.2}
    assert type(options.osqp_options["max_iter"]) is int


def test_momentum_balance_is_the_seed_hierarchy():
    """momentum_balance has two levels, named constraints and motion, with the seed's tasks."""
    scenario = load_scenario(SCENARIOS, "momentum_balance")
    kinds = [[type(t).__name__ for t in level.tasks]
             for level in scenario.controller.levels]
    assert kinds == [["NewtonEuler", "TorqueLimits", "Contact", "CenterOfPressure", "Friction",
                      "JointAccelerationLimits"], ["Momentum", "Posture", "ForceRegularizer"]]


def test_override_text_is_applied_on_top():
    """--scenario_text values replace the file's, the rest is kept."""
    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{duration_s: 2.5, ground: {friction_coefficient: 0.6}}")
    assert scenario.duration_s == 2.5 and scenario.ground.friction_coefficient == 0.6
    assert len(scenario.controller.levels) == 2


@pytest.mark.parametrize("text, key", [
    ("{bogus_key: 1}", "bogus_key"),
    ("{ground: {friction_coefficent: 1.0}}", "friction_coefficent"),
    ("{pushes: [{body: pelvis, force: [1, 2, 3]}]}", "force"),
    ("{duration_s: [1, 2]}", "duration_s"),
    ("{random_seed: 1.5}", "random_seed"),
    ("{robot: {weld_torso: maybe}}", "weld_torso"),
    ("{duration_s: -1.0}", "duration_s"),
    ("{duration_s: 0}", "duration_s"),
    ("{actuator: magic}", "actuator"),
    ("{controller: pid}", "controller"),
    ("{robot: {variant: humanoid}}", "robot.variant"),
    ("{robot: {stance_method: level}}", "robot.stance_method.*sarcos_upright.*'level'"),
    ("{robot: {description: models/talos/talos.yaml, stance_method: sarcos_upright}}",
     "robot.stance_method 'sarcos_upright' is the Sarcos model's.*use 'optimize'"),
    ("{ground: {friction_coefficient: 0.0}}", "ground.friction_coefficient"),
    ("{ground: {friction_coefficient: -0.3}}", "ground.friction_coefficient"),
    ("{ground: {slope_rad: 0.7}}", "ground.slope_rad"),
    ("{plant: {time_step: 0.002}}", "plant.time_step"),
    ("{plant: {time_step: 0.0}}", "plant.time_step"),
    ("{plant: {contact_model: magic}}", "plant.contact_model"),
    ("{plant: {discrete_contact_approximation: magic}}", "plant.discrete_contact_approximation"),
    ("{plant: {penetration_allowance: -1e-3}}", "plant.penetration_allowance"),
    ("{plant: {stiction_tolerance: 0.0}}", "plant.stiction_tolerance"),
    ("{plant: {sap_near_rigid_threshold: -1.0}}", "plant.sap_near_rigid_threshold"),
    ("{plant: {contact_surface_representation: mesh}}", "plant.contact_surface_representation"),
    ("{plant: {penetration_allowance: .inf}}", "plant.penetration_allowance"),
    ("{simulator: {integration_scheme: magic}}", "simulator.integration_scheme"),
    ("{simulator: {max_step_size: 0.0}}", "simulator.max_step_size"),
    ("{simulator: {accuracy: -1.0}}", "simulator.accuracy"),
    ("{simulator: {target_realtime_rate: -1.0}}", "simulator.target_realtime_rate"),
    ("{simulator: {start_time: 1.0}}", "simulator.start_time"),
    ("{pushes: [{body: pelvis, force_W: [50.0, 0.0]}]}", r"pushes\[0\].force_W"),
    ("{pushes: [{body: pelvis, duration_s: -0.1, force_W: [1, 0, 0]}]}",
     r"pushes\[0\].duration_s"),
    ("{pushes: [{body: '', force_W: [1, 0, 0]}]}", r"pushes\[0\].body"),
    ("{controller: !Hierarchical {levels: []}}", "controller.levels"),
    ("{controller: !Hierarchical {solver: {max_iter: 0}}}", "max_iter"),
    ("{controller: !Hierarchical {solver: {max_iter: 0}}}",
     "controller.solver.max_iter must be a positive integer"),
    ("{controller: !Hierarchical {solver: {eps_abs: 0.0}}}",
     "controller.solver.eps_abs"),
    ("{controller: !Hierarchical {solver: {violation_tolerance: -1e-6}}}",
     "controller.solver.violation_tolerance"),
    ("{controller: !Hierarchical {solver: {row_norm_range: [1.0, 0.5]}}}",
     "controller.solver.row_norm_range"),
    ("{controller: !Hierarchical {solver: {osqp_options: {polish: 1}}}}",
     "controller.solver.osqp_options: unknown OSQP setting"),
    ("{controller: !Orthogonal {tasks: [!CenterOfMass {}, !Posture {weight: 0}]}}",
     r"controller.tasks\[1\].weight \(!Posture\) must be a finite number > 0"),
    ("{references: {keyframes: [{time_s: 1.0}, {time_s: 0.5}]}}", "time_s"),
    ("{references: {com_sine: {start_s: .nan}}}", "references.com_sine.start_s"),
    ("{references: {keyframes: [{time_s: 1.0, force_share: [0.0, 0.0]}]}}",
     r"keyframes\[0\].force_share"),
    ("{references: {keyframes: [{time_s: 1.0, force_share: [0.0, 1.0], contact: [true, false]}]}}",
     r"keyframes\[0\].force_share"),
    ("{references: {com_sine: {start_s: -1.0}}}", "references.com_sine.start_s"),
    ("{run: !TorqueBench {initial_position: .nan}}", "run.initial_position"),
])
def test_bad_input_is_a_scenario_error_naming_the_key(text, key):
    """Unknown keys, wrong types and bad values raise ScenarioError whose message names the key."""
    with pytest.raises(ScenarioError, match=key):
        load_scenario(SCENARIOS, "momentum_balance", text)


def test_unparsable_number_is_a_scenario_error():
    """A string where a number belongs ({duration_s: abc}) raises ScenarioError quoting the text
    (pydrake raises a bare ValueError here, whose message does not name the key)."""
    with pytest.raises(ScenarioError, match="duration_s: abc"):
        load_scenario(SCENARIOS, "momentum_balance", "{duration_s: abc}")


def test_unknown_scenario_name_lists_the_valid_ones():
    """An unknown scenario name raises ScenarioError naming it and the file's valid names."""
    with pytest.raises(ScenarioError, match="no_such_scenario.*momentum_balance"):
        load_scenario(SCENARIOS, "no_such_scenario")


def test_missing_file_is_a_scenario_error(tmp_path):
    """A missing file raises ScenarioError naming the path; a file holding several scenarios
    needs a name."""
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ScenarioError, match="missing.yaml"):
        load_scenario(missing, "momentum_balance")
    with pytest.raises(ScenarioError, match="scenario_name"):
        load_scenario(SCENARIOS)


def test_file_with_a_bad_key_names_it(tmp_path):
    """An unknown key inside a scenario file raises ScenarioError naming the file, the scenario
    and the key."""
    path = tmp_path / "bad.yaml"
    path.write_text("only:\n  duration_s: 1.0\n  plant: {tme_step: 0.001}\n")
    with pytest.raises(ScenarioError, match="only.*tme_step"):
        load_scenario(path, "only")


def test_bad_push_body_is_caught_at_build_time_naming_valid_bodies():
    """A push on a body the robot does not have passes the schema but PushSource raises
    ScenarioError naming the push, the bad name and the valid bodies (pelvis among them)."""
    scenario = load_scenario(SCENARIOS, "push_recovery",
                             "{pushes: [{body: torsoo, force_W: [50, 0, 0]}]}")
    plant = MultibodyPlant(1e-3)
    robot = add_robot(plant, scenario.robot.variant, weld_torso=scenario.robot.weld_torso)
    plant.Finalize()
    with pytest.raises(ScenarioError, match=r"pushes\[0\].body.*torsoo.*pelvis"):
        PushSource(plant, scenario.pushes, robot)
    PushSource(plant, [Push(body="pelvis", force_W=[50.0, 0.0, 0.0])], robot)


@pytest.mark.parametrize("text, key", [
    ("{duration_s: abc}", "duration_s must be a number"),
    ("{plant: {time_step: fast}}", "plant.time_step must be a number"),
    ("{robot: {weld_torso: 3}}", "robot.weld_torso must be true or false"),
    ("{random_seed: 1.5}", "random_seed must be an integer"),
    ("{pushes: [{body: pelvis, start_s: x}]}", "pushes[0].start_s must be a number"),
    ("{pushes: [{body: pelvis, force_W: [1, true, 0]}]}", "pushes[0].force_W[1] must be a number"),
    ("{references: {keyframes: [{time_s: zero}]}}",
     "references.keyframes[0].time_s must be a number"),
    ("{pushes: {body: pelvis}}", "pushes must be a list"),
])
def test_wrong_type_names_the_nested_key(text, key):
    """A value of the wrong type in an override names its full key path and the expected type
    (pydrake's own message names neither for numbers)."""
    with pytest.raises(ScenarioError, match=re.escape(key)):
        load_scenario(SCENARIOS, "momentum_balance", text)


@pytest.mark.parametrize("text", ["not yaml: [", "{duration_s: 1", "[1, 2]"])
def test_text_that_is_not_a_scenario_mapping_is_a_scenario_error(text):
    """Override text that is not YAML, or not a mapping, raises ScenarioError quoting it (the
    YAML parser's own exceptions used to escape as tracebacks)."""
    with pytest.raises(ScenarioError, match=re.escape(repr(text))):
        load_scenario(SCENARIOS, "momentum_balance", text)


def test_broken_scenario_file_is_a_scenario_error(tmp_path):
    """A scenario file that is not YAML raises ScenarioError naming the file."""
    path = tmp_path / "broken.yaml"
    path.write_text("only:\n  duration_s: [1.0\n")
    with pytest.raises(ScenarioError, match="broken.yaml"):
        load_scenario(path, "only")


def test_a_push_on_the_world_is_refused():
    """`world` is a body of the plant but not of the robot: a push on it would do nothing, so
    PushSource refuses it like any other body the robot does not have."""
    plant = MultibodyPlant(1e-3)
    robot = add_robot(plant)
    plant.Finalize()
    with pytest.raises(ScenarioError, match=r"pushes\[0\].body.*'world'"):
        PushSource(plant, [Push(body="world", force_W=[50.0, 0.0, 0.0])], robot)


def test_every_bad_value_is_named():
    """Two values of the wrong type in one override are both named with their keys (pydrake
    reports only one of them, without its key)."""
    with pytest.raises(ScenarioError, match=r"duration_s must be a number, got 'y'; "
                                            r"estimator.stance_force_threshold_n must be a number"):
        load_scenario(SCENARIOS, "momentum_balance",
                      "{duration_s: y, estimator: {stance_force_threshold_n: T}}")


def test_numbers_plain_yaml_reads_as_text_are_not_blamed():
    """`1e-1` is a number to the typed loader though plain YAML reads it as text: an error
    elsewhere in the same override names only the bad value."""
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "momentum_balance", "{duration_s: 1e-1, random_seed: x}")
    assert "random_seed must be an integer, got 'x'" in str(error.value)
    assert "duration_s must be" not in str(error.value)
    assert load_scenario(SCENARIOS, "momentum_balance", "{duration_s: 1e-1}").duration_s == 0.1


LEVELS = "{controller: !Hierarchical {levels: [{name: a, tasks: [%s]}]}}"


@pytest.mark.parametrize("text, message", [
    # An entry without a tag: pydrake's loader quietly made it the union's first option
    # (a NewtonEuler task).
    (LEVELS % "Posture", "controller.levels[0].tasks[0] needs a tag, one of "
                         "!NewtonEuler, !TorqueLimits"),
    (LEVELS % "Posture", "got 'Posture' (write it as !Posture {})"),
    (LEVELS % "{weight: 0.1}", "tasks[0] needs a tag"),
    (LEVELS % "3", "tasks[0] needs a tag"),
    (LEVELS % "!Postur {}", "tasks[0]: unknown tag !Postur; valid tags: !NewtonEuler"),
    (LEVELS % "!NewtonEuler {hard: maybe}",
     "controller.levels[0].tasks[0].hard must be true or false, got 'maybe'"),
    (LEVELS % "!Posture {wieght: 1}", "tasks[0].wieght is not a field of "),
    # A scalar where a list or a mapping belongs (a bare TypeError or just the value before).
    ("{pushes: 3}", "pushes must be a list, got 3"),
    ("{controller: !Hierarchical {levels: 3}}", "controller.levels must be a list"),
    ("{controller: !Hierarchical {levels: [{tasks: 3}]}}", "levels[0].tasks must be a list"),
    ("{pushes: [{force_W: 5}]}", "pushes[0].force_W must be a list, got 5"),
    ("{plant: 3}", "plant must be a mapping with fields ['time_step'"),
    ("{pushes: [3]}", "pushes[0] must be a mapping with fields ['body'"),
    ("{references: }", "references must be a mapping with fields ['keyframes', 'com_sine'], "
                       "got None"),
    ("{plant: !Foo {}}", "plant takes no tag, got !Foo"),
    # An unknown key, with where it is and what is valid.
    ("{plant: {time_stp: 0.001}}", "plant.time_stp is not a field of plant; valid fields: "
                                   "['time_step'"),
    ("{durations: 1}", "durations is not a field of a scenario; valid fields: ['description'"),
    # The ground's keys, looked for in Drake's MultibodyPlantConfig: where they are.
    ("{plant: {friction_coefficient: 0.6}}", "plant.friction_coefficient is not a field of "
                                             "plant; valid fields: ['time_step'"),
    ("{plant: {friction_coefficient: 0.6}}", "did you mean ground.friction_coefficient?"),
    ("{plant: {ground_slope_rad: 0.1}}", "did you mean ground.slope_rad?"),
    ("{plant: {time_step: fast}}", "plant.time_step must be a number, got 'fast'"),
    ("{simulator: {accuracy: [1]}}", "simulator.accuracy must be a number"),
])
def test_wrong_shape_names_the_key_the_value_and_what_is_valid(text, message):
    """Data of the wrong shape (no tag on a task, a scalar for a list or a mapping, an unknown
    field) is refused before loading, naming the full key path, the value and the valid tags or
    fields."""
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_scenario(SCENARIOS, "momentum_balance", text)


def test_an_untagged_task_in_a_file_is_refused(tmp_path):
    """The same check covers scenario files: an untagged task there names the file, the
    scenario and the entry."""
    path = tmp_path / "untagged.yaml"
    path.write_text("only:\n  controller: !Hierarchical\n    levels:\n"
                    "      - tasks: [!NewtonEuler {}, Posture]\n")
    with pytest.raises(ScenarioError, match=re.escape(
            "scenario 'only': controller.levels[0].tasks[1] needs a tag")):
        load_scenario(path, "only")


@pytest.mark.parametrize("text, message", [
    (LEVELS % "!Posture {wieght: 1}",
     "tasks[0].wieght is not a field of !Posture (controller.levels[0].tasks[0])"),
    (LEVELS % "{hard: true}", "(an untagged entry is not taken as !NewtonEuler)"),
    ("{1: 2}", "every top-level key must be a name (text)"),
])
def test_shape_messages_say_what_to_write(text, message):
    """The messages name the task by its tag, say that an untagged entry (as pydrake's
    yaml_dump_typed writes a union's first option) is not taken as that option, explain a tag
    without a body, and refuse keys that are not names instead of a traceback."""
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_scenario(SCENARIOS, "momentum_balance", text)


@pytest.mark.parametrize("text, check", [
    ("{random_seed: 2.0}", lambda s: s.random_seed == 2),
    ("{robot: {weld_torso: 'true'}}", lambda s: s.robot.weld_torso is True),
    ("{duration_s: '2'}", lambda s: s.duration_s == 2.0),
    ("{pushes: []}", lambda s: s.pushes == []),
    ("{plant: {}}", lambda s: s.plant.time_step == 1e-3),
])
def test_values_the_typed_loader_takes_pass_the_shape_check(text, check):
    """What pydrake's typed loader accepts (2.0 for an int, 'true' for a bool, a quoted
    number, empty lists and mappings) passes the shape check unchanged."""
    assert check(load_scenario(SCENARIOS, "momentum_balance", text))


def test_values_the_typed_loader_takes_are_not_blamed_for_another_error():
    """With another value wrong, the message names only that one, not 2.0 for an int or
    'true' for a bool."""
    text = "{random_seed: 2.0, robot: {weld_torso: 'true'}, duration_s: abc}"
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "momentum_balance", text)
    problems = str(error.value)[len(f"scenario_text {text!r}: "):]  # after the quoted text
    assert problems.startswith("duration_s must be a number, got 'abc'"), problems
    assert "random_seed" not in problems and "weld_torso" not in problems


def test_a_file_with_anchors_and_merge_keys_loads(tmp_path):
    """YAML anchors and merge keys (as diagrams/slope.yaml uses) pass the shape check."""
    path = tmp_path / "merged.yaml"
    path.write_text("base: &base\n  duration_s: 1.5\n  plant: {time_step: 0.0005}\n"
                    "  controller: !Hierarchical\n    levels:\n"
                    "      - tasks: [!NewtonEuler {}, !Contact {}, !Posture {}]\n"
                    "derived:\n  <<: *base\n  description: merged\n")
    scenario = load_scenario(path, "derived")
    assert (scenario.duration_s, scenario.plant.time_step, scenario.description) == (
        1.5, 0.0005, "merged")


def test_a_tag_without_a_body_says_so(tmp_path):
    """`- !Posture` (no `{}`) in a file is a YAML error; the message says what to write."""
    path = tmp_path / "bare_tag.yaml"
    path.write_text("only:\n  controller: !Hierarchical\n    levels:\n      - tasks:\n"
                    "          - !Posture\n")
    with pytest.raises(ScenarioError,
                       match=re.escape("a task's tag needs a body, even an empty one")):
        load_scenario(path, "only")


def test_the_seed_loop_is_one_key_beneath_the_scenarios_own():
    """`loop: seed` stands for the seed's robot loop (scenario.LOOPS): hydraulic actuators,
    sensors, the estimator and one tick of delay on the controller's state input; a
    key the scenario or its overrides give wins over it, so one part can be swapped back."""
    seed = load_scenario(SCENARIOS, "momentum_balance", "{loop: seed}")
    assert (type(seed.actuator), seed.sensors.enabled, seed.estimator.enabled,
            seed.delay_ticks) == (Hydraulic, True, True, 1)
    swapped = load_scenario(SCENARIOS, "momentum_balance",
                            "{loop: seed, actuator: !Ideal {}, delay_ticks: 0}")
    assert (swapped.actuator, swapped.sensors.enabled, swapped.estimator.enabled,
            swapped.delay_ticks) == (Ideal(), True, True, 0)
    # The scenario's own keys outside the loop's are kept.
    plain = load_scenario(SCENARIOS, "momentum_balance")
    assert seed.pushes == plain.pushes and seed.duration_s == plain.duration_s
    assert plain.loop == "ideal" and plain.actuator == Ideal() and not plain.estimator.enabled


def test_the_seed_loop_in_a_file_and_overridden_by_the_text(tmp_path):
    """A file's `loop: seed` is beneath the file's other keys and the override text; the text's
    `loop: ideal` drops the loop's keys (the file's own keys stay)."""
    path = tmp_path / "loop.yaml"
    text = pathlib.Path(SCENARIOS).read_text()
    path.write_text(text.replace("momentum_balance:\n", "momentum_balance:\n  loop: seed\n"
                                 "  sensors: {enabled: false}\n  estimator: {enabled: false}\n",
                                 1))
    from_file = load_scenario(path, "momentum_balance")
    assert (type(from_file.actuator), from_file.sensors.enabled,
            from_file.delay_ticks) == (Hydraulic, False, 1)
    ideal = load_scenario(path, "momentum_balance", "{loop: ideal}")
    assert (ideal.actuator, ideal.delay_ticks) == (Ideal(), 0)


@pytest.mark.parametrize("value", ["robot", 3, "Seed"])
def test_an_unknown_loop_names_the_key_and_the_valid_ones(value):
    with pytest.raises(ScenarioError, match=r"loop must be one of \['ideal', 'seed'\], got "):
        load_scenario(SCENARIOS, "momentum_balance", f"{{loop: {value}}}")


@pytest.mark.parametrize("text, message", [
    ("{actuator: hydraulic}", "actuator needs a tag, one of !Ideal, !Hydraulic; got 'hydraulic'; "
     "did you mean actuator: !Hydraulic {}?"),
    ("{actuator: ideal}", "did you mean actuator: !Ideal {}?"),
    ("{hydraulic: {substeps: 2}}", "hydraulic is not a field of a scenario; valid fields: "),
    ("{hydraulic: {substeps: 2}}", "did you mean actuator: !Hydraulic {...}"),
    ("{controller: orthogonal}", "controller needs a tag, one of !Hierarchical, !Orthogonal; got "
     "'orthogonal'; did you mean controller: !Orthogonal {}?"),
    ("{controller: hierarchical}", "did you mean controller: !Hierarchical {}?"),
    ("{hierarchical_controller: {levels: []}}", "did you mean controller: !Hierarchical {...}"),
    ("{orthogonal_controller: {distribution: min_torque}}",
     "did you mean controller: !Orthogonal {...}"),
    ("{torque_bench: {enabled: true}}", "torque_bench is not a field of a scenario"),
    ("{torque_bench: {enabled: true}}", "did you mean run: !TorqueBench {...}"),
    ("{run: torque_bench}", "run needs a tag, one of !Balance, !TorqueBench"),
    ("{actuator: {substeps: 2}}", "actuator needs a tag, one of !Ideal, !Hydraulic"),
    ("{run: !TorqueBench {enabled: true}}", "enabled is not a field of !TorqueBench (run)"),
])
def test_a_mode_string_or_a_sibling_block_is_refused_naming_the_tagged_form(text, message):
    """The actuator, the controller and the run are tagged unions: a mode string, a sibling
    block or an untagged mapping is refused before anything is built, naming the key, the value
    and the tagged form."""
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "momentum_balance", text)
    assert message in str(error.value)


def test_an_override_with_the_same_tag_merges_and_another_tag_replaces():
    """A union member given with the tag it already has merges field by field (the seed loop's
    gains file and pressure scaling stay beside the override's substeps; the scenario's levels
    beside the override's period); another tag replaces the member with that class's defaults
    and the override's fields."""
    from drake_hid.control.controller import Hierarchical
    from drake_hid.control.orthogonal import Orthogonal
    from drake_hid.sim.scenario import LOOPS

    seed = load_scenario(SCENARIOS, "momentum_balance", "{loop: seed}")
    merged = load_scenario(SCENARIOS, "momentum_balance",
                           "{loop: seed, actuator: !Hydraulic {substeps: 2}}")
    assert merged.actuator == Hydraulic(substeps=2, gains_file=LOOPS["seed"]["actuator"][
        "gains_file"], pressure_scaled_compensation=True)
    assert seed.actuator.substeps == 4 and seed.actuator.gains_file == merged.actuator.gains_file
    assert load_scenario(SCENARIOS, "momentum_balance",
                         "{loop: seed, actuator: !Ideal {}}").actuator == Ideal()
    plain = load_scenario(SCENARIOS, "momentum_balance")
    period = load_scenario(SCENARIOS, "momentum_balance",
                           "{controller: !Hierarchical {period_s: 0.002}}")
    assert isinstance(period.controller, Hierarchical) and period.controller.period_s == 0.002
    assert period.controller.levels == plain.controller.levels and plain.controller.levels
    orthogonal = load_scenario(SCENARIOS, "momentum_balance",
                               "{controller: !Orthogonal {distribution: min_torque}}")
    assert orthogonal.controller == Orthogonal(distribution="min_torque")
    bench = load_scenario(SCENARIOS, "torque_tracking_15hz",
                          "{run: !TorqueBench {amplitude_nm: 1.0}}")
    assert (bench.run.joint, bench.run.frequency_hz, bench.run.amplitude_nm) == (
        "L_KFE", 15.0, 1.0)


def test_the_unions_read_naturally_in_python():
    """A Python caller builds the same scenario as the YAML from the members' classes, and a
    value of no member's class is refused naming the key and the tags."""
    from drake_hid.actuators.torque_bench import TorqueBench
    from drake_hid.control.orthogonal import Orthogonal
    from drake_hid.sim.scenario import Balance, Scenario, validate

    scenario = Scenario(actuator=Hydraulic(substeps=2), controller=Orthogonal(),
                        run=TorqueBench(amplitude_nm=1.0))
    assert validate(scenario) == load_scenario(
        None, None, "{actuator: !Hydraulic {substeps: 2}, controller: !Orthogonal {}, "
        "run: !TorqueBench {amplitude_nm: 1.0}}")
    assert Scenario().run == Balance() and Scenario().actuator == Ideal()
    with pytest.raises(ScenarioError, match=r"actuator must be one of !Ideal \{\.\.\.\}, "
                                            r"!Hydraulic \{\.\.\.\} .*got 'hydraulic'"):
        validate(Scenario(actuator="hydraulic", run=TorqueBench()))


def test_the_torque_bench_needs_the_hydraulic_actuator():
    """`run: !TorqueBench` drives a hydraulic joint with the scenario's actuator settings:
    with `actuator: !Ideal {}` it is refused, naming both keys."""
    with pytest.raises(ScenarioError, match=r"run: !TorqueBench .* needs actuator: !Hydraulic "
                                            r"\{\.\.\.\}, got !Ideal"):
        load_scenario(SCENARIOS, "torque_tracking_15hz", "{actuator: !Ideal {}}")


@pytest.mark.parametrize("filename, name, text", [
    ("experiments.yaml", "push_recovery", "{loop: seed}"),
    ("slope.yaml", "slope_optimal", "{}"),
    ("scenarios.yaml", "torque_tracking_15hz", "{}"),
    ("scenarios.yaml", "momentum_balance",
     "{plant: {penetration_allowance: 3.3e-4, time_step: 0.001}, simulator: {accuracy: 0.3},"
     " model_error: {link_mass_scale: {pelvis: 1.0123456789012345}}}"),
])
def test_a_scenario_pickles_to_an_equal_one(filename, name, text):
    """A Scenario survives pickle (as its YAML: pydrake's MultibodyPlantConfig cannot be pickled)
    as an equal Scenario, Drake's config structs included: what a Dask task that carries one
    needs."""
    import pickle

    scenario = load_scenario(DIAGRAMS / filename, name, text)
    copy = pickle.loads(pickle.dumps(scenario))
    assert copy == scenario
    assert copy.plant.penetration_allowance == scenario.plant.penetration_allowance


def test_a_pickled_scenarios_floats_are_exact():
    """Every float comes back bit for bit (200 random values over 17 decades)."""
    import pickle
    import random

    scenario = load_scenario(SCENARIOS, "momentum_balance")
    generator = random.Random(7)
    for _ in range(200):
        value = generator.random() * 10.0 ** generator.randint(-8, 8)
        scenario.model_error.link_mass_scale = {"pelvis": value}
        scenario.pushes = [Push(body="torso", force_W=[value, -value, 1.0 / value])]
        copy = pickle.loads(pickle.dumps(scenario))
        assert copy.model_error.link_mass_scale["pelvis"] == value
        assert copy.pushes[0].force_W == [value, -value, 1.0 / value]
