"""Scenarios as data: typed dataclasses loaded from YAML with Drake's `yaml_load_typed`.

A YAML file holds named scenarios (top-level keys); `load_scenario(file, name, text)` reads one,
applies an optional override text on top, validates every value and raises `ScenarioError`
naming the key, the value and what is valid, before anything is built or simulated.
"""


import copy
import dataclasses
import math
import pathlib
import typing
from dataclasses import dataclass, field
from typing import List, Union

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_hid import yaml_safety
from drake_hid.actuators.hydraulic import Hydraulic
from drake_hid.actuators.torque_bench import TorqueBench
from drake_hid.actuators.tuning import TunedActuatorGains
from drake_hid.control.capture import CapturePlannerConfig, validate_capture_planner
from drake_hid.control.controller import Hierarchical
from drake_hid.control.faults import FaultsConfig, MonitorConfig
from drake_hid.control.orthogonal import Orthogonal, validate_orthogonal_config
from drake_hid.control.references import ReferenceConfig, validate_references
from drake_hid.errors import ScenarioError
from drake_hid.robot.description import STANCE_METHODS
from drake_hid.robot.model import MODELS_DIR, PACKAGE_NAME, SARCOS_STANCES
from drake_hid.sensors import (
    ForceTorqueSensorConfig, ImuConfig, JointSensorsConfig, LoadCellConfig)
from drake_hid.sensors.estimator import EstimatorConfig
from drake_hid.sim.model_error import ModelErrorConfig
from drake_hid.tasks import EquationsOfMotion, Momentum
from drake_hid.validation import check_member, check_number, check_one_of
from drake_hid.viz.overlays import VisualizationConfig, validate_visualization
from drake_hid.yaml_safety import schema_fields

# `loop: seed`, the seed's robot: the scenario keys it stands for, taken below the scenario's own
# keys and its overrides (so one part can be swapped back: `{loop: seed, actuator: !Ideal {}}`;
# `actuator: !Hydraulic {substeps: 2}` keeps the loop's other hydraulic settings).
# Hydraulic force loops with the legs' tuned gains (models/sarcos_lower_body/tuned_gains.yaml,
# written by `python examples/tune_actuators.py --output
# models/sarcos_lower_body/tuned_gains.yaml`; the 25-DoF model's torso and arms keep the hand-set
# ones: tuned by `--upper-body` for their widest bandwidth, the reach on this loop misses its CoM
# by more, docs/results/torque_tracking.md), their integral terms, and the velocity compensation
# scaled with the chambers' pressures; the sensors at their default rates and noise (sources in
# models/sarcos_lower_body/README.md and drake_hid/sensors); the invariant EKF on them, its joint
# velocities corrected to keep the stance soles still (`joint_velocities: stance`); and the
# robot's one tick between a state and the torques made from it (`delay_ticks: 1`). Each choice is
# the one under which the seed's loop stood the push table's falls (docs/results/seed_loop.md:
# with the complementary filter the torso right and left 9.5 Ns pushes fell, without the pressure
# scaling or the tuned gains torso front and back high, with the encoders' filtered joint
# velocities torso front on 7 of 8 noise draws, docs/experiments.md).
TUNED_GAINS_FILE = MODELS_DIR / PACKAGE_NAME / "tuned_gains.yaml"
LOOPS = {
    "ideal": {},
    "seed": {"actuator": {"_tag": "!Hydraulic", "gains_file": str(TUNED_GAINS_FILE),
                          "pressure_scaled_compensation": True},
             "sensors": {"enabled": True},
             "estimator": {"enabled": True, "kind": "ekf", "joint_velocities": "stance"},
             "delay_ticks": 1},
}
VARIANTS = ("lower_body", "25dof")
CONTACT_APPROXIMATIONS = ("sap", "lagged", "similar", "tamsi")
CONTACT_MODELS = ("point", "hydroelastic_with_fallback", "hydroelastic")
CONTACT_SURFACE_REPRESENTATIONS = ("polygon", "triangle")
# Keys a reader may look for in `plant` (Drake's MultibodyPlantConfig), and where they are.
GROUND_KEYS = {"plant.friction_coefficient": "ground.friction_coefficient",
               "plant.ground_slope_rad": "ground.slope_rad"}
# Keys a reader may write for a tagged union's member (a sibling block beside a mode string), and
# the member's form.
UNION_KEYS = {
    "hydraulic": "actuator: !Hydraulic {...} (the hydraulic settings are the body of the tag)",
    "hierarchical_controller": "controller: !Hierarchical {...} (its settings, e.g. levels, are "
                               "the body of the tag)",
    "orthogonal_controller": "controller: !Orthogonal {...} (its settings are the body of the tag)",
    "torque_bench": "run: !TorqueBench {...} (its settings, without enabled, are the body of the "
                    "tag; a balance run is run: !Balance {})",
}
# A push above this is no test of balance: the contact solver diverges on a 1e10 N push.
MAX_PUSH_FORCE_N = 1e6


