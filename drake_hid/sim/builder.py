"""The one place that turns a scenario into a Drake Diagram.

`build_diagram(scenario)` returns the Diagram with the simulated MultibodyPlant (the scenario's
`MultibodyPlantConfig`, a ground half-space), the controller running on its own copy of the robot
model, the reference and push sources, loggers, and Meshcat when one is given.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import (
    Box, CollisionFilterDeclaration, GeometrySet, HalfSpace, MeshcatVisualizer,
    MeshcatVisualizerParams, Role, SceneGraph)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant, CoulombFriction, MultibodyPlant)
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import (
    Demultiplexer, Gain, LogVectorOutput, MatrixGain, Multiplexer, Saturation, VectorLogSink)

from drake_hid.actuators.hydraulic import Hydraulic, HydraulicActuator, sarcos_actuator_config
from drake_hid.actuators.tuning import TunedActuatorGains
from drake_hid.compiled import load_cached_kernels
from drake_hid.control.capture import CapturePlanner
from drake_hid.control.controller import HierarchicalInverseDynamicsController, NominalPose
from drake_hid.control.faults import SampleFaults
from drake_hid.control.orthogonal import Orthogonal, OrthogonalDecompositionController
from drake_hid.control.references import ReferenceSource
from drake_hid.errors import ModelError, ScenarioError
from drake_hid.robot.description import RobotDescription, add_described_robot, contact_bodies
from drake_hid.robot.model import robot_description
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.robot.stance import place_on_slope, set_stance
from drake_hid.sensors import (
    ForceTorqueSensor, Imu, JointSensors, LoadCell, add_noise_seed, connect_imu)
from drake_hid.sensors.ekf_estimator import InvariantEkfEstimator
from drake_hid.sensors.estimator import StateEstimator
from drake_hid.sim.contact_forces import FootContactForces
from drake_hid.sim.delay import SampleDelay
from drake_hid.sim.model_error import check_model_error
from drake_hid.sim.pushes import PushSource
from drake_hid.sim.scenario import Scenario, validate
from drake_hid.viz.overlays import BalanceOverlay


@dataclass
class BuiltDiagram:
    """The Diagram of a scenario and handles on its parts.

    `diagram` is None when `build_diagram` added the systems to a caller's builder: the caller
    builds it. The handles (systems, ports, loggers) are valid in the built Diagram either way,
    read through the root Context (`plant.GetMyContextFromRoot(root_context)`).
    """

    diagram: Diagram | None
    builder: DiagramBuilder
    plant: MultibodyPlant
    scene_graph: SceneGraph
    controller: LeafSystem
    references: LeafSystem
    pushes: LeafSystem
    # [q; v] of the stance the plant's default Context starts in.
    initial_state: np.ndarray
    initial_com: np.ndarray
    state_logger: VectorLogSink
    diagnostics_logger: VectorLogSink
    actuation_logger: VectorLogSink
    foot_bodies: list
    robot_instance: ModelInstanceIndex
    # The robot's description (sole frames, base, sensors, stance).
    description: RobotDescription
    # Each foot's summed contact force in World (`FootContactForces`), logged at 1 kHz.
    contact_force_logger: VectorLogSink
    # The torques the plant applies (its net actuation): the controller's command with ideal
    # actuators, the pistons' torques with hydraulic ones. Logged at the controller's period; the
    # sample at t is the actuation of the plant's discrete step that ended at t.
    applied_torque_logger: VectorLogSink
    # The signals a user's systems connect to, by name (`PORT_NAMES`); a Diagram that
    # `build_diagram` builds exports each under that name.
    ports: dict[str, OutputPort] = field(default_factory=dict)
    meshcat_visualizer: MeshcatVisualizer | None = None
    # Optional parts: "actuator", "sensor_loggers", "estimator", "capture_planner",
    # "capture_planner_logger", "overlays", "record".
    extras: dict = field(default_factory=dict)


# The output ports a scenario's Diagram exports, and what each carries.
PORT_NAMES = {
    "true_state": "the simulated plant's state [q; v]",
    "estimated_state": "the state the controller reads (the estimator's, delayed, or the plant's)",
    "actuation": "the controller's commanded joint torques [N m]",
    "applied_actuation": "the torques the plant applies (the actuators' output) [N m]",
    "foot_contact_forces": "each foot's summed contact force in World [N], left then right",
    "contact_results": "the plant's ContactResults (abstract)",
    "diagnostics": "the controller's diagnostics vector (per-level slacks, status, timings)",
}


def ground_pose(slope_rad: float) -> RigidTransform:
    """Pose of the ground half-space: z up, tilted by `slope_rad` about World x."""
    return RigidTransform(RotationMatrix.MakeXRotation(slope_rad), np.zeros(3))


class _DeformableHalfSpaceNote(logging.Filter):
    """Drops Drake's warning that a rigid half space gets no deformable contact: these scenes
    have no deformable bodies, so it says nothing about them (and read as if ground contact
    were misconfigured)."""

    def filter(self, record):
        return "half spaces are not currently supported for deformable" not in record.getMessage()


_DEFORMABLE_NOTE_FILTER = _DeformableHalfSpaceNote()


def add_ground(plant, scenario: Scenario) -> None:
    logging.getLogger("drake").addFilter(_DEFORMABLE_NOTE_FILTER)  # once: a set of filters
    mu = scenario.ground.friction_coefficient
    X_WG = ground_pose(scenario.ground.slope_rad)
    plant.RegisterCollisionGeometry(plant.world_body(), X_WG, HalfSpace(), "ground",
                                    CoulombFriction(mu, mu))
    X_WV = X_WG @ RigidTransform([0.0, 0.0, -0.01])
    plant.RegisterVisualGeometry(plant.world_body(), X_WV, Box(4.0, 4.0, 0.02), "ground_visual",
                                 np.array([0.55, 0.6, 0.55, 1.0]))


def make_controller_plant(scenario: Scenario) -> MultibodyPlant:
    """The controller's own continuous MultibodyPlant of the robot (no geometry, no ground)."""
    plant = MultibodyPlant(0.0)
    add_described_robot(plant, robot_description(scenario.robot),
                        weld_torso=scenario.robot.weld_torso)
    plant.Finalize()
    return plant


