"""The nominal standing pose of a described robot.

`set_stance` puts a robot into the stance its description asks for: the Sarcos lower body's
1-D pelvis-pitch search (`drake_hid.robot.model.set_standing_pose`), or, for any other humanoid, the
pose `find_stance` optimises:

    min_q  |q_j - q_nominal|^2 + |quat_WB - quat_guess|^2
    s.t.   each sole flat on z = 0 (orientation = World's), the soles at (0, +-d/2, 0),
           the CoM's x, y over the middle of the two contact rectangles,
           every joint `margin_rad` inside its range,

an inverse-kinematics program (`pydrake.multibody.inverse_kinematics.InverseKinematics`) solved
by Drake's default nonlinear solver, from the nominal joint angles.
"""

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
from pydrake.solvers import (
    ClarabelSolver, IpoptSolver, MathematicalProgram, SnoptSolver, Solve, SolverOptions)

from drake_hid.errors import ModelError
from drake_hid.geometry.orientation import rotation_error
from drake_hid.robot.description import RobotDescription
from drake_hid.robot.model import SARCOS_STANCES, set_standing_pose

# The nonlinear solver's feasibility tolerance [m or rad] (`_polish` then meets the
# equality constraints to 1e-12).
FEASIBILITY_TOLERANCE = 1e-8


def nominal_joint_values(plant, instance, description: RobotDescription) -> dict:
    """Each 1-DoF joint's nominal angle: the description's, else 0, else the middle of its range
    when 0 is outside it (a stance starting guess)."""
    values = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        if joint.num_positions() != 1:
            continue
        low, high = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        value = description.stance.joint_positions.get(joint.name(), 0.0)
        if joint.name() not in description.stance.joint_positions and not low <= 0.0 <= high:
            value = 0.5 * (low + high)
        values[joint.name()] = value
    for name in description.stance.joint_positions:
        if not plant.HasJointNamed(name, instance):
            raise ModelError(f"{description.where()}: stance.joint_positions names {name!r}, "
                             "which is not a joint of the model (or was welded)")
    return values


def _set_joints(plant, context, instance, values):
    for name, value in values.items():
        plant.GetJointByName(name, instance).set_angle(context, value)