@dataclass
class Push:
    """An external force on a named body during a time window.

    Attributes:
        body: Name of the body pushed (e.g. pelvis, torso).
        start_s: When the push starts [s]. duration_s: how long it lasts [s].
        force_W: Force in World [N].
        p_BoBq_B: Application point in the body's frame [m].
    """

    body: str = "pelvis"
    start_s: float = 1.0
    duration_s: float = 0.1
    force_W: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    p_BoBq_B: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class Ideal:
    """Ideal actuators, a scenario's `actuator: !Ideal {}`: the controller's torques go to the
    plant as they are."""


# What drives the joints: `!Ideal {}` or `!Hydraulic {...}` (`drake_hid.actuators.hydraulic`).
Actuator = Union[Ideal, Hydraulic]
# What computes the torques: `!Hierarchical {...}` (`drake_hid.control.controller`) or
# `!Orthogonal {...}` (`drake_hid.control.orthogonal`).
Controller = Union[Hierarchical, Orthogonal]


@dataclass
class Balance:
    """A balance run, a scenario's `run: !Balance {}`: the robot's Diagram (`build_diagram`)
    simulated for `duration_s`."""


# What a scenario runs: `!Balance {}` or `!TorqueBench {...}` (`actuators/torque_bench.py`: one
# hydraulic joint of a fixed-base leg tracking a sine torque, with the scenario's
# `actuator: !Hydraulic` settings).
Run = Union[Balance, TorqueBench]


@dataclass
class RobotConfig:
    """Which model to simulate.

    Attributes:
        variant: The Sarcos model: `lower_body` (17 DoF) or `25dof` (with arms), the robot
            descriptions models/sarcos_lower_body/lower_body.yaml and 25dof.yaml.
        description: Another robot: the path of its robot description file
            (`drake_hid.robot.description`), relative to the working directory or to the
            repository's root; when given, `variant` is not used.
        weld_torso: Weld the torso joints (the seed's 14-DoF experiments; the description's
            `torso_joints`).
        stance_method: How the standing pose is found, in place of the description's
            `stance.method` ("" keeps it): one of `robot.description.STANCE_METHODS`. The
            Sarcos variants stand by `sarcos_pitch_search` (the pelvis leans back about
            0.24 rad); `sarcos_upright` stands them with the pelvis level.
    """

    variant: str = "lower_body"
    description: str = ""
    weld_torso: bool = True
    stance_method: str = ""


def default_plant_config() -> MultibodyPlantConfig:
    """The simulated plant's `MultibodyPlantConfig`: Drake's defaults (1 ms step, sampled output
    ports, its stiction tolerance) but for SAP with point contact (the feet's contact spheres)
    and a penetration allowance of 0.5 mm."""
    return MultibodyPlantConfig(discrete_contact_approximation="sap", contact_model="point",
                                penetration_allowance=5e-4)


@dataclass
class GroundConfig:
    """The ground half-space the robot stands on.

    Attributes:
        friction_coefficient: Static (and dynamic) friction between feet and ground.
        slope_rad: Inclination of the ground [rad]; the fall line runs along World y.
    """

    friction_coefficient: float = 1.0
    slope_rad: float = 0.0


@dataclass
class SensorsConfig:
    """The robot's sensors (joint encoders and velocity filter, load cells, foot F/T, IMU).

    They are added to the Diagram and logged when `enabled`; the controller still reads the
    true state until a state estimator consumes them.
    """

    enabled: bool = False
    joints: JointSensorsConfig = field(default_factory=JointSensorsConfig)
    load_cells: LoadCellConfig = field(default_factory=LoadCellConfig)
    force_torque: ForceTorqueSensorConfig = field(default_factory=ForceTorqueSensorConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)


