"""Meshcat overlays of what the balance controller sees and decides.

`BalanceOverlay` draws, on top of the robot that `MeshcatVisualizer` shows:

- the CoM (the controller's estimate) and its projection along World z onto the ground,
- the desired CoM (the controller's CoM reference),
- each stance foot's CoP (from the controller's planned wrench),
- the support polygons: each stance foot's allowed CoP rectangle (the controller's shrunk
  region, in the sole frame) and the convex hull of the stance feet's rectangles,
- the planned contact-force arrows at the CoPs,
- a friction pyramid at each stance foot (apex at the CoP, along the sole normal),
- a push-force arrow, ending at the application point, while a push acts.

Every shape is created once (`SetObject`) and then only moved, scaled or hidden
(`SetTransform`, `SetProperty`), at `VisualizationConfig.publish_period_s`. Those calls carry the
simulated time, so a Meshcat recording (`drake-hid run --html`) animates the overlays with the
robot. The one exception is the convex hull of the feet: its shape changes, so it is redrawn
with `SetLine` (live only; a recording shows its last shape). The per-foot rectangles are
animated in recordings.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the dataclass field types.
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, MeshcatCone, Rgba, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from drake_hid.errors import ScenarioError
from drake_hid.geometry.polygons import convex_hull_2d, rectangle_corners
from drake_hid.geometry.surface import surface_rotation_of
from drake_hid.validation import check_number

OVERLAY_ROOT = "/drake_hid_overlays"

# Colours chosen apart from the robot's (orange limbs, blue torso, grey joints, dark feet).
COM_COLOR = Rgba(0.85, 0.1, 0.1, 1.0)
COM_REFERENCE_COLOR = Rgba(0.1, 0.8, 0.2, 0.6)
COM_PROJECTION_COLOR = Rgba(0.85, 0.1, 0.1, 0.7)
COP_COLOR = Rgba(1.0, 0.9, 0.0, 1.0)
SUPPORT_COLOR = Rgba(0.0, 0.6, 1.0, 1.0)
HULL_COLOR = Rgba(0.0, 0.3, 0.9, 1.0)
CONTACT_FORCE_COLOR = Rgba(0.9, 0.2, 0.9, 1.0)
FRICTION_COLOR = Rgba(0.3, 0.9, 0.9, 0.25)
PUSH_COLOR = Rgba(1.0, 0.35, 0.0, 1.0)

# The pyramids' height along the sole normal [m]: big enough to read, small enough not to hide
# the shank.
FRICTION_PYRAMID_HEIGHT_M = 0.12
# Feet 1.5 mm apart or less are the same support hull: no redraw.
HULL_REDRAW_TOLERANCE_M = 1.5e-3


@dataclass
class VisualizationConfig:
    """Which Meshcat overlays a run draws (only when it has a Meshcat) and how.

    Attributes:
        com: The CoM as a red sphere.
        com_ground_projection: Its projection along World z onto the ground, with a line.
        com_reference: The desired CoM as a translucent green sphere.
        centers_of_pressure: Each stance foot's CoP as a yellow disc.
        support_polygons: Each stance foot's allowed CoP rectangle and their convex hull.
        contact_forces: The planned contact forces as magenta arrows at the CoPs.
        friction_pyramids: A translucent friction pyramid at each stance foot's CoP.
        push_forces: An orange arrow into the pushed point while a push acts.
        publish_period_s: Overlay update period [s], within [1/240, 1].
        force_scale_m_per_n: Contact-force arrow length per newton [m/N], > 0.
        push_scale_m_per_n: Push arrow length per newton [m/N], > 0.
    """

    com: bool = True
    com_ground_projection: bool = True
    com_reference: bool = True
    centers_of_pressure: bool = True
    support_polygons: bool = True
    contact_forces: bool = True
    friction_pyramids: bool = True
    push_forces: bool = True
    # 30 Hz is smooth to the eye and keeps the overlays' cost small against a 1 kHz controller.
    publish_period_s: float = 1.0 / 30.0
    # 1 mm per newton: a foot carrying half the robot's weight gets a 0.22 m arrow.
    force_scale_m_per_n: float = 1e-3
    # Pushes are shorter than the weight: 4 mm per newton makes a 50 N push 0.2 m long.
    push_scale_m_per_n: float = 4e-3

    OVERLAYS = ("com", "com_ground_projection", "com_reference", "centers_of_pressure",
                "support_polygons", "contact_forces", "friction_pyramids", "push_forces")

    def any_enabled(self) -> bool:
        return any(getattr(self, name) for name in self.OVERLAYS)


def validate_visualization(config: VisualizationConfig, key: str = "visualization") -> None:
    """Raises ScenarioError naming the first invalid field of `config`."""
    for name in VisualizationConfig.OVERLAYS:
        value = getattr(config, name)
        if not isinstance(value, bool):
            raise ScenarioError(f"{key}.{name} must be true or false, got {value!r}")
    period = config.publish_period_s
    if not isinstance(period, (int, float)) or not math.isfinite(period) or \
            not 1.0 / 240.0 - 1e-12 <= period <= 1.0:
        raise ScenarioError(
            f"{key}.publish_period_s must be within [1/240, 1] s, got {period!r}")
    for name in ("force_scale_m_per_n", "push_scale_m_per_n"):
        check_number(f"{key}.{name}", getattr(config, name), 0.0, strict=True)


def friction_pyramid_mesh(mu: float, height: float):
    """Vertices (3, 5) and faces (3, 4) of a four-sided friction pyramid.

    Apex at the origin, opening along +z; its side faces hold |f_x| = mu f_z and |f_y| = mu f_z
    (the linearised cone the Friction task imposes).
    """
    a = mu * height
    vertices = np.array([[0.0, 0.0, 0.0], [a, a, height], [-a, a, height], [-a, -a, height],
                         [a, -a, height]]).T
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]], dtype=np.int32).T
    return vertices, faces


def ground_projection(p_W: np.ndarray, ground_slope_rad: float) -> np.ndarray:
    """The point of the ground plane (through the World origin, tilted by `ground_slope_rad`
    about World x) straight below (along World z) `p_W`."""
    n = np.array([0.0, -math.sin(ground_slope_rad), math.cos(ground_slope_rad)])
    return p_W - (n @ p_W) / n[2] * np.array([0.0, 0.0, 1.0])


class _Arrow:
    """An arrow made of a unit cylinder (scaled to length) and a cone head, built once."""

    def __init__(self, meshcat, path, rgba, shaft_radius=0.008, head_length=0.04,
                 head_radius=0.02):
        self.meshcat, self.path, self.head_length = meshcat, path, head_length
        # The last (start, vector) drawn, World [m]; read by tests.
        self.last = None
        meshcat.SetObject(f"{path}/shaft/scaled", Cylinder(shaft_radius, 1.0), rgba)
        meshcat.SetObject(f"{path}/head/cone", MeshcatCone(head_length, head_radius,
                                                           head_radius), rgba)
        # The cone's apex sits at its origin, its base at +z: flip it so the apex is the tip.
        self._flip = RollPitchYaw(math.pi, 0.0, 0.0).ToRotationMatrix()

    def update(self, p_start_W, vector_W, t):
        length = float(np.linalg.norm(vector_W))
        if length < 1e-6:
            return False
        R = RotationMatrix.MakeFromOneVector(vector_W / length, 2)
        shaft = max(length - self.head_length, 1e-4)
        m = self.meshcat
        m.SetTransform(self.path, RigidTransform(R, p_start_W), t)
        m.SetTransform(f"{self.path}/shaft", RigidTransform([0.0, 0.0, 0.5 * shaft]), t)
        m.SetProperty(f"{self.path}/shaft/scaled", "scale", [1.0, 1.0, shaft], t)
        m.SetTransform(f"{self.path}/head", RigidTransform(self._flip, [0.0, 0.0, length]), t)
        self.last = (np.array(p_start_W, dtype=float), np.array(vector_W, dtype=float))
        return True


class BalanceOverlay(LeafSystem):
    """Draws the balance overlays into Meshcat at a fixed publish rate.

    Input ports:
        diagnostics: the controller's `DiagnosticsLayout` vector (CoM, CoM reference, wrenches
            and CoPs in World).
        references: the controller's `ReferenceLayout` vector (which feet are stance feet).
        body_poses: the simulated plant's `body_poses` (sole poses, pushed points).
        spatial_forces: the pushes acting now (list of ExternallyAppliedSpatialForce).

    Args:
        meshcat: The `pydrake.geometry.Meshcat` to draw into.
        config: `VisualizationConfig`.
        diagnostics_layout: The controller's `DiagnosticsLayout`.
        reference_layout: The controller's `ReferenceLayout`.
        sole_frames: Each foot's sole frame in the simulated plant, left first.
        rectangles: Each foot's allowed CoP rectangle [x_min, x_max, y_min, y_max] in its sole
            frame [m].
        friction_coefficient: The friction coefficient the controller imposes.
        ground_slope_rad: The ground's tilt about World x [rad].
        surface_normals: Per foot, the unit normal (World) of the surface the controller
            writes its CoP and friction rows in when their `frame` is `ground`
            (geometry/surface.py); None: draw both in the measured sole frame.
        ground_frame: (CoP rows, friction rows) written in the surface frame.
    """

    def __init__(self, meshcat, config: VisualizationConfig, diagnostics_layout,
                 reference_layout, sole_frames, rectangles, friction_coefficient: float,
                 ground_slope_rad: float = 0.0, surface_normals=None,
                 ground_frame=(False, False)):
        super().__init__()
        validate_visualization(config)
        if not friction_coefficient > 0:
            raise ScenarioError(
                f"friction coefficient must be > 0, got {friction_coefficient}")
        if len(sole_frames) != diagnostics_layout.num_feet or \
                len(rectangles) != diagnostics_layout.num_feet:
            raise ScenarioError(
                f"overlays need one sole frame and one CoP rectangle per foot "
                f"({diagnostics_layout.num_feet}), got {len(sole_frames)} and {len(rectangles)}")
        self.meshcat = meshcat
        self.config = config
        self.layout = diagnostics_layout
        self.reference_layout = reference_layout
        self.num_feet = diagnostics_layout.num_feet
        self.rectangles = [np.asarray(r, dtype=float) for r in rectangles]
        self.mu = float(friction_coefficient)
        self.ground_slope_rad = float(ground_slope_rad)
        self.sole_body_indices = [int(frame.body().index()) for frame in sole_frames]
        self.X_BS = [frame.GetFixedPoseInBodyFrame() for frame in sole_frames]
        self.ground_frame = tuple(bool(g) for g in ground_frame)
        if any(self.ground_frame) and surface_normals is None:
            raise ScenarioError("overlays of rows in the ground's frame need the surface normals")
        self.surface_normals = [np.asarray(z, dtype=float) for z in surface_normals or []]
        self.foot_names = ["left", "right"] if self.num_feet == 2 else \
            [f"foot{i}" for i in range(self.num_feet)]
        self.publish_count = 0
        self._visible = {}
        self._hull = None
        # Path -> World position [m] and RotationMatrix of the last pose sent, for tests and
        # debugging.
        self.drawn = {}
        self.drawn_rotations = {}
        # Wall time spent in publishing [s], for benchmarks/bench_overlays.py.
        self.publish_seconds = 0.0

        self.diagnostics_port = self.DeclareVectorInputPort("diagnostics",
                                                            diagnostics_layout.size)
        self.references_port = self.DeclareVectorInputPort("references", reference_layout.size)
        self.body_poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.spatial_forces_port = self.DeclareAbstractInputPort(
            "spatial_forces", AbstractValue.Make([ExternallyAppliedSpatialForce()]))
        self.DeclarePeriodicPublishEvent(config.publish_period_s, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        self._create_geometry()

    # ----------------------------------------------------------------------------------------
    def _path(self, *parts):
        return "/".join((OVERLAY_ROOT,) + parts)

    def _create_geometry(self):
        m, c = self.meshcat, self.config
        m.Delete(OVERLAY_ROOT)
        if c.com:
            m.SetObject(self._path("com"), Sphere(0.03), COM_COLOR)
        if c.com_reference:
            m.SetObject(self._path("com_reference"), Sphere(0.035), COM_REFERENCE_COLOR)
        if c.com_ground_projection:
            m.SetObject(self._path("com_projection", "disc"), Cylinder(0.02, 0.004),
                        COM_PROJECTION_COLOR)
            m.SetObject(self._path("com_projection", "line", "scaled"), Cylinder(0.003, 1.0),
                        COM_PROJECTION_COLOR)
        self.force_arrows = []
        vertices, faces = friction_pyramid_mesh(self.mu, FRICTION_PYRAMID_HEIGHT_M)
        for i, name in enumerate(self.foot_names):
            if c.centers_of_pressure:
                m.SetObject(self._path("cop", name), Cylinder(0.015, 0.004), COP_COLOR)
            if c.support_polygons:
                corners = rectangle_corners(self.rectangles[i])
                loop = np.vstack([corners, corners[:1]]).T + np.array([[0.0], [0.0], [1e-3]])
                m.SetLine(self._path("support", name), loop, 3.0, SUPPORT_COLOR)
            if c.friction_pyramids:
                m.SetTriangleMesh(self._path("friction", name), vertices, faces, FRICTION_COLOR)
            if c.contact_forces:
                self.force_arrows.append(
                    _Arrow(m, self._path("contact_force", name), CONTACT_FORCE_COLOR))
        self.push_arrow = _Arrow(m, self._path("push"), PUSH_COLOR, 0.012, 0.06, 0.03) \
            if c.push_forces else None

    def _move(self, path, X, t):
        self.meshcat.SetTransform(path, X, t)
        self.drawn[path] = X.translation().copy()
        self.drawn_rotations[path] = X.rotation()

    def is_visible(self, path) -> bool:
        """Whether the overlay at `path` is shown (its own flag and the root's)."""
        return bool(self._visible.get(OVERLAY_ROOT, False) and self._visible.get(path, True))

    def _set_visible(self, path, visible, t):
        if self._visible.get(path) is not visible:
            self.meshcat.SetProperty(path, "visible", visible, t)
            self._visible[path] = visible

    # ----------------------------------------------------------------------------------------
    def _publish(self, context):
        start = time.perf_counter()
        try:
            self._draw(context)
        finally:
            self.publish_seconds += time.perf_counter() - start

    def _draw(self, context):
        c, m, lay = self.config, self.meshcat, self.layout
        t = context.get_time()
        self.publish_count += 1
        d = self.diagnostics_port.Eval(context)
        stance = self.references_port.Eval(context)[self.reference_layout.contact] > 0.5
        com = d[lay.com]
        if not np.any(com):
            # Before the controller's first tick the diagnostics are all zero: draw nothing yet.
            self._set_visible(OVERLAY_ROOT, False, t)
            return
        self._set_visible(OVERLAY_ROOT, True, t)
        if c.com:
            self._move(self._path("com"), RigidTransform(com), t)
        if c.com_reference:
            self._move(self._path("com_reference"), RigidTransform(d[lay.com_reference]), t)
        if c.com_ground_projection:
            p_ground = ground_projection(com, self.ground_slope_rad)
            self._move(self._path("com_projection"), RigidTransform(p_ground), t)
            m.SetTransform(self._path("com_projection", "disc"),
                           RigidTransform(RollPitchYaw(self.ground_slope_rad, 0, 0),
                                          [0.0, 0.0, 0.003]), t)
            height = max(float(com[2] - p_ground[2]), 1e-4)
            m.SetTransform(self._path("com_projection", "line"),
                           RigidTransform([0.0, 0.0, 0.5 * height]), t)
            m.SetProperty(self._path("com_projection", "line", "scaled"), "scale",
                          [1.0, 1.0, height], t)

        poses = self.body_poses_port.Eval(context)
        wrenches = d[lay.wrenches]
        cops = d[lay.cops]
        hull_points = []
        for i, name in enumerate(self.foot_names):
            X_WS = poses[self.sole_body_indices[i]] @ self.X_BS[i]
            # The frames the controller wrote this foot's CoP and friction rows in.
            X_cop, R_friction = X_WS, X_WS.rotation()
            if any(self.ground_frame):
                R_surface = RotationMatrix(surface_rotation_of(
                    X_WS.rotation().matrix(), self.surface_normals[i]))
                if self.ground_frame[0]:
                    X_cop = RigidTransform(R_surface, X_WS.translation())
                if self.ground_frame[1]:
                    R_friction = R_surface
            force_W = wrenches[6 * i + 3:6 * i + 6]
            p_WCop = cops[3 * i:3 * i + 3]
            on = bool(stance[i])
            if c.support_polygons:
                path = self._path("support", name)
                self._set_visible(path, on, t)
                if on:
                    self._move(path, X_cop, t)
                    for corner in rectangle_corners(self.rectangles[i]):
                        hull_points.append(X_cop.multiply(corner))
            if c.centers_of_pressure:
                path = self._path("cop", name)
                self._set_visible(path, on, t)
                if on:
                    # A Drake Cylinder's axis is its z: lay the disc flat on the sole.
                    self._move(path, RigidTransform(X_cop.rotation(), p_WCop), t)
            if c.friction_pyramids:
                path = self._path("friction", name)
                self._set_visible(path, on, t)
                if on:
                    self._move(path, RigidTransform(R_friction, p_WCop), t)
            if c.contact_forces:
                arrow = self.force_arrows[i]
                drawn = on and arrow.update(p_WCop, c.force_scale_m_per_n * force_W, t)
                self._set_visible(arrow.path, drawn, t)
        if c.support_polygons:
            self._draw_hull(hull_points)
        if c.push_forces:
            self._draw_push(context, poses, t)

    def _draw_hull(self, points):
        path = self._path("support", "hull")
        if len(points) < 3:
            if self._hull is not None:
                self.meshcat.Delete(path)
                self._hull = None
            return
        points = np.array(points)
        hull_xy = convex_hull_2d(points[:, :2])
        if self._hull is not None and self._hull.shape == hull_xy.shape and \
                np.max(np.abs(self._hull - hull_xy)) < HULL_REDRAW_TOLERANCE_M:
            return
        self._hull = hull_xy
        loop = np.vstack([hull_xy, hull_xy[:1]])
        # On the (possibly tilted) ground plane, 2 mm above it.
        heights = loop[:, 1] * math.tan(self.ground_slope_rad) + 2e-3
        self.meshcat.SetLine(path, np.vstack([loop.T, heights]), 2.0, HULL_COLOR)

    def _draw_push(self, context, poses, t):
        applied = self.spatial_forces_port.Eval(context)
        total = np.zeros(3)
        point = None
        for force in applied:
            f = force.F_Bq_W.translational()
            if np.linalg.norm(f) < 1e-9:
                continue
            total += f
            if point is None:
                point = poses[int(force.body_index)].multiply(force.p_BoBq_B)
        vector = self.config.push_scale_m_per_n * total
        drawn = point is not None and self.push_arrow.update(point - vector, vector, t)
        self._set_visible(self.push_arrow.path, drawn, t)
