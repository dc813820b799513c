"""Checks the planar model against the full Drake plant (14 DoF, torso welded).

    python docs/studies/push_capture/validate.py --log tf.npz

1. Inverse dynamics at random sagittal states (both legs equal, feet flat on the ground, with
   and without the push): the planar joint torques, ground force and ground moment against
   MultibodyPlant.CalcInverseDynamics, the ground wrench split equally between the soles.
2. CoM position, CoM velocity and centroidal angular momentum at the same states.
3. The same centroidal quantities at the logged states the optimisation starts from, where the
   robot is only nearly planar (tolerances set by how far it is from planar).
Prints each check's error and tolerance; exits with status 1 if any check fails.
"""

import argparse
import sys

import numpy as np
from drake_hid.robot import model as hid_model
from drake_hid.robot import planar as planar_model
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

import initial_state

TOLERANCES = dict(torque=1e-6, force=1e-6, centroidal=1e-9)
# Logged states: CoM [m], CoM velocity [m/s], angular momentum [kg m^2/s]. The logged feet tilt
# and rock slightly on their compliant contacts (sole pitch ~5e-4 rad, pitch rate 3.5e-3 rad/s at
# 1.04 s), which the planar model leaves out; the velocity and momentum bounds are ~2 % of what
# the push itself changes (0.21 m/s, 3.5 kg m^2/s).
LOGGED_TOLERANCES = dict(com=1e-3, com_velocity=5e-3, momentum=5e-2)


def set_planar(plant, context, model, q, v, a):
    """Puts the full plant in the planar state (both legs at q, v; other joints 0; soles flat,
    their origins at world x = z = 0). Returns the full vdot [rad/s^2, m/s^2] for accelerations a.
    """
    pelvis = plant.GetBodyByName(hid_model.BASE_LINK)
    for side in hid_model.SIDES:
        for j, name in enumerate(planar_model.JOINTS):
            joint = plant.GetJointByName(f"{side}_{name}")
            joint.set_angle(context, q[j])
            joint.set_angular_rate(context, v[j])
    hip = model.hip(q, v, a)
    pitch = planar_model.upper_pitch(model.params, q)
    pitch_rate = planar_model.upper_pitch(model.params, v)
    # the pelvis origin is on the hip axis (checked in main)
    plant.SetFreeBodyPose(context, pelvis,
                          RigidTransform(RotationMatrix.MakeYRotation(pitch), [hip[0], 0, hip[1]]))
    plant.SetFreeBodySpatialVelocity(context, pelvis, SpatialVelocity([0, pitch_rate, 0],
                                                                      [hip[2], 0, hip[3]]))
    vdot = np.zeros(plant.num_velocities())
    base = pelvis.floating_velocities_start_in_v()     # [w_WP, v_WPo] in world
    vdot[base + 1] = planar_model.upper_pitch(model.params, a)
    vdot[base + 3], vdot[base + 5] = hip[4], hip[5]
    for side in hid_model.SIDES:
        for j, name in enumerate(planar_model.JOINTS):
            vdot[plant.GetJointByName(f"{side}_{name}").velocity_start()] = a[j]
    return vdot


def full_inverse_dynamics(plant, context, vdot, f_push_x):
    """Full-plant inverse dynamics with the ground wrench split equally between the soles.

    Returns (planar, residual): planar = (6,) AFE, KFE, HFE torques summed over both legs,
    ground Fx, Fz and moment about y at the soles' origins, summed [N, N m]; residual = the
    largest |.| of what the split leaves unexplained (base rows it does not use, right - left
    joint torques), which is 0 for a planar state.
    """
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    torso = plant.GetBodyByName(hid_model.TORSO_LINK)
    p_push = torso.EvalPoseInWorld(context).rotation() @ np.array(planar_model.PUSH_POINT_TORSO)
    f_push = np.array([f_push_x, 0, 0])
    torso.AddInForceInWorld(context, SpatialForce(np.cross(p_push, f_push), f_push), forces)
    tau = plant.CalcInverseDynamics(context, vdot, forces)
    jacobians = [plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, plant.GetFrameByName(f), np.zeros(3),
        plant.world_frame(), plant.world_frame()) for f in hid_model.SOLE_FRAMES]
    base = plant.GetBodyByName(hid_model.BASE_LINK).floating_velocities_start_in_v()
    rows = base + np.arange(6)
    wrench_rows = [1, 3, 5]                  # per-sole (moment y, force x, force z), in world
    coupling = sum(J[wrench_rows][:, rows].T for J in jacobians)     # 6 x 3
    w = np.linalg.lstsq(coupling, tau[rows], rcond=None)[0]
    wrench = np.zeros(6)
    wrench[wrench_rows] = w
    actuated = [tau - J.T @ wrench for J in jacobians]
    joint_torque = []
    for side, u in zip(hid_model.SIDES, actuated):
        joint_torque.append([u[plant.GetJointByName(f"{side}_{n}").velocity_start()]
                             for n in planar_model.JOINTS])
    joint_torque = np.array(joint_torque)
    residual = max(np.abs(coupling @ w - tau[rows]).max(),
                   np.abs(joint_torque[0] - joint_torque[1]).max())
    return np.r_[joint_torque.sum(0), 2 * w[1], 2 * w[2], 2 * w[0]], residual


def full_centroidal(plant, context, instance):
    """(5,): CoM x, z from the soles' mean [m], CoM velocity x, z [m/s], angular momentum
    about the CoM, y [kg m^2/s], of the full plant."""
    com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
    com_velocity = plant.CalcCenterOfMassTranslationalVelocityInWorld(context, [instance])
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(context, [instance], com)
    soles = np.mean([plant.GetFrameByName(f).CalcPoseInWorld(context).translation()
                     for f in hid_model.SOLE_FRAMES], axis=0)
    return np.r_[(com - soles)[[0, 2]], com_velocity[[0, 2]], momentum.rotational()[1]]


