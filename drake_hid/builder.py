"""The one place that turns a scenario into a Drake Diagram.

`build_diagram(scenario)` returns the Diagram with the simulated MultibodyPlant (discrete, SAP,
point contact on a ground half-space), the controller running on its own copy of the robot
model, the reference and push sources, loggers, and Meshcat when one is given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import (
    Box, CollisionFilterDeclaration, GeometrySet, HalfSpace, MeshcatVisualizer,
    MeshcatVisualizerParams, Role)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant, CoulombFriction, MultibodyPlant, MultibodyPlantConfig)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_hid.controller import HierarchicalInverseDynamicsController, NominalPose
from drake_hid.model import SOLE_FRAMES, SOLE_PLATE_LINKS, add_robot, set_standing_pose
from drake_hid.pushes import PushSource
from drake_hid.references import ReferenceSource
from drake_hid.robot import RobotQuantities
from drake_hid.scenario import Scenario, validate


@dataclass
class BuiltDiagram:
    """The Diagram and handles on the parts a run needs to read."""

    diagram: object
    plant: object
    scene_graph: object
    controller: object
    references: object
    pushes: object
    initial_state: np.ndarray
    initial_com: np.ndarray
    state_logger: object
    diagnostics_logger: object
    actuation_logger: object
    foot_bodies: list
    robot_instance: object
    meshcat_visualizer: object = None
    extras: dict = field(default_factory=dict)


def ground_pose(slope_rad: float) -> RigidTransform:
    """Pose of the ground half-space: z up, tilted by `slope_rad` about World x."""
    return RigidTransform(RotationMatrix.MakeXRotation(slope_rad), np.zeros(3))


def add_ground(plant, scenario: Scenario) -> None:
    mu = scenario.plant.friction_coefficient
    X_WG = ground_pose(scenario.plant.ground_slope_rad)
    plant.RegisterCollisionGeometry(plant.world_body(), X_WG, HalfSpace(), "ground",
                                    CoulombFriction(mu, mu))
    X_WV = X_WG @ RigidTransform([0.0, 0.0, -0.01])
    plant.RegisterVisualGeometry(plant.world_body(), X_WV, Box(4.0, 4.0, 0.02), "ground_visual",
                                 np.array([0.55, 0.6, 0.55, 1.0]))


def make_controller_plant(scenario: Scenario) -> MultibodyPlant:
    """The controller's own continuous MultibodyPlant of the robot (no geometry, no ground)."""
    plant = MultibodyPlant(0.0)
    add_robot(plant, scenario.robot.variant, weld_torso=scenario.robot.weld_torso)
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
    from drake_hid.visualization import BalanceOverlay

    config = scenario.visualization
    layout = getattr(controller, "diagnostics_layout", None)
    if not config.any_enabled() or layout is None:
        return None
    overlay = builder.AddNamedSystem("overlays", BalanceOverlay(
        meshcat, config, layout, controller.reference_layout,
        [plant.GetFrameByName(name, instance) for name in SOLE_FRAMES],
        controller.rectangles, controller.check_mu, scenario.plant.ground_slope_rad))
    builder.Connect(controller.GetOutputPort("diagnostics"), overlay.GetInputPort("diagnostics"))
    builder.Connect(references.get_output_port(), overlay.GetInputPort("references"))
    builder.Connect(plant.get_body_poses_output_port(), overlay.GetInputPort("body_poses"))
    builder.Connect(pushes.get_output_port(), overlay.GetInputPort("spatial_forces"))
    return overlay


def build_diagram(scenario: Scenario, meshcat=None, record=False) -> BuiltDiagram:
    """Builds the Diagram of a (validated) scenario.

    Args:
        scenario: The scenario; validated again here.
        meshcat: A `pydrake.geometry.Meshcat` to draw into, or None for a headless diagram.
            With a Meshcat, the overlays of `scenario.visualization` are drawn too.
        record: With a Meshcat, `run_scenario` records the run into a Meshcat animation
            (for `meshcat.StaticHtml()`).
    """
    validate(scenario)
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=scenario.plant.time_step,
        discrete_contact_approximation=scenario.plant.discrete_contact_approximation,
        contact_model=scenario.plant.contact_model,
        penetration_allowance=scenario.plant.penetration_allowance)
    plant, scene_graph = AddMultibodyPlant(config, builder)
    instance = add_robot(plant, scenario.robot.variant, weld_torso=scenario.robot.weld_torso)
    add_ground(plant, scenario)
    plant.Finalize()
    filter_self_collisions(plant, scene_graph, instance)

    # The initial state: the nominal stance, lifted so the contact spheres just touch the ground.
    plant_context = plant.CreateDefaultContext()
    set_standing_pose(plant, plant_context, instance)
    initial_state = plant.GetPositionsAndVelocities(plant_context).copy()

    controller_plant = make_controller_plant(scenario)
    if controller_plant.num_positions() != plant.num_positions():
        raise AssertionError("controller and simulated plants disagree on the state layout")
    robot = RobotQuantities(controller_plant, SOLE_FRAMES)
    nominal = NominalPose.from_robot(robot, initial_state)
    initial_com = robot.p_WCcm.copy()

    controller = builder.AddNamedSystem(
        "hierarchical_controller",
        HierarchicalInverseDynamicsController(
            controller_plant, scenario.hierarchical_controller, nominal, SOLE_FRAMES,
            (True, False)))
    references = builder.AddNamedSystem(
        "references", ReferenceSource(scenario.references, initial_com))
    pushes = builder.AddNamedSystem("pushes", PushSource(plant, scenario.pushes))

    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(references.get_output_port(), controller.GetInputPort("references"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    builder.Connect(pushes.get_output_port(), plant.get_applied_spatial_force_input_port())

    period = scenario.hierarchical_controller.period_s
    state_logger = LogVectorOutput(plant.get_state_output_port(), builder, 0.01)
    state_logger.set_name("state_logger")
    diagnostics_logger = LogVectorOutput(controller.GetOutputPort("diagnostics"), builder, period)
    diagnostics_logger.set_name("diagnostics_logger")
    actuation_logger = LogVectorOutput(controller.GetOutputPort("actuation"), builder, period)
    actuation_logger.set_name("actuation_logger")

    visualizer = None
    extras = {}
    if meshcat is not None:
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        extras["overlays"] = add_overlays(builder, scenario, meshcat, plant, instance,
                                          controller, references, pushes)
        if record:
            extras["record"] = True

    diagram = builder.Build()
    diagram.set_name(f"drake_hid: {scenario.description or 'scenario'}")
    foot_bodies = [plant.GetBodyByName(name, instance) for name in SOLE_PLATE_LINKS]
    return BuiltDiagram(
        diagram=diagram, plant=plant, scene_graph=scene_graph, controller=controller,
        references=references, pushes=pushes, initial_state=initial_state,
        initial_com=initial_com, state_logger=state_logger,
        diagnostics_logger=diagnostics_logger, actuation_logger=actuation_logger,
        foot_bodies=foot_bodies, robot_instance=instance, meshcat_visualizer=visualizer,
        extras=extras)