@dataclass
class Scenario:
    """One simulation: the robot, the plant, the controller, the references and the pushes.

    Attributes:
        description: Free text shown in summaries.
        run: `!Balance {}` (the robot balancing: everything below) or `!TorqueBench {...}` (the
            torque-tracking bench of one hydraulic joint, with the scenario's duration_s, plant
            time step and sampled output ports, and `actuator: !Hydraulic` settings).
        duration_s: Simulated time [s].
        actuator: `!Ideal {}` (torques straight to the plant) or `!Hydraulic {...}` (the
            pistons and their force loops, with these settings).
        controller: `!Hierarchical {...}` (hierarchical inverse dynamics: the levels, the
            solver) or `!Orthogonal {...}` (orthogonal decomposition), with its settings.
        random_seed: Seed of every noise source in the diagram: combined with each sensor's own
            seed (`builder.noise_config`); 0 keeps the sensors' own seeds.
        loop: `ideal` (the keys below as given) or `seed`: the seed's robot loop, hydraulic
            actuators, sensors, the state estimator and the one-tick delay (`LOOPS`), beneath
            the scenario's own keys, which may swap any part back.
        delay_ticks: Controller ticks between the state (the plant's, or the estimate) and the
            controller reading it (`drake_hid.sim.delay.SampleDelay`): the robot's loop has 1, so
            that a tick's torques answer the state of the tick before. Unlike
            `plant.use_sampled_output_ports: false` it leaves the plant's coupling with the
            hydraulic actuators as it is.
        plant: Drake's `MultibodyPlantConfig` of the simulated plant (`default_plant_config`);
            `time_step` at most 1 ms. `use_sampled_output_ports` true (Drake's default): the
            plant steps in an unrestricted update, which Drake runs before the other systems'
            discrete updates at the same instant, so the 1 kHz controller's tick at t reads the
            state of t + time_step and its torques drive the step that starts there: no delay
            with ideal actuators (the hydraulic actuators' own update adds one tick). False: the
            plant steps in a discrete update beside the controller's; the tick at t reads the
            state of t and its torques reach the plant one tick later, as on hardware.
        ground: The ground's friction and slope.
        simulator: Drake's `SimulatorConfig` of a balance run (`ApplySimulatorConfig`);
            `run_scenario`'s `realtime_rate`, where given, replaces its target_realtime_rate.
    """

    description: str = ""
    run: Run = field(default_factory=Balance)
    duration_s: float = 5.0
    actuator: Actuator = field(default_factory=Ideal)
    controller: Controller = field(default_factory=Hierarchical)
    random_seed: int = 0
    loop: str = "ideal"
    delay_ticks: int = 0
    robot: RobotConfig = field(default_factory=RobotConfig)
    plant: MultibodyPlantConfig = field(default_factory=default_plant_config)
    ground: GroundConfig = field(default_factory=GroundConfig)
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    references: ReferenceConfig = field(default_factory=ReferenceConfig)
    pushes: List[Push] = field(default_factory=list)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    capture_planner: CapturePlannerConfig = field(default_factory=CapturePlannerConfig)
    # Meshcat overlays, drawn only when the run has a Meshcat (--meshcat, --html).
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)
    # Injected faults (solver failures, corrupted solutions, dropped or stuck state samples,
    # actuator saturation), seeded; none by default.
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    # What counts as a fall, and how many failed ticks a run may have.
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    # The simulated plant's differences from the controller's model (the controller keeps the
    # nominal model); none by default.
    model_error: ModelErrorConfig = field(default_factory=ModelErrorConfig)

    def __eq__(self, other):
        """Field by field; Drake's config structs (`plant`, `simulator`), which pydrake compares
        by identity, by their fields."""
        if type(other) is not Scenario:
            return NotImplemented
        return all(_same_value(getattr(self, name), getattr(other, name))
                   for name in schema_fields(Scenario))

    def __reduce__(self):
        """Pickled as its YAML, read back by pydrake's loader (Drake's config structs `plant`
        and `simulator` cannot be pickled): an equal Scenario, to send to a Dask worker, say."""
        return (_scenario_from_yaml, (yaml_dump_typed(self),))


def _scenario_from_yaml(text: str) -> "Scenario":
    return yaml_load_typed(schema=Scenario, data=text)


def _same_value(a, b) -> bool:
    """a == b, with Drake's config structs compared by their fields."""
    fields = schema_fields(type(a))
    if fields is None or dataclasses.is_dataclass(a):
        return a == b
    return type(a) is type(b) and all(getattr(a, name) == getattr(b, name) for name in fields)


