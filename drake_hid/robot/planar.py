"""Planar (sagittal) 3-link model of the Sarcos lower body: both legs merged, feet fixed flat.

Every number comes from the robot's URDF through Drake (`drake_hid.robot.model.add_robot`, torso
welded, as in the package's 14-DoF experiments): link masses, CoMs and pitch inertias, joint
frame offsets, joint axes, position / velocity / effort limits and reflected rotor inertias.

Coordinates q = (AFE, KFE, HFE) [rad]: the left leg's joint angles with the URDF's signs; the
right leg is assumed to mirror them. With the feet flat the absolute pitches (about world +y,
Drake's convention, positive = leaning forward) are
    shank th_s = AFE,  thigh th_t = AFE - KFE,  upper body (pelvis + torso) th_u = th_t + HFE
(the signs are those of the joint axes, read from the plant). Frame of the model: origin O on
the ground below the ankle axes (the soles' origin), x forward, z up; the ankle is at
(0, h_ankle).

Links (both legs summed): "upper" = pelvis, torso chain and the hip abduction links (which only
turn about x); "thigh" = hip flexion links and thighs; "shank" = knee links and shanks; "foot" =
ankle links, feet and sole plates (fixed to the ground).
"""

import dataclasses
import functools
import importlib.metadata
import inspect
import math
import pathlib
import sys

import numpy as np
from drake_hid import compiled
from drake_hid.robot import model as hid_model
from pydrake.multibody.plant import MultibodyPlant

JOINTS = ("AFE", "KFE", "HFE")
# Moving links, ankle to hip, and the joint at each one's lower end (the link's origin).
LINKS = ("shank", "thigh", "upper")
LINK_BODIES = {
    "upper": ("pelvis", "torso_rotation", "torso_adduction", "torso", "l_hip_aa", "r_hip_aa"),
    "thigh": ("l_hip_fe", "l_thigh", "r_hip_fe", "r_thigh"),
    "shank": ("l_knee", "l_shank", "r_knee", "r_shank"),
    "foot": ("l_ankle", "l_foot", "l_sole_plate", "r_ankle", "r_foot", "r_sole_plate"),
}
LINK_ORIGIN_JOINT = {"upper": "L_HFE", "thigh": "L_HFE", "shank": "L_KFE", "foot": "L_AFE"}
# The torso push point of the push_recovery run, p_BoBq_B in the torso frame [m].
PUSH_POINT_TORSO = (0.12, 0.0, 0.1)


def make_plant():
    """The package's 14-DoF robot (torso welded) in a finalized continuous MultibodyPlant.

    Returns:
        (plant, model_instance).
    """
    plant = MultibodyPlant(0.0)
    instance = hid_model.add_robot(plant, "lower_body", weld_torso=True)
    plant.Finalize()
    return plant, instance


@dataclasses.dataclass
class PlanarParams:
    """Parameters of the merged planar model; SI units, lengths along the legs at zero angles.

    links: name -> (mass [kg], CoM (x, z) [m] from the link's origin joint in the link's frame,
        pitch inertia Iyy about that CoM [kg m^2]); both legs summed.
    h_ankle, l_shank, l_thigh: sole-to-AFE, AFE-to-KFE, KFE-to-HFE heights [m].
    push_point: the torso push point (x, z) in the upper body's frame, from the hip [m].
    axis_y: y component of each joint's axis (AFE, KFE, HFE), +-1.
    reflected_inertia: rotor inertia times gear ratio squared, both legs summed [kg m^2].
    tau_max: effort limits, both legs summed [N m]; q_lower, q_upper [rad]; v_max [rad/s].
    mass: whole robot [kg]; gravity [m/s^2] (positive).
    """

    links: dict
    h_ankle: float
    l_shank: float
    l_thigh: float
    push_point: tuple
    axis_y: np.ndarray
    reflected_inertia: np.ndarray
    tau_max: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_max: np.ndarray
    mass: float
    gravity: float