def filter_self_collisions(plant, scene_graph, instance) -> None:
    """The robot's own bodies never collide with each other: only with the ground."""
    geometries = GeometrySet()
    for index in plant.GetBodyIndices(instance):
        geometries.Add(plant.GetCollisionGeometriesForBody(plant.get_body(index)))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries))


def add_overlays(builder, scenario, meshcat, plant, instance, controller, references, pushes):
    """Adds the `BalanceOverlay` (CoM, CoPs, support polygons, forces) fed by the controller's
    diagnostics; returns it, or None when every overlay is off or the controller has no
    diagnostics layout."""

    config = scenario.visualization
    layout = getattr(controller, "diagnostics_layout", None)
    if not config.any_enabled() or layout is None:
        return None
    overlay = builder.AddNamedSystem("overlays", BalanceOverlay(
        meshcat, config, layout, controller.reference_layout,
        [plant.GetFrameByName(name, instance) for name in controller.robot.foot_names],
        controller.rectangles, controller.check_mu, scenario.ground.slope_rad,
        surface_normals=[R[:, 2] for R in controller.inputs.nominal_sole_rotations],
        ground_frame=getattr(controller, "check_ground_frame", (False, False))))
    builder.Connect(controller.GetOutputPort("diagnostics"), overlay.GetInputPort("diagnostics"))
    builder.Connect(references.get_output_port(), overlay.GetInputPort("references"))
    builder.Connect(plant.get_body_poses_output_port(), overlay.GetInputPort("body_poses"))
    builder.Connect(pushes.get_output_port(), overlay.GetInputPort("spatial_forces"))
    return overlay


def joint_state_selector(plant, joint_names) -> np.ndarray:
    """The matrix that picks [q_j; v_j] of the named joints out of the plant state [q; v]."""
    nq, n = plant.num_positions(), len(joint_names)
    selector = np.zeros((2 * n, nq + plant.num_velocities()))
    for k, name in enumerate(joint_names):
        joint = plant.GetJointByName(name)
        selector[k, joint.position_start()] = 1.0
        selector[n + k, nq + joint.velocity_start()] = 1.0
    return selector