def _non_finite(value, key):
    """(key, value) of the first number in `value` (a dataclass, list, mapping or scalar) that
    is not finite, else None."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (key, value)
    fields = schema_fields(type(value))
    if fields is not None:
        for name in fields:
            found = _non_finite(getattr(value, name), f"{key}.{name}" if key else name)
            if found:
                return found
    elif isinstance(value, (list, tuple)):
        for k, item in enumerate(value):
            found = _non_finite(item, f"{key}[{k}]")
            if found:
                return found
    elif isinstance(value, dict):
        for name, item in value.items():
            found = _non_finite(item, f"{key}.{name}")
            if found:
                return found
    return None


def validate_plant_config(plant: MultibodyPlantConfig, key: str) -> None:
    """Checks the simulated plant's `MultibodyPlantConfig` (scenario key `key`)."""
    check_number(f"{key}.time_step", plant.time_step, 0.0, strict=True)
    if plant.time_step > 1e-3 + 1e-12:
        raise ScenarioError(f"{key}.time_step must be <= 0.001 s (the controller's 1 kHz tick), "
                            f"got {plant.time_step}")
    check_one_of(f"{key}.discrete_contact_approximation", plant.discrete_contact_approximation,
                 CONTACT_APPROXIMATIONS)
    check_one_of(f"{key}.contact_model", plant.contact_model, CONTACT_MODELS)
    if plant.contact_model == "hydroelastic":
        raise ScenarioError(
            f"{key}.contact_model 'hydroelastic' needs hydroelastic geometry, and the robot "
            "models' feet have only point-contact spheres; use 'point' or "
            "'hydroelastic_with_fallback' (point contact where no hydroelastic geometry is)")
    check_number(f"{key}.penetration_allowance", plant.penetration_allowance, 0.0, strict=True)
    check_number(f"{key}.stiction_tolerance", plant.stiction_tolerance, 0.0, strict=True)
    check_number(f"{key}.sap_near_rigid_threshold", plant.sap_near_rigid_threshold, 0.0)
    check_one_of(f"{key}.contact_surface_representation", plant.contact_surface_representation,
                 CONTACT_SURFACE_REPRESENTATIONS)


def validate_simulator_config(simulator: SimulatorConfig, key: str) -> None:
    """Checks a balance run's `SimulatorConfig` (scenario key `key`)."""
    check_one_of(f"{key}.integration_scheme", simulator.integration_scheme,
                 GetIntegrationSchemes())
    check_number(f"{key}.max_step_size", simulator.max_step_size, 0.0, strict=True)
    check_number(f"{key}.accuracy", simulator.accuracy, 0.0, strict=True)
    check_number(f"{key}.target_realtime_rate", simulator.target_realtime_rate, 0.0)
    if simulator.start_time != 0.0:
        raise ScenarioError(f"{key}.start_time must be 0 (the references, pushes and duration_s "
                            f"count from it), got {simulator.start_time!r}")