def read_params(plant, push_point_torso=PUSH_POINT_TORSO):
    """Reads PlanarParams from a finalized plant made by `make_plant` (at all angles zero).

    Raises AssertionError if the URDF no longer fits the planar model's assumptions (a leg
    joint off the vertical line, a pitch axis not along +-y, left and right legs different, a
    massive body in no link).
    """
    context = plant.CreateDefaultContext()     # all joint angles 0, pelvis at the origin
    world = plant.world_frame()

    def position(frame):
        return frame.CalcPoseInWorld(context).translation()

    origins = {n: position(plant.GetJointByName(j).frame_on_child())
               for n, j in LINK_ORIGIN_JOINT.items()}
    sole = position(plant.GetFrameByName(hid_model.SOLE_FRAMES[0]))
    chain = [sole, origins["foot"], origins["shank"], origins["thigh"]]
    assert all(abs(p[0] - sole[0]) < 1e-12 for p in chain), "leg joints not on a vertical line"
    links = {}
    for name, bodies in LINK_BODIES.items():
        indices = [plant.GetBodyByName(b).index() for b in bodies]
        inertia = plant.CalcSpatialInertia(context, world, indices)  # about Wo, in W
        com = inertia.get_com()
        central = inertia.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
        offset = com - origins[name]
        links[name] = (inertia.get_mass(), (float(offset[0]), float(offset[2])),
                       float(central[1, 1]))
    mass = plant.CalcTotalMass(context)
    assert abs(sum(v[0] for v in links.values()) - mass) < 1e-9, "a massive body in no link"
    torso = plant.GetFrameByName(hid_model.TORSO_LINK).CalcPoseInWorld(context)
    push = torso.multiply(np.asarray(push_point_torso, float)) - origins["upper"]
    axis_y, reflected, tau_max, q_lower, q_upper, v_max = ([] for _ in range(6))
    for joint_name in JOINTS:
        left, right = (plant.GetJointByName(f"{s}_{joint_name}") for s in hid_model.SIDES)
        axis = left.revolute_axis()
        assert np.allclose(np.abs(axis), [0, 1, 0]), f"{joint_name} axis {axis} is not +-y"
        actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
        actuators = [a for a in actuators if a.joint().index() in (left.index(), right.index())]
        assert len(actuators) == 2, f"{joint_name}: expected two actuators"
        for a, b in ((left.revolute_axis(), right.revolute_axis()),
                     (left.position_lower_limits(), right.position_lower_limits()),
                     (left.position_upper_limits(), right.position_upper_limits()),
                     (left.velocity_upper_limits(), right.velocity_upper_limits()),
                     (actuators[0].effort_limit(), actuators[1].effort_limit()),
                     (actuators[0].default_reflected_inertia(),
                      actuators[1].default_reflected_inertia())):
            assert np.allclose(a, b), f"{joint_name}: left and right legs differ"
        axis_y.append(axis[1])
        reflected.append(sum(a.default_reflected_inertia() for a in actuators))
        tau_max.append(sum(a.effort_limit() for a in actuators))
        q_lower.append(left.position_lower_limits()[0])
        q_upper.append(left.position_upper_limits()[0])
        v_max.append(left.velocity_upper_limits()[0])
    return PlanarParams(
        links=links, h_ankle=float(origins["foot"][2] - sole[2]),
        l_shank=float(origins["shank"][2] - origins["foot"][2]),
        l_thigh=float(origins["thigh"][2] - origins["shank"][2]),
        push_point=(float(push[0]), float(push[2])),
        axis_y=np.array(axis_y), reflected_inertia=np.array(reflected), tau_max=np.array(tau_max),
        q_lower=np.array(q_lower), q_upper=np.array(q_upper), v_max=np.array(v_max), mass=mass,
        gravity=-plant.gravity_field().gravity_vector()[2])


def _rotate(pitch, p):
    """The planar vector p = (x, z) of a link's frame in the model frame, the link pitched by
    `pitch` (sympy)."""
    import sympy as sp
    c, s = sp.cos(pitch), sp.sin(pitch)
    return sp.Matrix([c * p[0] + s * p[1], -s * p[0] + c * p[1]])


def _moment_y(r, f):
    """y component of r x f for planar r = (x, z), f = (fx, fz)."""
    return r[1] * f[0] - r[0] * f[1]


# The model's functions: name -> (the module lambdify prints for, as in sympy's `modules`).
_FUNCTIONS = {"outputs": "numpy", "jacobian": "numpy", "kin": "math", "hip": "numpy"}


