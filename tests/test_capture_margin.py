"""The push table's capture margins (`drake_hid.sim.metrics.capture_margins`) against the same
quantities computed directly from the MultibodyPlant at the push's end."""

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_hid.robot.model import SOLE_FRAMES
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.tasks import CenterOfPressure, support_rectangle

EXPERIMENTS = "diagrams/experiments.yaml"


def test_capture_margins_match_the_plant():
    """A 5 Ns backward push on the torso ending on a logged state sample (t = 1.04 s): both
    margins agree within 1 mm with the capture point's distance in front of the heels' line
    (the support polygon's nearest edge), computed from the plant's CoM and spatial momentum
    and the CoP rectangles placed at the plant's sole frames (the diagnostics' CoM is the
    controller's, one tick apart from the logged state); the angular one is smaller, since the
    push above the CoM gave the robot angular momentum away from the push."""
    text = ("{duration_s: 1.2, pushes: [{body: torso, start_s: 1.0, duration_s: 0.04, "
            "force_W: [-125.0, 0.0, 0.0], p_BoBq_B: [0.12, 0.0, 0.1]}]}")
    scenario = load_scenario(EXPERIMENTS, "push_recovery", text)
    result = run_scenario(scenario)
    margin, margin_angular = (result.summary["pushes"][0][k]
                              for k in ("capture_margin_m", "capture_margin_with_angular_m"))

    plant: MultibodyPlant = result.built.plant
    context = plant.CreateDefaultContext()
    times = result.logs["state_time"]
    k = int(np.argmin(np.abs(times - 1.04)))
    assert abs(times[k] - 1.04) < 1e-9
    plant.SetPositionsAndVelocities(context, result.logs["state"][k])
    c = plant.CalcCenterOfMassPositionInWorld(context)
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(context, c)
    mass = plant.CalcTotalMass(context)
    g = 9.81
    cop = CenterOfPressure(frame="ground")
    corners = []
    for name, left in zip(SOLE_FRAMES, (True, False)):
        X = plant.GetFrameByName(name).CalcPoseInWorld(context)
        x_min, x_max, y_min, y_max = support_rectangle(cop, left)
        for x, y in ((x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max)):
            corners.append(X.multiply(np.array([x, y, 0.0])))
    corners = np.array(corners)
    omega = np.sqrt(g / (c[2] - corners[:, 2].mean()))
    xi = c[:2] + momentum.translational()[:2] / (mass * omega)
    L = momentum.rotational()
    xi_angular = xi + omega / (mass * g) * np.array([L[1], -L[0]])
    # The support polygon's edge the push drives the capture point towards: the heels' line.
    heel = np.max(corners[:, 0][np.argsort(corners[:, 0])[:4]])
    assert np.ptp(np.sort(corners[:, 0])[:4]) < 1e-4
    np.testing.assert_allclose(margin, xi[0] - heel, atol=1e-3)
    np.testing.assert_allclose(margin_angular, xi_angular[0] - heel, atol=1e-3)
    assert 0.0 < margin_angular < margin < 0.058


def test_polygon_margin_of_a_unit_square():
    """The hull of a square's corners and inner points is the square; the margin of its centre
    is 0.5, of a point 0.2 outside its right edge -0.2."""
    from drake_hid.geometry.polygons import convex_hull_2d, polygon_margin

    points = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0.5), (0.2, 0.7)]
    hull = convex_hull_2d(points)
    assert len(hull) == 4
    np.testing.assert_allclose(polygon_margin(hull, np.array([0.5, 0.5])), 0.5, atol=1e-12)
    np.testing.assert_allclose(polygon_margin(hull, np.array([1.2, 0.5])), -0.2, atol=1e-12)