def add_actuation(builder, scenario, plant, controller, joint_names, robot_name="robot"):
    """Connects the controller's torques to the plant: directly (`ideal`) or through the
    hydraulic actuators' force loops (`hydraulic`). Returns (actuator or None, joint-state
    selector system or None)."""
    command = controller.GetOutputPort("actuation")
    fraction = scenario.faults.torque_limit_fraction
    if fraction < 1.0:
        # Injected actuator saturation below the model's limits.
        limits = fraction * np.array([plant.get_joint_actuator(index).effort_limit()
                                      for index in plant.GetJointActuatorIndices()])
        saturation = builder.AddNamedSystem("actuator_saturation", Saturation(-limits, limits))
        builder.Connect(command, saturation.get_input_port())
        command = saturation.get_output_port()
    plant_input = plant.get_actuation_input_port()
    scale = scenario.model_error.torque_scale
    if scale != 1.0:
        gain = builder.AddNamedSystem("torque_gain_error",
                                      Gain(scale, plant.num_actuated_dofs()))
        builder.Connect(gain.get_output_port(), plant_input)
        plant_input = gain.get_input_port()
    hydraulic = scenario.actuator
    if not isinstance(hydraulic, Hydraulic):
        builder.Connect(command, plant_input)
        return None, None

    try:
        config = sarcos_actuator_config(
            plant, joint_names, update_period=scenario.controller.period_s,
            loop=hydraulic)
    except ScenarioError as error:
        raise ScenarioError(
            f"actuator: !Hydraulic is a model of the Sarcos robot's pistons, and "
            f"{robot_name!r} has a joint that is not a Sarcos joint kind ({error}); use "
            f"actuator: !Ideal {{}}") from None
    if hydraulic.gains_file:
        config = TunedActuatorGains.from_file(hydraulic.gains_file).apply(config)
    actuator = builder.AddNamedSystem("hydraulic_actuators", HydraulicActuator(config))
    selector = builder.AddNamedSystem(
        "joint_state_selector", MatrixGain(joint_state_selector(plant, joint_names)))
    builder.Connect(plant.get_state_output_port(), selector.get_input_port())
    builder.Connect(selector.get_output_port(), actuator.GetInputPort("joint_state"))
    builder.Connect(command, actuator.GetInputPort("desired_torque"))
    builder.Connect(actuator.GetOutputPort("torque"), plant_input)
    return actuator, selector


def noise_config(config, random_seed: int, stream: int = 0):
    """A sensor config whose noise seed also depends on the scenario's `random_seed` and on a
    stream number (one per sensor sharing a config, e.g. the two feet's F/T sensors); returned
    unchanged for random_seed 0 and stream 0, so that seed 0 keeps each sensor's own seed."""
    if random_seed == 0 and stream == 0:
        return config
    seed = np.random.SeedSequence([int(config.seed), int(random_seed), int(stream)])
    return dataclasses.replace(config, seed=int(seed.generate_state(1)[0]))