def validate(scenario: Scenario) -> Scenario:
    """Checks every value of a scenario; raises ScenarioError naming the first bad key."""
    bad = _non_finite(scenario, "")
    if bad is not None:
        raise ScenarioError(f"{bad[0]} must be a finite number, got {bad[1]!r} (no value of a "
                            f"scenario may be nan or inf)")
    check_number("duration_s", scenario.duration_s, 0.0, strict=True)
    check_one_of("loop", scenario.loop, LOOPS)
    if not isinstance(scenario.delay_ticks, int) or not 0 <= scenario.delay_ticks <= 100:
        raise ScenarioError(f"delay_ticks must be an integer from 0 to 100 (controller ticks), "
                            f"got {scenario.delay_ticks!r}")
    check_member("controller", scenario.controller, Controller)
    if not isinstance(scenario.random_seed, int) or scenario.random_seed < 0:
        raise ScenarioError(f"random_seed must be an integer >= 0, got {scenario.random_seed!r}")
    check_one_of("robot.variant", scenario.robot.variant, VARIANTS)
    if scenario.robot.description and not isinstance(scenario.robot.description, str):
        raise ScenarioError(f"robot.description must be a file name, got "
                            f"{scenario.robot.description!r}")
    if scenario.robot.stance_method:
        check_one_of("robot.stance_method", scenario.robot.stance_method, STANCE_METHODS)
        if scenario.robot.description and scenario.robot.stance_method in SARCOS_STANCES:
            raise ScenarioError(
                f"robot.stance_method {scenario.robot.stance_method!r} is the Sarcos model's "
                f"(robot.variant), not one for robot.description "
                f"{scenario.robot.description!r}: use 'optimize'")
    validate_plant_config(scenario.plant, "plant")
    ground = scenario.ground
    check_number("ground.friction_coefficient", ground.friction_coefficient, 0.0, strict=True)
    check_number("ground.slope_rad", ground.slope_rad)
    if abs(ground.slope_rad) >= 0.6:
        raise ScenarioError(f"ground.slope_rad must be within (-0.6, 0.6), got {ground.slope_rad}")
    validate_simulator_config(scenario.simulator, "simulator")
    check_member("actuator", scenario.actuator, Actuator)
    check_member("run", scenario.run, Run)
    bench = scenario.run if isinstance(scenario.run, TorqueBench) else None
    if bench is not None:
        bench.validate("run")
        if bench.settle_s >= scenario.duration_s:
            raise ScenarioError(
                f"run.settle_s ({bench.settle_s}) must be shorter than duration_s "
                f"({scenario.duration_s})")
        if not isinstance(scenario.actuator, Hydraulic):
            raise ScenarioError(
                f"run: !TorqueBench drives a hydraulic joint with the scenario's actuator "
                f"settings: it needs actuator: !Hydraulic {{...}}, got "
                f"!{type(scenario.actuator).__name__}")
    _validate_controller(scenario.controller, scenario.faults, balance=bench is None)
    validate_references(scenario.references)
    hydraulic = scenario.actuator
    if isinstance(hydraulic, Hydraulic):
        hydraulic.validate_loop("actuator")
        if hydraulic.gains_file and not pathlib.Path(hydraulic.gains_file).is_file():
            raise ScenarioError(
                f"actuator.gains_file {hydraulic.gains_file!r} does not exist (write one with "
                f"examples/tune_actuators.py, or leave it empty for the hand-set gains)")
        if hydraulic.gains_file:
            TunedActuatorGains.from_file(hydraulic.gains_file)  # refuses what is not gains
    sensors = scenario.sensors
    sensors.joints.validate("sensors.joints")
    sensors.load_cells.validate("sensors.load_cells")
    sensors.force_torque.validate("sensors.force_torque")
    sensors.imu.validate("sensors.imu")
    scenario.estimator.validate("estimator")
    if scenario.estimator.enabled and not sensors.enabled:
        raise ScenarioError("estimator.enabled needs sensors.enabled: true (the estimator reads "
                            "the joint sensors and the IMU)")
    for k, push in enumerate(scenario.pushes):
        key = f"pushes[{k}]"
        check_number(f"{key}.start_s", push.start_s, 0.0)
        check_number(f"{key}.duration_s", push.duration_s, 0.0, strict=True)
        for name in ("force_W", "p_BoBq_B"):
            values = getattr(push, name)
            if len(values) != 3 or not all(math.isfinite(float(v)) for v in values):
                raise ScenarioError(f"{key}.{name} must be 3 finite numbers, got {values}")
        force = math.sqrt(sum(float(v) ** 2 for v in push.force_W))
        if force > MAX_PUSH_FORCE_N:
            raise ScenarioError(
                f"{key}.force_W must be at most {MAX_PUSH_FORCE_N:g} N in magnitude (the "
                f"simulation's contact solver diverges beyond it), got {push.force_W} "
                f"({force:.3g} N)")
        if not push.body:
            raise ScenarioError(f"{key}.body must name a body of the robot, got {push.body!r}")
    validate_capture_planner(scenario)
    validate_visualization(scenario.visualization)
    scenario.faults.validate("faults")
    scenario.monitor.validate("monitor")
    scenario.model_error.validate("model_error")
    if bench is not None and (scenario.faults != FaultsConfig()
                              or scenario.model_error != ModelErrorConfig()):
        raise ScenarioError(
            "faults and model_error act on a balance run; the torque bench (run: !TorqueBench) "
            "takes neither: leave them at their defaults")
    return scenario


def _validate_controller(controller: Controller, faults: FaultsConfig, balance: bool) -> None:
    """Checks a scenario's `controller` (and the faults that act on one kind only); `balance`:
    the scenario runs it (not the torque bench), so its hierarchy must be complete."""
    if isinstance(controller, Orthogonal):
        validate_orthogonal_config(controller, "controller")
        if faults.solver_failure_rate or faults.corrupted_solution_rate:
            raise ScenarioError(
                "faults.solver_failure_rate and corrupted_solution_rate act on the hierarchical "
                "controller's cascade; controller is !Orthogonal (its state and saturation "
                "faults do apply)")
        for j, task in enumerate(controller.tasks):
            if isinstance(task, Momentum) and any(task.position_integral_gain):
                raise ScenarioError(
                    f"controller.tasks[{j}].position_integral_gain: the orthogonal controller "
                    f"keeps no CoM error integral; it is the hierarchical controller's")
        return
    controller.validate("controller")
    if balance and not controller.levels:
        raise ScenarioError(
            "controller.levels is empty: list the levels, highest priority first, each with "
            "tasks such as !NewtonEuler {} or !Momentum {}")
    tasks = [task for level in controller.levels for task in level.tasks]
    has_equations = any(isinstance(task, EquationsOfMotion) for task in tasks)
    integrating = [task for task in tasks
                   if isinstance(task, Momentum) and any(task.position_integral_gain)]
    if len(integrating) > 1:
        raise ScenarioError(
            f"controller.levels has {len(integrating)} !Momentum tasks with a "
            f"position_integral_gain; the controller keeps one CoM error integral: give the "
            f"gain to one of them")
    if balance and not controller.substitute_torques and not has_equations:
        raise ScenarioError(
            "controller.substitute_torques is false but no level has !EquationsOfMotion {}: "
            "with tau in the decision vector, the equations of motion must be a task (put it "
            "in the first level), or set substitute_torques: true")
    if balance and controller.substitute_torques and has_equations:
        raise ScenarioError(
            "controller.levels has !EquationsOfMotion {} but substitute_torques is true: the "
            "substituted hierarchy has no tau to constrain; set substitute_torques: false or "
            "remove the task")
    check = controller.solution_check
    for name in ("newton_euler_tolerance", "contact_tolerance", "torque_tolerance"):
        check_number(f"controller.solution_check.{name}", getattr(check, name), 0.0,
                     strict=True)