def check(name, error, tolerance, failures):
    """Prints one check; records a failure."""
    ok = error <= tolerance
    print(f"  {'ok  ' if ok else 'FAIL'} {name:<58s} {error:9.2e} (tolerance {tolerance:.0e})")
    if not ok:
        failures.append(name)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--log", default="tf.npz", help="run log (.npz) [%(default)s]")
    parser.add_argument("--time", type=float, nargs="+", default=[1.0, 1.04],
                        help="logged times to compare at [s] [%(default)s]")
    parser.add_argument("--samples", type=int, default=20, help="random states [%(default)s]")
    args = parser.parse_args()
    plant, instance = planar_model.make_plant()
    params = planar_model.read_params(plant)
    model = planar_model.PlanarModel(params)
    context = plant.CreateDefaultContext()
    failures = []

    print("model parameters (read from the URDF through Drake; both legs summed):")
    for name, (m, c, inertia) in params.links.items():
        print(f"  {name:<6s} mass {m:7.3f} kg  CoM (x, z) ({c[0]:+.4f}, {c[1]:+.4f}) m from "
              f"{planar_model.LINK_ORIGIN_JOINT[name][2:]}  Iyy {inertia:.5f} kg m^2")
    print(f"  heights sole-AFE {params.h_ankle} AFE-KFE {params.l_shank} KFE-HFE "
          f"{params.l_thigh} m; push point {params.push_point} m from the hip; total mass "
          f"{params.mass:.3f} kg")
    for label, values in (("axis y", params.axis_y), ("rotor inertia", params.reflected_inertia),
                          ("torque limit", params.tau_max), ("q lower", params.q_lower),
                          ("q upper", params.q_upper), ("v max", params.v_max)):
        print(f"  {label:<14s} (AFE, KFE, HFE) {values}")
    hip_in_pelvis = plant.GetJointByName("L_HFE").frame_on_parent().GetFixedPoseInBodyFrame()
    check("pelvis origin on the hip axis (x, z) [m]",
          np.abs(hip_in_pelvis.translation()[[0, 2]]).max(), 1e-12, failures)

    print(f"1-2. {args.samples} random sagittal states (q nominal +- 0.3 rad, v +- 2 rad/s, "
          "a +- 20 rad/s^2; push -287.88 N on every other one):")
    rng = np.random.default_rng(0)
    q_nominal = np.array([0.3434, 0.6981, 0.1180])
    errors = dict(torque=0.0, force=0.0, centroidal=0.0, split=0.0, sole=0.0)
    for sample in range(args.samples):
        q = np.clip(q_nominal + rng.uniform(-0.3, 0.3, 3), params.q_lower, params.q_upper)
        v, a = rng.uniform(-2, 2, 3), rng.uniform(-20, 20, 3)
        f_push_x = -287.88 if sample % 2 else 0.0
        vdot = set_planar(plant, context, model, q, v, a)
        full, residual = full_inverse_dynamics(plant, context, vdot, f_push_x)
        planar = model.outputs(q, v, a, f_push_x)
        errors["torque"] = max(errors["torque"], np.abs(planar[:3] - full[:3]).max())
        errors["force"] = max(errors["force"], np.abs(planar[3:] - full[3:]).max())
        errors["split"] = max(errors["split"], residual)
        errors["centroidal"] = max(errors["centroidal"], np.abs(
            model.centroidal(q, v) - full_centroidal(plant, context, instance)).max())
        for frame in hid_model.SOLE_FRAMES:
            X = plant.GetFrameByName(frame).CalcPoseInWorld(context)
            errors["sole"] = max(errors["sole"], abs(X.translation()[0]), abs(X.translation()[2]),
                                 np.abs(X.rotation().matrix() - np.eye(3)).max())
    check("soles flat at x = z = 0 in the full plant [m, -]", errors["sole"], 1e-12, failures)
    check("equal-split residual (unused base rows, right - left) [N, N m]", errors["split"],
          1e-6, failures)
    check("joint torques, planar vs CalcInverseDynamics [N m]", errors["torque"],
          TOLERANCES["torque"], failures)
    check("ground force Fx, Fz [N] and moment tau_y [N m]", errors["force"],
          TOLERANCES["force"], failures)
    check("CoM, CoM velocity, angular momentum about the CoM [SI]", errors["centroidal"],
          TOLERANCES["centroidal"], failures)

    print(f"3. logged states of {args.log} (full state set as logged):")
    state_time, state, _ = initial_state.load_log(args.log)
    for t in args.time:
        t_sample = initial_state.set_logged_state(plant, context, state_time, state, t)
        q, v = initial_state.planar_state(plant, context)
        deviation = initial_state.planarity(plant, context)
        print(f"  t = {t_sample:.3f} s: q {np.round(q, 5)}, v {np.round(v, 4)}; off-planar: "
              + ", ".join(f"{k} {x:.1e}" for k, x in deviation.items()))
        error = np.abs(model.centroidal(q, v) - full_centroidal(plant, context, instance))
        check(f"t = {t_sample:.2f} s CoM x, z [m]", error[:2].max(), LOGGED_TOLERANCES["com"],
              failures)
        check(f"t = {t_sample:.2f} s CoM velocity x, z [m/s]", error[2:4].max(),
              LOGGED_TOLERANCES["com_velocity"], failures)
        check(f"t = {t_sample:.2f} s angular momentum about the CoM, y [kg m^2/s]", error[4],
              LOGGED_TOLERANCES["momentum"], failures)
    print("all checks passed" if not failures else f"{len(failures)} checks FAILED")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