def add_sensors(builder, scenario, plant, joint_names, actuator, selector, description):
    """Adds the robot's sensors (joints, load cells, foot F/T, the IMU on the description's
    `imu_body`) and their loggers; returns ({name: logger}, {"joints": JointSensors, "imu": Imu,
    "force_torque": [ForceTorqueSensor per foot, left first]})."""

    config = scenario.sensors
    loggers = {}
    systems = {}
    n = len(joint_names)
    if selector is None:
        selector = builder.AddNamedSystem(
            "joint_state_selector", MatrixGain(joint_state_selector(plant, joint_names)))
        builder.Connect(plant.get_state_output_port(), selector.get_input_port())
    seed = scenario.random_seed
    joints = builder.AddNamedSystem("joint_sensors",
                                    JointSensors(n, noise_config(config.joints, seed)))
    systems["joints"] = joints
    builder.Connect(selector.get_output_port(), joints.GetInputPort("joint_state"))
    loggers["joint_state"] = LogVectorOutput(joints.GetOutputPort("measured_state"), builder,
                                             config.joints.update_period)
    load_cells = builder.AddNamedSystem("load_cells",
                                        LoadCell(n, noise_config(config.load_cells, seed)))
    # The pistons' torque itself (`measured_torque` is the same values through one more
    # Python output a tick).
    torque_port = (actuator.GetOutputPort("torque") if actuator is not None
                   else plant.get_net_actuation_output_port())
    builder.Connect(torque_port, load_cells.GetInputPort("torque"))
    loggers["load_cells"] = LogVectorOutput(load_cells.get_output_port(), builder,
                                            config.load_cells.update_period)
    systems["force_torque"] = []
    if not description.has_force_torque_sensors():
        raise ModelError(f"sensors.enabled needs an F/T sensor at each foot, and "
                         f"{description.where()} names none (feet[].force_torque_joint)")
    for k, foot in enumerate(description.feet):
        joint_name, frame_name = foot.force_torque_joint, foot.force_torque_frame
        # One noise stream per foot: the feet share a config, not their noise.
        sensor = builder.AddNamedSystem(
            f"{frame_name}_sensor",
            ForceTorqueSensor(plant, joint_name,
                              config=noise_config(config.force_torque, seed, stream=k)))
        builder.Connect(plant.get_reaction_forces_output_port(),
                        sensor.GetInputPort("reaction_forces"))
        loggers[frame_name] = LogVectorOutput(sensor.GetOutputPort("wrench"), builder,
                                              config.force_torque.update_period)
        systems["force_torque"].append(sensor)
    imu = builder.AddNamedSystem("imu", Imu(plant, description.imu,
                                            config=noise_config(config.imu, seed)))
    systems["imu"] = imu
    connect_imu(builder, plant, imu)
    for port in ("orientation", "angular_velocity", "linear_acceleration"):
        loggers[f"imu_{port}"] = LogVectorOutput(imu.GetOutputPort(port), builder,
                                                 config.imu.update_period)
    add_noise_seed(builder, [joints, load_cells, *systems["force_torque"], imu])
    return loggers, systems