def find_stance(plant, context, instance, description: RobotDescription) -> np.ndarray:
    """Optimises the standing pose (module docstring); returns q, and leaves it in `context`.

    Raises:
        ModelError: no pose meets the constraints (naming what the solver reported).
    """
    where = description.where()
    base = plant.GetBodyByName(description.base_link, instance)
    soles = [plant.GetFrameByName(name, instance) for name in description.sole_frames]
    world = plant.world_frame()
    nominal = nominal_joint_values(plant, instance, description)

    # The starting guess: nominal joints, the base turned so that the left sole is aligned with
    # World (a URDF's base frame need not be: iCub's x points backwards), the soles' mean at
    # the origin.
    _set_joints(plant, context, instance, nominal)
    plant.SetFreeBodyPose(context, base, RigidTransform())
    R_BW = soles[0].CalcPoseInWorld(context).rotation().inverse()
    plant.SetFreeBodyPose(context, base, RigidTransform(R_BW, np.zeros(3)))
    p_soles = np.array([frame.CalcPoseInWorld(context).translation() for frame in soles])
    plant.SetFreeBodyPose(context, base, RigidTransform(R_BW, -p_soles.mean(axis=0)))
    separation = description.stance.foot_separation_m or float(abs(p_soles[0, 1] - p_soles[1, 1]))
    q_guess = plant.GetPositions(context).copy()

    ik = InverseKinematics(plant, context, with_joint_limits=False)
    q = ik.q()
    prog = ik.get_mutable_prog()
    margin = description.stance.margin_rad
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    weights = np.zeros(plant.num_positions())
    q_nominal = q_guess.copy()
    for name in nominal:
        joint = plant.GetJointByName(name, instance)
        k = joint.position_start()
        low, high = lower[k] + margin, upper[k] - margin
        if not low <= high:
            raise ModelError(f"{where}: joint {name!r}'s range [{lower[k]}, {upper[k]}] is "
                             f"narrower than twice stance.margin_rad ({margin})")
        prog.AddBoundingBoxConstraint(low, high, q[k])
        weights[k] = 1.0
    # The base's quaternion near the guess's; its position free.
    quaternion = slice(base.floating_positions_start(), base.floating_positions_start() + 4)
    weights[quaternion] = 1.0
    prog.AddQuadraticErrorCost(np.diag(weights), q_nominal, q)
    for side, frame in zip((1.0, -1.0), soles):
        ik.AddOrientationConstraint(world, RotationMatrix(), frame, RotationMatrix(), 0.0)
        p = np.array([0.0, side * separation / 2, 0.0])
        ik.AddPositionConstraint(frame, np.zeros(3), world, p, p)
    # The middle of the two contact rectangles, in World (the soles are World-aligned).
    centres = [np.array([0.5 * (f.contact_x_m[0] + f.contact_x_m[1]),
                         side * separation / 2 + 0.5 * (f.contact_y_m[0] + f.contact_y_m[1])])
               for side, f in zip((1.0, -1.0), description.feet)]
    support_centre = np.mean(centres, axis=0)
    com = prog.NewContinuousVariables(3, "com")
    prog.AddConstraint(ComPositionConstraint(plant, None, world, ik.context()),
                       np.concatenate([q, com]))
    prog.AddBoundingBoxConstraint(support_centre, support_centre, com[:2])
    prog.AddBoundingBoxConstraint(0.0, np.inf, com[2])
    prog.SetInitialGuess(q, q_guess)
    plant.SetPositions(context, q_guess)
    prog.SetInitialGuess(com, plant.CalcCenterOfMassPositionInWorld(context, [instance]))
    options = SolverOptions()
    options.SetOption(SnoptSolver.id(), "Major feasibility tolerance", FEASIBILITY_TOLERANCE)
    options.SetOption(SnoptSolver.id(), "Major optimality tolerance", 1e-8)
    options.SetOption(IpoptSolver.id(), "tol", FEASIBILITY_TOLERANCE)
    result = Solve(prog, solver_options=options)
    if not result.is_success():
        raise ModelError(
            f"{where}: no standing pose found ({result.get_solver_id().name()}: "
            f"{result.get_solution_result()}): both soles flat on the ground "
            f"{separation:.3f} m apart, the CoM over ({support_centre[0]:.3f}, "
            f"{support_centre[1]:.3f}) m, joints {margin} rad inside their ranges. Check "
            "stance.joint_positions (a bent-knee pose near the answer), the feet's contact "
            "rectangles and stance.foot_separation_m")
    q_stance = result.GetSolution(q)
    q_stance[quaternion] /= np.linalg.norm(q_stance[quaternion])
    plant.SetPositions(context, q_stance)
    targets = [np.array([0.0, side * separation / 2, 0.0]) for side in (1.0, -1.0)]
    _polish(plant, context, instance, soles, targets, support_centre)
    return plant.GetPositions(context).copy()


def _polish(plant, context, instance, soles, targets, support_centre, iterations=20):
    """Gauss-Newton steps (least-norm) on the stance's equality constraints: the solver's
    orientation constraint is met only to about the square root of its tolerance (it bounds
    1 - cos of the angle), these steps meet them to 1e-12."""
    world, zero = plant.world_frame(), np.zeros(3)
    for _ in range(iterations):
        errors, rows = [], []
        for frame, p_target in zip(soles, targets):
            X_WS = frame.CalcPoseInWorld(context)
            errors += [rotation_error(np.eye(3), X_WS.rotation().matrix()),
                       p_target - X_WS.translation()]
            rows.append(plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, frame, zero, world, world))
        errors.append(support_centre - plant.CalcCenterOfMassPositionInWorld(context)[:2])
        rows.append(plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, JacobianWrtVariable.kV, world, world)[:2])
        e = np.concatenate(errors)
        if np.max(np.abs(e)) < 1e-12:
            return
        step = np.linalg.lstsq(np.vstack(rows), e, rcond=None)[0]
        plant.SetPositions(context, plant.GetPositions(context)
                           + plant.MapVelocityToQDot(context, step))


def set_stance(plant, context, instance, description: RobotDescription) -> None:
    """Sets the described robot's nominal stance and zero velocity into `context`."""
    if description.stance.method in SARCOS_STANCES:
        set_standing_pose(plant, context, instance,
                          upright=description.stance.method == "sarcos_upright")
        return
    find_stance(plant, context, instance, description)
    plant.SetVelocities(context, instance, np.zeros(plant.num_velocities(instance)))