def symbolic_functions(params) -> dict:
    """The model's functions as sympy expressions: name (`_FUNCTIONS`) -> (lambdify's argument
    list, the expressions); and "jacobian_shape" -> (rows, columns)."""
    import sympy as sp
    P = params
    q, v, a = (sp.Matrix(sp.symbols(f"{s}0:3")) for s in "qva")
    f_push_x = sp.Symbol("f_push_x")
    # pitch of each link = foot pitch (0) minus the axis-signed angles of the joints below
    sign = [-float(s) for s in P.axis_y]
    pitch, rate, accel = {}, {}, {}
    for i, name in enumerate(LINKS):
        pitch[name] = sum(sign[j] * q[j] for j in range(i + 1))
        rate[name] = sum(sign[j] * v[j] for j in range(i + 1))
        accel[name] = sum(sign[j] * a[j] for j in range(i + 1))
    ankle = sp.Matrix([0, P.h_ankle])
    knee = ankle + P.l_shank * sp.Matrix([sp.sin(pitch["shank"]), sp.cos(pitch["shank"])])
    hip = knee + P.l_thigh * sp.Matrix([sp.sin(pitch["thigh"]), sp.cos(pitch["thigh"])])
    origin = {"shank": knee, "thigh": hip, "upper": hip}
    com = {n: origin[n] + _rotate(pitch[n], P.links[n][1]) for n in LINKS}
    foot_com = ankle + sp.Matrix(P.links["foot"][1])
    push = hip + _rotate(pitch["upper"], P.push_point)

    def velocity(p):
        return p.jacobian(q) * v

    def acceleration(p):
        jac = p.jacobian(q)
        jac_dot = sum((jac.diff(q[i]) * v[i] for i in range(3)), sp.zeros(*jac.shape))
        return jac * a + jac_dot * v

    acc = {n: acceleration(com[n]) for n in LINKS}
    g = sp.Matrix([0, -P.gravity])
    f_push = sp.Matrix([f_push_x, 0])

    def moment(names, point):
        """Moment about +y at `point` the rest of the robot must apply to links `names`."""
        total = -_moment_y(push - point, f_push) if "upper" in names else 0
        for n in names:
            m, _, inertia = P.links[n]
            r = com[n] - point
            total += _moment_y(r, m * acc[n]) + inertia * accel[n] - _moment_y(r, m * g)
        return total

    # joint j's parent is the link above it: moment on the parent = -tau_j * axis_y_j
    joint_point = (ankle, knee, hip)
    tau = [-moment(LINKS[j:], joint_point[j]) / float(P.axis_y[j])
           + float(P.reflected_inertia[j]) * a[j] for j in range(3)]
    m_moving = sum(P.links[n][0] for n in LINKS)
    force = sum((P.links[n][0] * acc[n] for n in LINKS), sp.zeros(2, 1)) \
        - (m_moving + P.links["foot"][0]) * g - f_push
    moment_o = moment(LINKS, sp.zeros(2, 1)) - _moment_y(foot_com, P.links["foot"][0] * g)
    outputs = sp.Matrix(tau + [force[0], force[1], moment_o])
    c = (sum((P.links[n][0] * com[n] for n in LINKS), sp.zeros(2, 1))
         + P.links["foot"][0] * foot_com) / P.mass
    c_dot = sum((P.links[n][0] * velocity(com[n]) for n in LINKS), sp.zeros(2, 1)) / P.mass
    momentum = sum(_moment_y(com[n] - c, P.links[n][0] * velocity(com[n]))
                   + P.links[n][2] * rate[n] for n in LINKS)
    z = list(q) + list(v) + list(a) + [f_push_x]
    kin = sp.Matrix(list(c) + list(c_dot) + [momentum])
    hip_kin = sp.Matrix(list(hip) + list(velocity(hip)) + list(acceleration(hip)))
    # Flat lists of entries, so that each argument may also be a row of many knots' values
    # (`outputs_batch`); constant entries come back as scalars.
    jacobian = outputs.jacobian(sp.Matrix(z))
    return {"outputs": ([z], list(outputs)), "jacobian": ([z], list(jacobian)),
            "kin": ([z[:6]], list(kin)), "hip": ([z[:9]], hip_kin),
            "jacobian_shape": jacobian.shape}


def lambdify(function, module: str):
    """sympy's lambdify of one entry of `symbolic_functions` for `module`, as the model's
    source is generated."""
    import sympy as sp
    return sp.lambdify(*function, module, cse=True)


def _generate_sources(params) -> dict:
    """The Python source of each of the model's functions (`_FUNCTIONS`), as sympy's lambdify
    prints them from the symbolic model, and the Jacobian's shape ("jacobian_shape": "rows,
    columns")."""
    functions = symbolic_functions(params)
    sources = {name: inspect.getsource(lambdify(functions[name], module))
               for name, module in _FUNCTIONS.items()}
    sources["jacobian_shape"] = "%d,%d" % functions["jacobian_shape"]
    return sources


@functools.cache
def _namespace(module: str) -> dict:
    """The names lambdify's printed code for `module` calls ("numpy" or "math")."""
    namespace = {}
    exec(f"from {module} import *", namespace)
    namespace[module] = np if module == "numpy" else math
    return namespace