def add_plant(builder, scenario: Scenario):
    """Adds the simulated MultibodyPlant (the robot and the ground) and its SceneGraph; sets the
    plant's default positions to the stance (on the slope where there is one). Returns (plant,
    scene_graph, the robot's model instance, its description, the stance [q; v])."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    description = robot_description(scenario.robot)
    instance = add_described_robot(plant, description, weld_torso=scenario.robot.weld_torso)
    add_ground(plant, scenario)
    plant.Finalize()
    filter_self_collisions(plant, scene_graph, instance)
    check_model_error(scenario.model_error, plant, instance)

    # The initial state: the nominal stance, lifted so the contact spheres just touch the ground.
    plant_context = plant.CreateDefaultContext()
    set_stance(plant, plant_context, instance, description)
    if scenario.ground.slope_rad != 0.0:
        place_on_slope(plant, plant_context, instance, scenario.ground.slope_rad,
                       description.sole_frames)
    initial_state = plant.GetPositionsAndVelocities(plant_context).copy()
    plant.SetDefaultPositions(plant.GetPositions(plant_context))
    return plant, scene_graph, instance, description, initial_state


def add_controller(builder, scenario: Scenario, plant, description, initial_state):
    """Adds the scenario's controller on its own plant of the robot. Returns (controller, its
    period [s], its RobotQuantities (`robot.plant` the controller's plant), the stance's CoM)."""
    controller_plant = make_controller_plant(scenario)
    if controller_plant.num_positions() != plant.num_positions():
        raise AssertionError("controller and simulated plants disagree on the state layout")
    soles = description.sole_frames
    robot = RobotQuantities(controller_plant, soles, description.base_link,
                            description.hand_frames)
    nominal = NominalPose.from_robot(robot, initial_state)
    initial_com = robot.p_WCcm.copy()
    config = scenario.controller
    if isinstance(config, Orthogonal):
        controller = builder.AddNamedSystem(
            "orthogonal_controller",
            OrthogonalDecompositionController(
                controller_plant, config, nominal, soles,
                (True, False), base_body=description.base_link))
        return controller, config.period_s, robot, initial_com
    controller = builder.AddNamedSystem(
        "hierarchical_controller",
        HierarchicalInverseDynamicsController(
            controller_plant, config, nominal, soles,
            (True, False), faults=scenario.faults, base_body=description.base_link,
            hand_frames=description.hand_frames))
    return controller, config.period_s, robot, initial_com


def add_sources(builder, scenario: Scenario, plant, instance, controller, controller_plant,
                initial_state, initial_com):
    """Adds the references (through the capture planner when enabled) into the controller and
    the pushes onto the plant. Returns (references, pushes, planner or None)."""
    references = builder.AddNamedSystem(
        "references", ReferenceSource(scenario.references, initial_com))
    pushes = builder.AddNamedSystem("pushes", PushSource(plant, scenario.pushes, instance))
    planner = None
    if scenario.capture_planner.enabled:
        # the controller's plant (the planner keeps its own Context of it)
        planner = builder.AddNamedSystem("capture_planner", CapturePlanner(
            controller_plant, scenario.capture_planner,
            scenario.controller, controller.reference_layout, initial_state))
        builder.Connect(references.get_output_port(), planner.GetInputPort("references"))
        builder.Connect(planner.GetOutputPort("references"),
                        controller.GetInputPort("references"))
    else:
        builder.Connect(references.get_output_port(), controller.GetInputPort("references"))
    builder.Connect(pushes.get_output_port(), plant.get_applied_spatial_force_input_port())
    return references, pushes, planner


def add_estimator(builder, scenario: Scenario, sensors, references, controller, description,
                  initial_state, period):
    """Adds the state estimator on the sensors' signals (the joint samples through the state
    faults when there are any). Returns the estimator."""
    Estimator = InvariantEkfEstimator if scenario.estimator.kind == "ekf" else StateEstimator
    estimator_plant = make_controller_plant(scenario)
    soles = description.sole_frames
    estimator = builder.AddNamedSystem("state_estimator", Estimator(
        estimator_plant, RobotQuantities(estimator_plant, soles, description.base_link),
        scenario.estimator, initial_state, controller.reference_layout))
    joint_state = sensors["joints"].GetOutputPort("measured_state")
    if scenario.faults.any_state_faults():
        # On the robot's loop the samples that drop or stick are the joint sensors'.
        sample_faults = builder.AddNamedSystem("state_faults", SampleFaults(
            joint_state.size(), scenario.faults, period))
        builder.Connect(joint_state, sample_faults.get_input_port())
        joint_state = sample_faults.get_output_port()
    builder.Connect(joint_state, estimator.GetInputPort("joint_state"))
    imu = sensors["imu"]
    builder.Connect(imu.GetOutputPort("orientation"), estimator.GetInputPort("imu_orientation"))
    builder.Connect(imu.GetOutputPort("angular_velocity"),
                    estimator.GetInputPort("imu_angular_velocity"))
    if estimator.HasInputPort("imu_linear_acceleration"):
        builder.Connect(imu.GetOutputPort("linear_acceleration"),
                        estimator.GetInputPort("imu_linear_acceleration"))
    builder.Connect(references.get_output_port(), estimator.GetInputPort("references"))
    wrenches = builder.AddNamedSystem("foot_wrenches", Multiplexer([6] * len(soles)))
    for i, sensor in enumerate(sensors["force_torque"]):
        builder.Connect(sensor.GetOutputPort("wrench"), wrenches.get_input_port(i))
    builder.Connect(wrenches.get_output_port(), estimator.GetInputPort("foot_wrenches"))
    return estimator


def add_true_state_parts(builder, plant, estimate: OutputPort, parts) -> OutputPort:
    """The estimate with the `parts` (`estimator.true_state_parts`) taken from the plant's
    state: both split into [base pose (7); joint positions; base velocity (6); joint
    velocities] by Drake's `Demultiplexer` and joined again by a `Multiplexer` (copies, no
    arithmetic). Returns the joined state's output port."""
    nq, nv = plant.num_positions(), plant.num_velocities()
    bases = [plant.get_body(index) for index in plant.GetFloatingBaseBodies()]
    if (len(bases) != 1 or bases[0].floating_positions_start() != 0
            or bases[0].floating_velocities_start_in_v() != 0 or nq - 7 != nv - 6):
        raise ScenarioError(
            f"estimator.true_state_parts {list(parts)} needs the plant's state to start with one "
            f"floating base's pose and velocity (q = [quaternion; position; joints], v = "
            f"[angular; linear; joints]); this plant has {len(bases)} floating bases, "
            f"{nq} positions and {nv} velocities")
    joints = nq - 7
    names = ("base_pose", "joint_positions", "base_velocity", "joint_velocities")
    sizes = [7, joints, 6, joints]
    kept = [(name, size) for name, size in zip(names, sizes) if size > 0]
    sizes = [size for _, size in kept]
    split_estimate = builder.AddNamedSystem("estimate_parts", Demultiplexer(sizes))
    split_true = builder.AddNamedSystem("true_state_parts", Demultiplexer(sizes))
    joined = builder.AddNamedSystem("controller_state_parts", Multiplexer(sizes))
    builder.Connect(estimate, split_estimate.get_input_port())
    builder.Connect(plant.get_state_output_port(), split_true.get_input_port())
    for k, (name, _) in enumerate(kept):
        source = split_true if name in parts else split_estimate
        builder.Connect(source.get_output_port(k), joined.get_input_port(k))
    return joined.get_output_port()