def moved_key_hint(key_path: str) -> str:
    """Where a key looked for in `plant` is (the ground's keys), or the tagged union member a
    sibling block names (`UNION_KEYS`), as a clause to end a message; "" for any other key."""
    if key_path in GROUND_KEYS:
        return (f"; did you mean {GROUND_KEYS[key_path]}? (plant is Drake's MultibodyPlantConfig; "
                f"the ground's friction and slope are in ground)")
    if key_path in UNION_KEYS:
        return f"; did you mean {UNION_KEYS[key_path]}?"
    return ""


_SCALAR_NAMES = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}

# How much of a value or of pydrake's message an error quotes [characters]: a value can be
# large (a long list, or what aliases expand to) and the message should stay readable.
_QUOTED_CHARACTERS = 200


def _clipped(text: str) -> str:
    if len(text) <= _QUOTED_CHARACTERS:
        return text
    return f"{text[:_QUOTED_CHARACTERS]}... ({len(text)} characters)"


def _shown(value) -> str:
    """`repr(value)`, clipped."""
    return _clipped(repr(value))


def _bad_scalar(kind, value) -> bool:
    """Whether plain YAML `value` does not fit the scalar type `kind`."""
    if kind is bool:
        return not isinstance(value, bool) and value not in ("true", "false")
    if kind is str:
        return not isinstance(value, str)
    if isinstance(value, str):
        # Plain YAML reads some numbers as text ("1e-1"); the typed loader takes them.
        try:
            (float if kind is float else int)(value)
            return False
        except ValueError:
            return True
    if isinstance(value, bool):
        return True
    if kind is int and isinstance(value, float):
        return not value.is_integer()  # the typed loader takes 2.0 for 2
    return not isinstance(value, (int, float) if kind is float else int)


def _union_options(kind):
    """The dataclasses of a tagged union type (a task list's items), else None."""
    return typing.get_args(kind) if typing.get_origin(kind) is typing.Union else None


def _tag_names(options) -> str:
    return ", ".join(f"!{option.__name__}" for option in options)


def _tagged_class(options, value):
    """The option whose tag `value` (plain YAML data) carries, else None."""
    tag = value.get("_tag") if isinstance(value, dict) else None
    return next((option for option in options if tag == f"!{option.__name__}"), None)