def place_on_slope(plant, context, instance, slope_rad, sole_frames, margin_rad=0.03,
                   tolerance=1e-12):
    """Moves a flat-ground stance onto the ground tilted by `slope_rad` about World x.

    Each sole gets the flat stance's sole pose rotated about World x by the slope (flat on the
    inclined plane through the origin, same place along the plane); the pelvis keeps its
    orientation (upright, as on flat ground) and the whole-body CoM keeps its horizontal position
    (over the feet). The remaining freedom (pelvis height, leg yaw) goes to the least change of
    the pelvis position and joint angles from the flat stance, with every joint at least
    `margin_rad` inside its range (the ankle roll alone would need the full slope, at its limit).
    Solved by sequential QPs (Clarabel) on the linearised constraints. Velocities are untouched.
    `sole_frames`: the soles' frame names, left first.

    Raises:
        ModelError: no such pose within the joint ranges (the QP fails or does not converge).
    """
    world = plant.world_frame()
    soles = [plant.GetFrameByName(name, instance) for name in sole_frames]
    R_WG = RotationMatrix.MakeXRotation(slope_rad)
    targets = []
    for frame in soles:
        X_WS = frame.CalcPoseInWorld(context)
        targets.append((R_WG @ X_WS.rotation(), R_WG @ X_WS.translation()))
    com_target = plant.CalcCenterOfMassPositionInWorld(context, [instance])[:2].copy()
    q_flat = plant.GetPositions(context).copy()
    lower = plant.GetPositionLowerLimits() + margin_rad
    upper = plant.GetPositionUpperLimits() - margin_rad
    nv = plant.num_velocities()
    # The pelvis rotation (v[0:3]) stays fixed: the free velocities are its translation and joints.
    free = np.arange(3, nv)
    joint_q = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        if joint.num_positions() == 1:
            joint_q[joint.velocity_start()] = joint.position_start()
    zero = np.zeros(3)
    error = np.inf
    for _ in range(100):
        errors, rows = [], []
        for frame, (R_target, p_target) in zip(soles, targets):
            X_WS = frame.CalcPoseInWorld(context)
            errors.append(rotation_error(R_target.matrix(), X_WS.rotation().matrix()))
            errors.append(p_target - X_WS.translation())
            rows.append(plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, frame, zero, world, world))
        errors.append(com_target - plant.CalcCenterOfMassPositionInWorld(context, [instance])[:2])
        rows.append(plant.CalcJacobianCenterOfMassTranslationalVelocity(
            context, [instance], JacobianWrtVariable.kV, world, world)[:2])
        e = np.concatenate(errors)
        error = float(np.max(np.abs(e)))
        if error < tolerance:
            return
        q = plant.GetPositions(context)
        offset = plant.MapQDotToVelocity(context, q - q_flat)[free]
        prog = MathematicalProgram()
        dv = prog.NewContinuousVariables(len(free), "dv")
        # min 1/2 |offset + dv|^2  s.t.  J dv = e, joint limits.
        prog.AddQuadraticCost(np.eye(len(free)), offset, dv, is_convex=True)
        prog.AddLinearEqualityConstraint(np.vstack(rows)[:, free], e, dv)
        for column, v_index in enumerate(free):
            if v_index in joint_q:
                k = joint_q[v_index]
                prog.AddBoundingBoxConstraint(min(lower[k] - q[k], 0.0),
                                              max(upper[k] - q[k], 0.0), dv[column])
        result = ClarabelSolver().Solve(prog)
        if not result.is_success():
            raise ModelError(
                f"place_on_slope: no stance on a {slope_rad} rad slope within the joint ranges "
                f"(margin {margin_rad} rad): {result.get_solution_result()} "
                f"(scenario key ground.slope_rad)")
        step = np.zeros(nv)
        step[free] = result.GetSolution(dv)
        plant.SetPositions(context, q + plant.MapVelocityToQDot(context, step))
    raise ModelError(f"place_on_slope: did not converge on a {slope_rad} rad slope "
                     f"(residual {error:.2e}; scenario key ground.slope_rad)")