def connect_controller_state(builder, scenario: Scenario, plant, controller, estimator,
                             planner, initial_state, period):
    """Connects the state the controller reads: the estimator's (or the plant's), through the
    state faults without an estimator, through the loop's delay; the capture planner reads the
    same delayed state, or the undelayed one. Returns that state's output port."""
    if estimator is not None:
        controller_state = estimator.GetOutputPort("estimated_state")
        if scenario.estimator.true_state_parts:
            controller_state = add_true_state_parts(builder, plant, controller_state,
                                                    scenario.estimator.true_state_parts)
    else:
        controller_state = plant.get_state_output_port()
    undelayed = controller_state
    if scenario.faults.any_state_faults() and estimator is None:
        # Without sensors and an estimator the controller reads the plant's state: its samples.
        sample_faults = builder.AddNamedSystem("state_faults", SampleFaults(
            controller_state.size(), scenario.faults, period))
        builder.Connect(controller_state, sample_faults.get_input_port())
        controller_state = sample_faults.get_output_port()
    if scenario.delay_ticks > 0:
        delay = builder.AddNamedSystem("loop_delay", SampleDelay(
            initial_state, scenario.delay_ticks, period))
        builder.Connect(controller_state, delay.get_input_port())
        controller_state = delay.get_output_port()
    builder.Connect(controller_state, controller.GetInputPort("estimated_state"))
    if planner is not None:
        # The delayed state, or without a delay the estimator's (its true parts included) or
        # the plant's, without the state faults.
        state = controller_state if scenario.delay_ticks > 0 else undelayed
        builder.Connect(state, planner.GetInputPort("state"))
    return controller_state


def add_loggers(builder, plant, controller, period, foot_bodies):
    """Adds the loggers a run's summary reads and the feet's contact forces they log. Returns
    ({field of BuiltDiagram: logger}, the FootContactForces system)."""
    loggers = {}
    for name, port, rate in (
            ("state_logger", plant.get_state_output_port(), 0.01),
            ("diagnostics_logger", controller.GetOutputPort("diagnostics"), period),
            ("actuation_logger", controller.GetOutputPort("actuation"), period),
            ("applied_torque_logger", plant.get_net_actuation_output_port(), period)):
        loggers[name] = LogVectorOutput(port, builder, rate)
        loggers[name].set_name(name)
    foot_forces = builder.AddNamedSystem("foot_contact_forces",
                                         FootContactForces(plant, foot_bodies))
    builder.Connect(plant.get_contact_results_output_port(),
                    foot_forces.GetInputPort("contact_results"))
    loggers["contact_force_logger"] = LogVectorOutput(foot_forces.get_output_port(), builder, 1e-3)
    loggers["contact_force_logger"].set_name("contact_force_logger")
    return loggers, foot_forces


