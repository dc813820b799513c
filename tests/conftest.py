"""Shared fixtures of the tier-1 (math) and tier-2 (systems) tests.

The controller plant (14-DoF lower body, torso welded, nq = 21, nv = 20) is built once per
session. States: the nominal standing pose, and a perturbed state (joints, pelvis orientation and
position, random velocities) drawn with a fixed seed so that feet are tilted and every Coriolis
and bias term is non-zero. Tests that need Drake's own answers use a fresh plant context, never
the RobotQuantities' context, so that the comparison is independent.
"""

import importlib.metadata
import os
import shutil

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from drake_hid.robot.model import set_standing_pose
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.sim.builder import make_controller_plant
from drake_hid.sim.scenario import Scenario
from drake_hid.tasks import References, TaskInputs, VariableLayout
from drake_hid.tasks.base import ReferenceLayout

SEED = 20240611


def require_tool(tool: str, debian_package: str) -> str:
    """The path of the program `tool` on PATH. When it is absent the test skips, naming the
    Debian package that has it; under CI (the environment variable CI set, as .ci/run sets it,
    and not "false" or "0") it fails with the same message instead, so that CI cannot pass
    without running the test."""
    path = shutil.which(tool)
    if path is None:
        message = (f"`{tool}` is not on PATH: apt-get install -y {debian_package} "
                   f"(.ci/run installs it)")
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false"):
            pytest.fail(f"{message}; CI is set, so a missing tool fails rather than skips")
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def plant():
    """The controller's own MultibodyPlant of the default scenario's robot."""
    return make_controller_plant(Scenario())


@pytest.fixture(scope="session")
def standing_state(plant):
    """[q; v] of the nominal stance (feet flat at z = 0, zero velocity)."""
    context = plant.CreateDefaultContext()
    set_standing_pose(plant, context)
    state = plant.GetPositionsAndVelocities(context).copy()
    state.flags.writeable = False
    return state


def perturb(plant, state, seed=SEED, joint_range=0.15, angle_range=0.2, speed=0.8):
    """Returns `state` with random joint offsets (kept inside the limits), a random pelvis
    rotation and shift, and random velocities, all from `seed`."""
    rng = np.random.default_rng(seed)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, state)
    pelvis = plant.GetBodyByName("pelvis")
    X_WB = pelvis.EvalPoseInWorld(context)
    rotation = RollPitchYaw(rng.uniform(-angle_range, angle_range, 3)).ToRotationMatrix()
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(
        rotation @ X_WB.rotation(), X_WB.translation() + rng.uniform(-0.03, 0.03, 3)))
    q = plant.GetPositions(context).copy()
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    joints = slice(7, plant.num_positions())
    q[joints] = np.clip(q[joints] + rng.uniform(-joint_range, joint_range, q[joints].size),
                        lower[joints] + 0.05, upper[joints] - 0.05)
    v = rng.normal(0.0, speed, plant.num_velocities())
    return np.concatenate([q, v])


@pytest.fixture(scope="session")
def perturbed_state(plant, standing_state):
    """A generic state with tilted feet and non-zero velocities (fixed seed)."""
    state = perturb(plant, standing_state)
    state.flags.writeable = False
    return state


@pytest.fixture
def make_robot(plant):
    """Factory: a RobotQuantities of the controller plant, updated to the state given."""

    def make(state):
        robot = RobotQuantities(plant, ("l_sole", "r_sole"))
        robot.update(np.array(state))
        return robot

    return make


@pytest.fixture
def make_inputs():
    """Factory: TaskInputs for a robot, a references vector (default: zeros with both feet in
    contact and even shares) and a nominal pose (default: the robot's current pose)."""

    def make(robot, references=None, nominal_state=None):
        layout = VariableLayout(robot.nv, len(robot.feet))
        refs = References(layout.num_feet)
        if references is None:
            lay = ReferenceLayout(layout.num_feet)
            references = np.zeros(lay.size)
            references[lay.contact] = 1.0
            references[lay.force_share] = 1.0 / layout.num_feet
        refs.set(np.array(references, dtype=float))
        inputs = TaskInputs(robot, layout, refs)
        if nominal_state is not None:
            current = robot.x.copy()
            robot.update(np.array(nominal_state))
        inputs.nominal_joint_positions[:] = robot.q[robot.actuated_q]
        inputs.nominal_base_position[:] = robot.p_WB
        inputs.nominal_base_rotation[:] = robot.R_WB
        inputs.nominal_sole_positions[:] = [foot.p_WS for foot in robot.feet]
        inputs.nominal_sole_rotations = [foot.R_WS.copy() for foot in robot.feet]
        if nominal_state is not None:
            robot.update(current)
        inputs.update_contacts()
        return inputs

    return make


