"""Meshcat overlays: geometry helpers (math) and the BalanceOverlay system with fixed inputs.

The overlay is fed with FixValue inputs (a hand-made diagnostics vector, stance flags, the
simulated plant's body poses at the standing pose and one push) and published once into a real
Meshcat; what it drew is compared with an independent computation (the plant's own body pose
for the pushed point, the diagnostics' numbers, the configured scales).
"""

import math
import pathlib

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce

from drake_hid.errors import ScenarioError
from drake_hid.robot.model import SOLE_FRAMES
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario
from drake_hid.viz.meshcat_host import start_meshcat
from drake_hid.viz.overlays import (
    OVERLAY_ROOT, BalanceOverlay, VisualizationConfig, convex_hull_2d, friction_pyramid_mesh,
    ground_projection, validate_visualization)

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "scenarios.yaml"
TOL = 1e-12


@pytest.fixture(scope="module")
def meshcat():
    """One Meshcat for the module, on localhost (an ephemeral port)."""
    return start_meshcat(port=0)


@pytest.fixture(scope="module")
def built():
    """The headless momentum_balance diagram: its plant, controller layouts and rectangles."""
    return build_diagram(load_scenario(SCENARIOS, "momentum_balance"))


def clear(meshcat):
    """Removes the robot (under /drake) and the overlays from the scene."""
    meshcat.Delete()
    meshcat.Delete(OVERLAY_ROOT)


def make_overlay(meshcat, built, config=None):
    controller, plant = built.controller, built.plant
    return BalanceOverlay(
        meshcat, config or VisualizationConfig(), controller.diagnostics_layout,
        controller.reference_layout,
        [plant.GetFrameByName(name, built.robot_instance) for name in SOLE_FRAMES],
        controller.rectangles, controller.check_mu)


def fixed_context(overlay, built, stance=(1.0, 1.0), push_force=(30.0, -10.0, 0.0)):
    """Context with the standing pose's body poses, a diagnostics vector and one push."""
    plant = built.plant
    plant_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_context, built.initial_state)
    poses = plant.get_body_poses_output_port().Eval(plant_context)
    lay = built.controller.diagnostics_layout
    d = np.zeros(lay.size)
    d[lay.com] = [0.01, 0.002, 0.66]
    d[lay.com_reference] = [0.02, 0.0, 0.65]
    d[lay.wrenches] = [0, 0, 0, 5.0, -3.0, 220.0, 0, 0, 0, -4.0, 2.0, 215.0]
    d[lay.cops] = [0.01, 0.09, 0.0, 0.02, -0.09, 0.0]
    refs = np.zeros(built.controller.reference_layout.size)
    refs[built.controller.reference_layout.contact] = stance
    pelvis = plant.GetBodyByName("pelvis", built.robot_instance)
    push = ExternallyAppliedSpatialForce()
    push.body_index = pelvis.index()
    push.p_BoBq_B = np.array([-0.1, 0.0, 0.05])
    push.F_Bq_W = SpatialForce(np.zeros(3), np.array(push_force))
    context = overlay.CreateDefaultContext()
    overlay.GetInputPort("diagnostics").FixValue(context, d)
    overlay.GetInputPort("references").FixValue(context, refs)
    overlay.GetInputPort("body_poses").FixValue(context, poses)
    overlay.GetInputPort("spatial_forces").FixValue(context, [push])
    expected_point = pelvis.EvalPoseInWorld(plant_context).multiply(push.p_BoBq_B)
    return context, d, expected_point