def build_diagram(scenario: Scenario, meshcat=None, record=False, *,
                  builder: DiagramBuilder | None = None) -> BuiltDiagram:
    """Builds the Diagram of a (validated) scenario, or adds its systems to `builder`.

    The plant's default Context is the scenario's stance (on the slope where it has one), so
    `Simulator(built.diagram)` simulates the robot standing from the default Context. Model
    error (`model_error`) is the exception: Drake keeps the bodies' masses as Context
    parameters, so `drake_hid.sim.model_error.apply_model_error` sets them on a Context
    (`run_scenario` does).

    Args:
        scenario: The scenario; validated again here.
        meshcat: A `pydrake.geometry.Meshcat` to draw into, or None for a headless diagram.
            With a Meshcat, the overlays of `scenario.visualization` are drawn too.
        record: With a Meshcat, `run_scenario` records the run into a Meshcat animation
            (for `meshcat.StaticHtml()`).
        builder: A `DiagramBuilder` to add the scenario's systems to; the caller adds its own
            systems (connected to `built.ports`) and builds it, and `built.diagram` is None.
            Without one, a builder is made, the `PORT_NAMES` ports are exported and the
            Diagram is built.
    """
    validate(scenario)
    owns_builder = builder is None
    if owns_builder:
        builder = DiagramBuilder()
    plant, scene_graph, instance, description, initial_state = add_plant(builder, scenario)
    controller, period, robot, initial_com = add_controller(
        builder, scenario, plant, description, initial_state)
    references, pushes, planner = add_sources(
        builder, scenario, plant, instance, controller, robot.plant, initial_state, initial_com)
    actuator, selector = add_actuation(builder, scenario, plant, controller,
                                       robot.actuator_names, description.name)
    sensor_loggers, sensors = {}, {}
    if scenario.sensors.enabled:
        sensor_loggers, sensors = add_sensors(builder, scenario, plant, robot.actuator_names,
                                              actuator, selector, description)
    estimator = None
    if scenario.estimator.enabled:
        estimator = add_estimator(builder, scenario, sensors, references, controller,
                                  description, initial_state, period)
    controller_state = connect_controller_state(
        builder, scenario, plant, controller, estimator, planner, initial_state, period)
    foot_bodies = contact_bodies(plant, instance, description)
    loggers, foot_forces = add_loggers(builder, plant, controller, period, foot_bodies)

    visualizer = None
    extras = {"actuator": actuator, "sensor_loggers": sensor_loggers, "estimator": estimator}
    if planner is not None:
        extras["capture_planner"] = planner
        extras["capture_planner_logger"] = LogVectorOutput(
            planner.GetOutputPort("diagnostics"), builder, scenario.capture_planner.period_s)
    if meshcat is not None:
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        extras["overlays"] = add_overlays(builder, scenario, meshcat, plant, instance,
                                          controller, references, pushes)
        if record:
            extras["record"] = True

    ports = {
        "true_state": plant.get_state_output_port(),
        "estimated_state": controller_state,
        "actuation": controller.GetOutputPort("actuation"),
        "applied_actuation": plant.get_net_actuation_output_port(),
        "foot_contact_forces": foot_forces.get_output_port(),
        "contact_results": plant.get_contact_results_output_port(),
        "diagnostics": controller.GetOutputPort("diagnostics"),
    }
    diagram = None
    if owns_builder:
        for name, port in ports.items():
            builder.ExportOutput(port, name)
        diagram = builder.Build()
        diagram.set_name(f"drake_hid: {scenario.description or 'scenario'}")
    # The systems' compiled kernels, from numba's disk cache now rather than in the first
    # control tick (which would spend about 0.1 s on them; once per process).
    load_cached_kernels()
    return BuiltDiagram(
        diagram=diagram, builder=builder, plant=plant, scene_graph=scene_graph,
        controller=controller, references=references, pushes=pushes,
        initial_state=initial_state, initial_com=initial_com, foot_bodies=foot_bodies,
        robot_instance=instance, description=description, ports=ports,
        meshcat_visualizer=visualizer, extras=extras, **loggers)