def _problems(kind, value, path, label=None, scalars=False):
    """Returns a message for each place where `value` (plain YAML data, tags kept as `_tag`)
    does not have the shape of `kind`: a mapping where a dataclass or a Drake config struct
    belongs, with known fields only; a list where a list belongs; a tagged entry where a union
    (a task) belongs; a scalar where a scalar belongs. pydrake's typed loader reports these
    without the key, with only the value, as a bare TypeError, or (an entry with no tag) not at
    all: it takes the union's first option. With `scalars`, also each scalar of the wrong type
    (`_bad_scalar`), which is otherwise left to the loader (it reads "2" as a number); used to
    name the key of an error the loader reports without it."""
    where = label or path or "a scenario"
    if typing.get_origin(kind) is typing.Union and type(None) in typing.get_args(kind):
        # Optional[X]: null, or what X takes.
        if value is None:
            return []
        others = [k for k in typing.get_args(kind) if k is not type(None)]
        kind = others[0] if len(others) == 1 else typing.Union[tuple(others)]
    options = _union_options(kind)
    if options is not None:
        option = _tagged_class(options, value)
        if option is not None:
            body = {k: v for k, v in value.items() if k != "_tag"}
            return _problems(option, body, path, f"!{option.__name__} ({path})", scalars)
        if isinstance(value, dict) and "_tag" in value:
            return [f"{where}: unknown tag {value['_tag']}; valid tags: {_tag_names(options)}"]
        names = {o.__name__.lower(): o.__name__ for o in options}
        if isinstance(value, str) and value in names.values():
            hint = f" (write it as !{value} {{}})"
        elif isinstance(value, str) and value.lower() in names:
            hint = f"; did you mean {path}: !{names[value.lower()]} {{}}?"
        elif isinstance(value, dict):
            # pydrake's yaml_dump_typed writes a union's first option without its tag.
            hint = f" (an untagged entry is not taken as !{options[0].__name__})"
        else:
            hint = ""
        return [f"{where} needs a tag, one of {_tag_names(options)}; got {_shown(value)}{hint}"]
    hints = schema_fields(kind)
    if hints is not None:
        fields = list(hints)
        if not isinstance(value, dict):
            return [f"{where} must be a mapping with fields {fields}, got {_shown(value)}"]
        if "_tag" in value:
            return [f"{where} takes no tag, got {value['_tag']}"]
        problems = []
        for key, item in value.items():
            key_path = f"{path}.{key}" if path else str(key)
            if key not in hints:
                problems.append(f"{key_path} is not a field of {where}; valid fields: "
                                f"{fields}{moved_key_hint(key_path)}")
            else:
                problems += _problems(hints[key], item, key_path, scalars=scalars)
        return problems
    if typing.get_origin(kind) is list:
        if not isinstance(value, list):
            return [f"{where} must be a list, got {_shown(value)}"]
        item_kind = (typing.get_args(kind) or (None,))[0]
        problems = []
        for i, item in enumerate(value):
            problems += _problems(item_kind, item, f"{path}[{i}]", scalars=scalars)
        return problems
    if kind in _SCALAR_NAMES and (isinstance(value, (dict, list))
                                  or scalars and _bad_scalar(kind, value)):
        return [f"{where} must be {_SCALAR_NAMES[kind]}, got {_shown(value)}"]
    return []


def _check_shape(data, context: str) -> None:
    """Raises ScenarioError (prefixed with `context`) naming every shape problem of one
    scenario's plain YAML data."""
    problems = _problems(Scenario, data, "")
    if problems:
        raise ScenarioError(f"{context}{'; '.join(problems)}")


def _explain(error, data):
    """The error text, with the offending key named when pydrake's message lacks it."""
    problems = _problems(Scenario, data, "", scalars=True)
    text = _clipped(str(error))
    return f"{'; '.join(problems)} ({text})" if problems else text


# What pydrake's YAML loading raises on bad input: its own errors (RuntimeError, ValueError), the
# YAML parser's (yaml.YAMLError, for text that is not YAML), AssertionError and TypeError (data
# of the wrong shape, which `_check_shape` reports first with its key).
_YAML_ERRORS = (RuntimeError, ValueError, AssertionError, TypeError, yaml.YAMLError)

# The longest scenario file (or --scenario_text) read [bytes]: 70 times the project's largest
# (diagrams/experiments.yaml, 14 KB); parsing it takes about 1.5 s.
MAX_SCENARIO_BYTES = 1_000_000


def _load_plain(context, *, text=None, path=None):
    """The plain YAML data of override `text` or of the file at `path`, as pydrake's
    `yaml_load` returns it, parsed once and within `yaml_safety`'s bounds (size, aliases,
    nesting, no duplicate key); its errors as ScenarioError prefixed by `context`."""
    try:
        if path is not None:
            return yaml_safety.read_yaml_file(path, max_bytes=MAX_SCENARIO_BYTES)
        return yaml_safety.parse_yaml(text, name="scenario_text", max_bytes=MAX_SCENARIO_BYTES)
    except yaml_safety.RefusedYaml as error:
        raise ScenarioError(f"{context}{error}") from None
    except _YAML_ERRORS as error:
        hint = (" (a task's tag needs a body, even an empty one: !Posture {})"
                if "expected a mapping node, but found scalar" in str(error) else "")
        raise ScenarioError(f"{context}not valid YAML: {error}{hint}") from None


def _merge(data, defaults: Scenario, context: str) -> Scenario:
    """`defaults` with one scenario's plain YAML `data` merged on top (pydrake's typed loader
    on checked data); errors as ScenarioError prefixed by `context`."""
    _check_shape(data, context)
    try:
        return yaml_safety.load_typed(data, defaults)
    except _YAML_ERRORS as error:
        raise ScenarioError(f"{context}{_explain(error, data)}") from None