def test_convex_hull_of_two_feet_drops_interior_points():
    """Property: the hull of two rectangles' corners plus interior points is the 4 outer
    corners, counter-clockwise (positive signed area = the bounding box's), exactly."""
    points = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.2, 0.8], [1, 0.5]])
    hull = convex_hull_2d(points)
    assert {tuple(p) for p in hull} == {(0, 0), (1, 0), (1, 1), (0, 1)}
    x, y = hull[:, 0], hull[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert abs(area - 1.0) <= TOL


def test_friction_pyramid_faces_have_the_friction_slope():
    """Property: every base corner of the pyramid satisfies |x| = |y| = mu z (1e-12), apex at
    the origin, and the faces index the apex."""
    mu, height = 0.8, 0.12
    vertices, faces = friction_pyramid_mesh(mu, height)
    assert np.allclose(vertices[:, 0], 0.0, atol=TOL)
    for k in range(1, 5):
        x, y, z = vertices[:, k]
        assert abs(abs(x) - mu * z) <= TOL and abs(abs(y) - mu * z) <= TOL and z == height
    assert faces.shape == (3, 4) and np.all(faces[0] == 0)


def test_ground_projection_lies_on_the_tilted_plane_below_the_point():
    """Property: the projection of a point along World z onto a ground tilted by 0.25 rad about
    World x lies on the plane (n . p = 0 within 1e-12) and shares the point's x and y."""
    slope = 0.25
    p = np.array([0.1, 0.3, 0.8])
    q = ground_projection(p, slope)
    n = np.array([0.0, -math.sin(slope), math.cos(slope)])
    assert abs(n @ q) <= TOL and np.allclose(q[:2], p[:2], atol=TOL)


@pytest.mark.parametrize("text, key", [
    ("{publish_period_s: 0.0}", "visualization.publish_period_s"),
    ("{force_scale_m_per_n: -1.0}", "visualization.force_scale_m_per_n"),
    ("{push_scale_m_per_n: .nan}", "visualization.push_scale_m_per_n"),
])
def test_invalid_visualization_values_name_the_key(text, key):
    """Property: a bad visualization value raises ScenarioError naming the key and the value."""
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        load_scenario(SCENARIOS, "momentum_balance", f"{{visualization: {text}}}")
    with pytest.raises(ScenarioError, match="must be true or false"):
        validate_visualization(VisualizationConfig(com=1))


def test_overlay_draws_the_diagnostics_and_the_push(meshcat, built):
    """Property: after one publish with fixed inputs, the CoM, desired CoM and CoPs sit at the
    diagnostics' positions, the CoM projection at (x, y, 0), each contact arrow starts at its
    CoP with length force_scale * |f| along f, and the push arrow ends at the pushed point
    (the plant's own pelvis pose times p_BoBq_B) with length push_scale * |F|; all to 1e-12."""
    clear(meshcat)
    config = VisualizationConfig()
    overlay = make_overlay(meshcat, built, config)
    context, d, expected_point = fixed_context(overlay, built)
    overlay.ForcedPublish(context)
    lay = built.controller.diagnostics_layout
    drawn = overlay.drawn
    assert np.allclose(drawn[f"{OVERLAY_ROOT}/com"], d[lay.com], atol=TOL)
    assert np.allclose(drawn[f"{OVERLAY_ROOT}/com_reference"], d[lay.com_reference], atol=TOL)
    assert np.allclose(drawn[f"{OVERLAY_ROOT}/com_projection"],
                       [d[lay.com][0], d[lay.com][1], 0.0], atol=TOL)
    cops, wrenches = d[lay.cops], d[lay.wrenches]
    for i, name in enumerate(("left", "right")):
        assert np.allclose(drawn[f"{OVERLAY_ROOT}/cop/{name}"], cops[3 * i:3 * i + 3], atol=TOL)
        start, vector = overlay.force_arrows[i].last
        assert np.allclose(start, cops[3 * i:3 * i + 3], atol=TOL)
        assert np.allclose(vector, config.force_scale_m_per_n * wrenches[6 * i + 3:6 * i + 6],
                           atol=TOL)
        assert overlay.is_visible(f"{OVERLAY_ROOT}/friction/{name}")
    start, vector = overlay.push_arrow.last
    assert np.allclose(start + vector, expected_point, atol=TOL)
    assert np.allclose(vector, config.push_scale_m_per_n * np.array([30.0, -10.0, 0.0]),
                       atol=TOL)
    for path in ("com", "com_reference", "com_projection/disc", "cop/left", "support/left",
                 "support/hull", "friction/right", "contact_force/left/shaft/scaled", "push"):
        assert meshcat.HasPath(f"{OVERLAY_ROOT}/{path}"), path


def test_swing_foot_and_no_push_hide_their_overlays(meshcat, built):
    """Property: with the right foot out of contact and no push force, the right foot's CoP,
    support rectangle, friction pyramid and contact arrow and the push arrow are hidden, the
    left foot's stay shown, and the hull has the left rectangle's 4 corners."""
    clear(meshcat)
    overlay = make_overlay(meshcat, built)
    context, _, _ = fixed_context(overlay, built, stance=(1.0, 0.0), push_force=(0.0, 0.0, 0.0))
    overlay.ForcedPublish(context)
    for kind in ("cop", "support", "friction", "contact_force"):
        assert overlay.is_visible(f"{OVERLAY_ROOT}/{kind}/left"), kind
        assert not overlay.is_visible(f"{OVERLAY_ROOT}/{kind}/right"), kind
    assert not overlay.is_visible(f"{OVERLAY_ROOT}/push")
    assert overlay._hull.shape == (4, 2)


def test_before_the_first_tick_nothing_is_shown(meshcat, built):
    """Property: all-zero diagnostics (no controller tick yet) hide the overlay root."""
    clear(meshcat)
    overlay = make_overlay(meshcat, built)
    context, _, _ = fixed_context(overlay, built)
    overlay.GetInputPort("diagnostics").FixValue(
        context, np.zeros(built.controller.diagnostics_layout.size))
    overlay.ForcedPublish(context)
    assert not overlay.is_visible(f"{OVERLAY_ROOT}/com")


def test_scenario_switches_overlays_off(meshcat):
    """Property: `visualization: {...: false}` in the scenario text removes exactly those
    overlays from the built diagram's Meshcat scene; all off adds no overlay system."""
    clear(meshcat)
    scenario = load_scenario(SCENARIOS, "momentum_balance",
                             "{visualization: {friction_pyramids: false, push_forces: false}}")
    built_with = build_diagram(scenario, meshcat=meshcat)
    assert built_with.extras["overlays"] is not None
    assert meshcat.HasPath(f"{OVERLAY_ROOT}/com")
    assert meshcat.HasPath(f"{OVERLAY_ROOT}/contact_force/left")
    assert not meshcat.HasPath(f"{OVERLAY_ROOT}/friction/left")
    assert not meshcat.HasPath(f"{OVERLAY_ROOT}/push")
    off = ", ".join(f"{name}: false" for name in VisualizationConfig.OVERLAYS)
    clear(meshcat)
    built_off = build_diagram(
        load_scenario(SCENARIOS, "momentum_balance", f"{{visualization: {{{off}}}}}"),
        meshcat=meshcat)
    assert built_off.extras["overlays"] is None
    assert not meshcat.HasPath(OVERLAY_ROOT)


@pytest.mark.parametrize("live_view", [True, False])
def test_a_recorded_run_draws_live_only_when_asked(meshcat, live_view):
    """A run recorded for replay draws the robot into Meshcat as it goes only with `live_view`
    (what `drake-hid run --meshcat` asks for): the pelvis then has a transform in the scene
    tree; without it (`--html` alone) only the recording does."""
    from drake_hid.sim.simulation import run_scenario

    clear(meshcat)
    scenario = load_scenario(pathlib.Path(__file__).resolve().parents[1] / "diagrams" /
                             "scenarios.yaml", "momentum_balance", "{duration_s: 0.05}")
    built = build_diagram(scenario, meshcat=meshcat, record=True)
    run_scenario(scenario, meshcat=meshcat, built=built, live_view=live_view)
    path = "/drake/visualizer/sarcos/pelvis"
    drawn = meshcat.HasPath(path) and len(meshcat._GetPackedTransform(path)) > 0
    assert drawn == live_view


def test_rectangles_and_pyramids_are_drawn_in_the_frame_of_the_controllers_rows(meshcat):
    """push_recovery writes its CoP and friction rows in the ground's frame (`frame: ground`):
    with the left ankle pitched 0.08 rad (the sole tilted 4.6 deg from the ground), the drawn
    CoP rectangle and friction pyramid take the controller's surface rotation (1e-12), not the
    tilted sole's (they used to), and the rectangle sits at the sole's origin."""
    clear(meshcat)
    scenario = load_scenario(SCENARIOS, "push_recovery", "{duration_s: 0.1}")
    built = build_diagram(scenario, meshcat=meshcat)
    plant, controller, overlay = built.plant, built.controller, built.extras["overlays"]
    assert controller.check_ground_frame == [True, True]
    x = built.initial_state.copy()
    x[plant.GetJointByName("L_AFE", built.robot_instance).position_start()] += 0.08
    refs = built.references.evaluate(0.0)
    _, diagnostics = controller.compute(x, refs)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    overlay_context = overlay.CreateDefaultContext()
    overlay.diagnostics_port.FixValue(overlay_context, diagnostics.copy())
    overlay.references_port.FixValue(overlay_context, refs)
    overlay.body_poses_port.FixValue(overlay_context,
                                     plant.get_body_poses_output_port().Eval(context))
    overlay.spatial_forces_port.FixValue(overlay_context, [])
    overlay.ForcedPublish(overlay_context)
    R_surface = controller.inputs.surface_rotation(0)
    X_WS = plant.GetFrameByName(SOLE_FRAMES[0], built.robot_instance).CalcPoseInWorld(context)
    tilt = math.degrees(math.acos(X_WS.rotation().matrix()[:, 2] @ R_surface[:, 2]))
    assert tilt > 4.0
    for path in (f"{OVERLAY_ROOT}/support/left", f"{OVERLAY_ROOT}/friction/left"):
        np.testing.assert_allclose(overlay.drawn_rotations[path].matrix(), R_surface, atol=TOL)
    np.testing.assert_allclose(overlay.drawn[f"{OVERLAY_ROOT}/support/left"], X_WS.translation(),
                               atol=TOL)