def _function(source: str, module: str):
    """The function lambdify printed as `source`, defined in `module`'s names."""
    namespace = dict(_namespace(module))
    exec(compile(source, f"<drake_hid.robot.planar generated, {module}>", "exec"), namespace)
    return namespace["_lambdifygenerated"]


def _params_key(params) -> list | None:
    """What the generated sources depend on: this module's source, Python's, sympy's and
    mpmath's versions and the parameters (floats exactly, as JSON writes them); None where the
    source or a version cannot be read (then nothing is cached)."""
    try:
        return [pathlib.Path(__file__).read_text(), list(sys.version_info[:2]),
                importlib.metadata.version("sympy"), importlib.metadata.version("mpmath"),
                dataclasses.asdict(params)]
    except (OSError, importlib.metadata.PackageNotFoundError):
        return None


class PlanarModel:
    """Inverse dynamics and kinematics of the merged planar model.

    sympy derives them and prints them as Python (lambdify, about 2.5 s); the printed source is
    cached on disk (`drake_hid.compiled.generated_sources`, keyed by `_params_key`), so that a
    later process only compiles it."""

    def __init__(self, params):
        self.params = params
        sources = compiled.generated_sources("planar_model", _params_key(params),
                                             lambda: _generate_sources(params),
                                             required=(*_FUNCTIONS, "jacobian_shape"))
        self._jacobian_shape = tuple(int(n) for n in sources["jacobian_shape"].split(","))
        self._outputs = _function(sources["outputs"], _FUNCTIONS["outputs"])
        self._jacobian = _function(sources["jacobian"], _FUNCTIONS["jacobian"])
        # on Python floats with the math module: the planner's references output calls it twice
        # a tick, and numpy's scalar arithmetic took 17 us a call, this about 4 us
        self._kin = _function(sources["kin"], _FUNCTIONS["kin"])
        self._hip = _function(sources["hip"], _FUNCTIONS["hip"])

    def outputs(self, q, v, a, f_push_x=0.0):
        """Inverse dynamics with the feet fixed, both legs merged.

        Returns (6,): joint torques AFE, KFE, HFE [N m] (sum of both legs, rotor inertia
        included), ground force on the feet Fx, Fz [N] and its moment about O, tau_y [N m]
        (world frame); the CoP is at x = -tau_y / Fz. f_push_x [N] acts at the push point.
        """
        return np.asarray(self._outputs(np.r_[q, v, a, f_push_x]), float)

    def outputs_jacobian(self, z):
        """d outputs / d z for z = (q, v, a, f_push_x): (6, 10)."""
        return np.asarray(self._jacobian(z), float).reshape(self._jacobian_shape)

    def outputs_batch(self, z):
        """`outputs` and `outputs_jacobian` of many points at once: z (10, K), columns
        (q, v, a, f_push_x); returns ((6, K), (6, 10, K)). The same expressions, evaluated
        elementwise on rows."""
        count = z.shape[1]
        y = np.empty((6, count))
        for i, entry in enumerate(self._outputs(z)):
            y[i] = entry
        rows, columns = self._jacobian_shape
        jacobian = np.empty((rows * columns, count))
        for i, entry in enumerate(self._jacobian(z)):
            jacobian[i] = entry
        return y, jacobian.reshape(rows, columns, count)

    def centroidal(self, q, v):
        """Returns (5,): CoM x, z [m] in the model frame (from O), CoM velocity x, z [m/s] and
        the angular momentum about the CoM, y component [kg m^2/s]."""
        return np.array(self._kin(np.concatenate((q, v)).tolist()))

    def centroidal_values(self, qv):
        """`centroidal` of the list qv = q + v of Python floats, as a list of floats."""
        return self._kin(qv)

    def hip(self, q, v, a):
        """Returns (6,): position, velocity, acceleration (x, z) of the hip axis from O."""
        return np.asarray(self._hip(np.r_[q, v, a]), float).ravel()


@functools.lru_cache(maxsize=1)
def default_model():
    """The PlanarModel of the package's robot, built once per process (its functions are
    compiled from generated source; the model holds no state, so systems share it)."""
    return PlanarModel(read_params(make_plant()[0]))


def upper_pitch(params, q):
    """Pitch of the pelvis (and torso) about world +y [rad] for planar angles q."""
    return float(-np.dot(params.axis_y, q))


if __name__ == "__main__":
    params = read_params(make_plant()[0])
    for field in dataclasses.fields(params):
        print(f"{field.name}: {getattr(params, field.name)}")