def _override_data(scenario_text):
    """(plain YAML data of the override text or None, its message context)."""
    if scenario_text and scenario_text.strip() not in ("", "{}"):
        context = f"scenario_text {_shown(scenario_text)}: "
        return _load_plain(context, text=scenario_text), context
    return None, ""


def _loop_of(*layers) -> str:
    """The `loop` the last layer giving one names ("ideal" when none does)."""
    loop = "ideal"
    for data in layers:
        if isinstance(data, dict) and "loop" in data:
            loop = data["loop"]
    if not isinstance(loop, str) or loop not in LOOPS:
        raise ScenarioError(f"loop must be one of {list(LOOPS)}, got {loop!r}")
    return loop


def _compose(data, scenario_text, context: str) -> Scenario:
    """The scenario of one plain-data layer (None: the defaults) with the override text on top,
    and beneath both the keys of the loop they name; validated."""
    overrides, override_context = _override_data(scenario_text)
    loop = _loop_of(data, overrides)
    scenario = Scenario()
    if LOOPS[loop]:
        scenario = _merge(copy.deepcopy(LOOPS[loop]), scenario, f"loop {loop!r}: ")
    if data is not None:
        scenario = _merge(data, scenario, context)
    if overrides is not None:
        scenario = _merge(overrides, scenario, override_context)
    return validate(scenario)


class ScenarioFile:
    """A scenario file, read and parsed once: its scenario names, and each scenario built from
    the parsed data (so listing N scenarios costs one parse, not N).

    Args:
        filename: The file's path.
        text: Its contents, if already read: then `filename` only names it in messages.

    Raises:
        ScenarioError: the file does not exist (or is a directory), is longer than
            MAX_SCENARIO_BYTES, is not valid YAML, its aliases expand too far, a mapping gives
            a key twice, or it does not map names to scenarios.
    """

    def __init__(self, filename, text=None):
        path = pathlib.Path(filename)
        if text is not None:
            # The file's contents as read elsewhere (a sweep's worker gets them with its run,
            # so that every run reads the file the sweep was checked against).
            data = _load_plain(f"{path}: ", text=text)
        else:
            if path.is_dir():
                raise ScenarioError(f"scenario file {str(path)!r} is a directory; its YAML "
                                    f"files: {sorted(p.name for p in path.glob('*.yaml'))}")
            if not path.is_file():
                raise ScenarioError(f"scenario file {str(path)!r} does not exist")
            data = _load_plain(f"{path}: ", path=path)
        if not isinstance(data, dict):
            raise ScenarioError(f"{path}: a scenario file must map scenario names to scenarios")
        self.path = path
        self._data = data

    @property
    def names(self) -> list[str]:
        """The scenario names (top-level keys), in the file's order."""
        return list(self._data)

    def plain(self, scenario_name) -> dict:
        """Scenario `scenario_name` as the file gives it: plain YAML data (a tag kept as a
        `_tag` entry), a copy."""
        return copy.deepcopy(self._data[scenario_name])

    def load(self, scenario_name=None, scenario_text="{}") -> Scenario:
        """One scenario of the file with `scenario_text` applied on top; see `load_scenario`."""
        names = self.names
        if scenario_name is None:
            if len(names) != 1:
                raise ScenarioError(f"{self.path} holds scenarios {names}: choose one with "
                                    f"scenario_name (--scenario_name)")
            scenario_name = names[0]
        if scenario_name not in names:
            raise ScenarioError(
                f"scenario {scenario_name!r} is not in {self.path}; valid names: {names}")
        context = f"{self.path}, scenario {scenario_name!r}: "
        return _compose(self._data[scenario_name], scenario_text, context)


def scenario_names(filename) -> list[str]:
    """Returns the scenario names (top-level keys) of a scenario file.

    Raises:
        ScenarioError: as ScenarioFile.
    """
    return ScenarioFile(filename).names


def load_scenario(filename=None, scenario_name=None, scenario_text="{}") -> Scenario:
    """Reads one scenario from a YAML file and applies `scenario_text` on top of it.

    Args:
        filename: Path of a YAML file whose top-level keys are scenario names; None starts from
            the defaults.
        scenario_name: Which scenario of the file; required when the file holds more than one.
        scenario_text: YAML overrides, e.g. ``"{duration_s: 2, actuator: !Hydraulic {}}"``.

    Raises:
        ScenarioError: unknown file, name, key, type or value; a file or text beyond
            `yaml_safety`'s bounds or with a duplicate key (nothing half-read is returned).
    """
    if filename is None:
        return _compose(None, scenario_text, "")
    return ScenarioFile(filename).load(scenario_name, scenario_text)