def bind_zeros(task):
    """Binds a task to fresh zero arrays of its own size, as a level would; returns them."""
    n = task.layout.num_variables
    arrays = (np.zeros((task.num_eq, n)), np.zeros(task.num_eq),
              np.zeros((task.num_ineq, n)), np.zeros(task.num_ineq))
    task.bind(*arrays)
    return arrays


@pytest.fixture
def bind():
    """The `bind_zeros` helper, as a fixture."""
    return bind_zeros


def sole_spatial_velocity(plant, context, frame_name):
    """[omega; v] of a sole frame in World, straight from Drake (no Jacobian involved)."""
    V = plant.GetFrameByName(frame_name).CalcSpatialVelocityInWorld(context)
    return np.concatenate([V.rotational(), V.translational()])


def state_along(plant, q, v, dt, vdot=None):
    """q(dt), v(dt) of the motion q' = N(q) v, v' = vdot, to first order in dt (quaternion
    renormalised: central differences of such states are exact to O(dt^2))."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    qdot = plant.MapVelocityToQDot(context, v)
    q_t = q + dt * qdot
    q_t[0:4] /= np.linalg.norm(q_t[0:4])
    v_t = v if vdot is None else v + dt * vdot
    return q_t, v_t


def central_difference(plant, state, function, dt=1e-6, vdot=None):
    """d/dt function(context) along the motion from `state` with accelerations vdot (default
    0), by central differences; `function(context)` returns an array."""
    nq = plant.num_positions()
    q, v = np.array(state[:nq]), np.array(state[nq:])
    values = []
    for sign in (1.0, -1.0):
        q_t, v_t = state_along(plant, q, v, sign * dt, vdot)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q_t)
        plant.SetVelocities(context, v_t)
        values.append(np.array(function(context), dtype=float))
    return (values[0] - values[1]) / (2 * dt)


@pytest.fixture
def fd():
    """The `central_difference` helper, as a fixture."""
    return central_difference


@pytest.fixture
def sole_velocity():
    """The `sole_spatial_velocity` helper, as a fixture."""
    return sole_spatial_velocity


@pytest.fixture(name="state_along")
def state_along_fixture():
    """The `state_along` helper, as a fixture."""
    return state_along


def inverse_dynamics(plant, state, qdd, wrenches=(), sole_frames=("l_sole", "r_sole")):
    """M qdd + h - sum_i J_i^T lambda_i from plant.CalcInverseDynamics, with gravity from
    CalcForceElementsContribution and each foot's wrench [torque; force] (World, at the sole
    origin) applied to the sole body through Body.AddInForce; None skips a foot."""
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.tree import MultibodyForces

    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(state))
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    for name, wrench in zip(sole_frames, wrenches):
        if wrench is None:
            continue
        frame = plant.GetFrameByName(name)
        p_BoSo_B = frame.GetFixedPoseInBodyFrame().translation()
        frame.body().AddInForce(context, p_BoSo_B,
                                SpatialForce(np.asarray(wrench[:3]), np.asarray(wrench[3:])),
                                plant.world_frame(), forces)
    return plant.CalcInverseDynamics(context, np.asarray(qdd), forces)


@pytest.fixture(name="inverse_dynamics")
def inverse_dynamics_fixture():
    """The `inverse_dynamics` helper, as a fixture."""
    return inverse_dynamics


def needs_distribution(name: str):
    """A skip mark for tests that need the Python distribution `name` (the robots extra's
    example-robot-data, icub-models), with the one-line reason and the install command."""
    try:
        importlib.metadata.distribution(name)
        installed = True
    except importlib.metadata.PackageNotFoundError:
        installed = False
    return pytest.mark.skipif(not installed, reason=f"{name} is not installed "
                              f"(pip install -e '.[robots]')")
