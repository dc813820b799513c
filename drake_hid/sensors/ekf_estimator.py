"""Floating-base state estimation by an invariant extended Kalman filter (IMU + leg kinematics).

The right-invariant EKF of Hartley, Ghaffari, Eustice and Grizzle, "Contact-aided invariant
extended Kalman filtering for robot state estimation" (IJRR 2020), with the IMU biases as extra
states beside the group (their "imperfect" InEKF), and the IMU's orientation reading fused as a
measurement. Chosen over the quaternion EKF of Bloesch et al., "State estimation for legged
robots: consistent fusion of leg kinematics and IMU" (RSS 2012), which fuses the same signals,
because on the group SE_{2+K}(3) the error dynamics of the pelvis and the feet do not depend on
the estimate (only the bias columns do) and the leg-kinematics and orientation measurement
Jacobians are constant: the linearisation is not taken at a wrong estimate, which is what
Hartley et al. show keeps the invariant filter consistent and convergent from large initial
errors where the quaternion EKF's covariance turns overconfident; and constant Jacobians are
less to build per tick.

State: X = (R_WB, v_WB, p_WB, d_1..d_K) with d_k the World position of sole k, plus the gyro
and accelerometer biases. Error: X = exp(xi) X_hat (right-invariant), xi = [xi_R, xi_v, xi_p,
xi_d1.., zeta_gyro, zeta_accel], covariance P (15 + 3 K square).

  propagation (IMU, every tick):  R <- R exp((w - b_g) dt), v <- v + (R (a - b_a) + g) dt,
      p <- p + v dt + (R (a - b_a) + g) dt^2 / 2,  P <- Phi (P + Q dt) Phi^T, Phi = I + A dt;
  a stance sole (measurement):    R_hat h_k(q_joints) - (d_k - p) = xi_dk - xi_p + noise;
  the IMU's orientation R_m:      log(R_m R_hat^T) = xi_R + noise;
  a sole not in stance:           d_k <- p + R h_k, its error and covariance those of p plus
      the kinematics' noise (Hartley's contact augmentation), every tick it swings, so that at
      touch-down it starts where the leg put it.

The math of one tick is one compiled kernel (`ekf_tick`) on preallocated arrays; Drake gives
the soles' positions in the pelvis frame from the joint encoders, and, with
`joint_velocities: stance`, the soles' Jacobians at the same kinematics, on which a second
kernel (`stance_correction`) corrects the joint velocities.
"""

import math

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_hid.compiled import kernel
from drake_hid.errors import ModelError, SignalError
from drake_hid.geometry.kernels import all_finite
from drake_hid.sensors.estimator import EstimatorConfig, declare_step_cache, stance_flags

# Positions in the mean vector: R_WB row-major (9), v (3), p (3), then the soles (3 each), the
# gyro bias (3), the accelerometer bias (3).
_R, _V, _P, _D = 0, 9, 12, 15
# Parameters of the kernel, in this order.
_GYRO_VAR, _ACCEL_VAR, _FOOT_VAR, _GYRO_WALK_VAR, _ACCEL_WALK_VAR, _KIN_VAR, _ORIENT_VAR, \
    _FUSE_ORIENTATION, _NUM_PARAMS = range(9)


def mean_size(num_feet: int) -> int:
    """Entries of the filter's mean vector."""
    return 21 + 3 * num_feet


def error_size(num_feet: int) -> int:
    """Dimension of the filter's error (the covariance is this square)."""
    return 15 + 3 * num_feet


@kernel
def _skew(w, out):
    out[0, 0] = 0.0
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 1] = 0.0
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    out[2, 2] = 0.0


@kernel
def so3_exp(phi, gamma, jacobian):
    """gamma = exp([phi]x) (3, 3) and the left Jacobian of SO(3) at phi (3, 3)."""
    theta2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    theta = math.sqrt(theta2)
    if theta < 1e-6:
        # Taylor series: the closed forms lose their digits
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
        c = 1.0 / 6.0 - theta2 / 120.0
    else:
        s = math.sin(theta)
        a = s / theta
        b = (1.0 - math.cos(theta)) / theta2
        c = (theta - s) / (theta2 * theta)
    # exp = I + a [phi] + b [phi]^2, J_l = I + b [phi] + c [phi]^2, [phi]^2 = phi phi^T - theta^2 I
    skew = np.empty((3, 3))
    _skew(phi, skew)
    for i in range(3):
        for j in range(3):
            square = phi[i] * phi[j] - (theta2 if i == j else 0.0)
            identity = 1.0 if i == j else 0.0
            gamma[i, j] = identity + a * skew[i, j] + b * square
            jacobian[i, j] = identity + b * skew[i, j] + c * square


@kernel
def so3_log(R, out):
    """out = the rotation vector of the rotation matrix R (3, 3), for angles below pi."""
    cosine = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    cosine = min(1.0, max(-1.0, cosine))
    theta = math.acos(cosine)
    vx = 0.5 * (R[2, 1] - R[1, 2])
    vy = 0.5 * (R[0, 2] - R[2, 0])
    vz = 0.5 * (R[1, 0] - R[0, 1])
    if theta < 1e-6:
        scale = 1.0 + theta * theta / 6.0
    else:
        scale = theta / math.sin(theta)
    out[0] = scale * vx
    out[1] = scale * vy
    out[2] = scale * vz


@kernel
def rotation_to_quaternion(R, out):
    """out = the unit quaternion [w, x, y, z] (w >= 0) of the rotation matrix R (3, 3)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, \
            (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, \
            (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, \
            (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, \
            (R[1, 2] + R[2, 1]) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    out[0], out[1], out[2], out[3] = w, x, y, z


@kernel
def quaternion_to_rotation(q, out):
    """out = the rotation matrix (3, 3) of the quaternion q = [w, x, y, z] (normalised here)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@kernel
def ekf_propagate(mean, P, omega, accel, dt, gravity, params, num_feet, Phi, Q, work):
    """One IMU step of the mean (in place) and P <- Phi (P + Q) Phi^T (in place), with
    Phi = I + A dt and Q = G Q_c G^T dt (the noise densities Q_c from params).

    Args:
        mean: (21 + 3 K,) as `mean_size` lays it out; P: (N, N), N = 15 + 3 K.
        omega, accel: the gyro [rad/s] and accelerometer [m/s^2] readings in the pelvis frame.
        dt: step [s]; gravity: g in World (3,); params: the noise parameters.
        Phi, Q, work: scratch, (N, N) each.
    """
    n = 15 + 3 * num_feet  # error size
    bg = 15 + 3 * num_feet  # the gyro bias's place in the mean
    ba = bg + 3
    ib = 9 + 3 * num_feet  # the gyro bias's place in the error
    R = mean[0:9].reshape(3, 3).copy()
    w = omega - mean[bg:bg + 3]
    a = accel - mean[ba:ba + 3]
    # A: the error dynamics (block rows R, v, p, d_k, biases) at the estimate before the step.
    for i in range(n):
        for j in range(n):
            Phi[i, j] = 0.0
            Q[i, j] = 0.0
    S = np.empty((3, 3))
    SR = np.empty((3, 3))
    _skew(gravity, S)
    Phi[3:6, 0:3] = S
    Phi[6:9, 3:6] = np.eye(3)
    Phi[0:3, ib:ib + 3] = -R
    Phi[3:6, ib + 3:ib + 6] = -R
    # [x]x R for x = v, p, d_k: the gyro bias's coupling into the vector states.
    for block in range(1 + 1 + num_feet):
        start = 9 + 3 * block
        row = 3 + 3 * block
        _skew(mean[start:start + 3], S)
        SR[:, :] = S @ R
        Phi[row:row + 3, ib:ib + 3] = -SR
    # Q = G diag(noise) G^T dt: the gyro, accelerometer and sole-velocity noise (each in the
    # pelvis frame) through G = [[-R, 0, 0], [-[v] R, -R, 0], [-[p] R, 0, 0], [-[d_k] R, 0, R]].
    gyro_var, accel_var, foot_var = params[0], params[1], params[2]
    G = work
    for i in range(n):
        for j in range(n):
            G[i, j] = 0.0
    # columns: gyro noise 0:3, accel noise 3:6, foot noise 6:6+3K (in G's first 6 + 3K columns)
    for block in range(1 + 1 + num_feet):
        start = 9 + 3 * block
        row = 3 + 3 * block
        _skew(mean[start:start + 3], S)
        SR[:, :] = S @ R
        G[row:row + 3, 0:3] = -SR
    for k in range(num_feet):
        row = 9 + 3 * k
        G[row:row + 3, 6 + 3 * k:9 + 3 * k] = R
    for i in range(3):
        G[0:3, i] = -R[:, i]
        G[3:6, 3 + i] = -R[:, i]
    noise = np.zeros(n)
    for i in range(3):
        noise[i] = gyro_var
        noise[3 + i] = accel_var
    for k in range(num_feet):
        for i in range(3):
            noise[6 + 3 * k + i] = foot_var
    cols = 6 + 3 * num_feet
    for i in range(ib):
        for j in range(ib):
            total = 0.0
            for c in range(cols):
                total += G[i, c] * noise[c] * G[j, c]
            Q[i, j] = total * dt
    for i in range(3):
        Q[ib + i, ib + i] = params[3] * dt
        Q[ib + 3 + i, ib + 3 + i] = params[4] * dt
    for i in range(n):
        for j in range(n):
            Phi[i, j] = (1.0 if i == j else 0.0) + dt * Phi[i, j]
    work[:, :] = P + Q
    P[:, :] = Phi @ work @ Phi.T
    # The mean.
    a_W = R @ a + gravity
    v = mean[9:12].copy()
    mean[12:15] += v * dt + 0.5 * dt * dt * a_W
    mean[9:12] += a_W * dt
    gamma = np.empty((3, 3))
    jacobian = np.empty((3, 3))
    so3_exp(w * dt, gamma, jacobian)
    mean[0:9] = (R @ gamma).ravel()


@kernel
def ekf_reset_foot(mean, P, k, h_k, kinematics_var):
    """Puts sole k where the legs put it, d_k = p + R h_k, with the error of p plus the
    kinematics' noise (its rows and columns of P those of p)."""
    R = mean[0:9].reshape(3, 3)
    d = 15 + 3 * k
    mean[d:d + 3] = mean[12:15] + R @ h_k
    e = 9 + 3 * k
    n = P.shape[0]
    for i in range(n):
        for j in range(3):
            P[i, e + j] = P[i, 6 + j]
    for j in range(3):
        for i in range(n):
            P[e + j, i] = P[6 + j, i]
    for i in range(3):
        for j in range(3):
            P[e + i, e + j] = P[6 + i, 6 + j]
        P[e + i, e + i] += kinematics_var


@kernel
def ekf_correct(mean, P, h, stance, R_measured, params, num_feet, H):
    """The measurement update (in place) with the stance soles' positions `h` (K, 3) in the
    pelvis frame and, if params says so, the IMU's orientation R_measured (3, 3).

    H: scratch, (3 K + 3, N). Returns the number of measurement rows used."""
    n = P.shape[0]
    R = mean[0:9].reshape(3, 3).copy()
    p = mean[12:15]
    rows = 0
    z = np.zeros(3 * num_feet + 3)
    noise = np.zeros(3 * num_feet + 3)
    H[:, :] = 0.0
    for k in range(num_feet):
        if stance[k] < 0.5:
            continue
        d = mean[15 + 3 * k:18 + 3 * k]
        z[rows:rows + 3] = R @ h[k] - (d - p)
        for i in range(3):
            H[rows + i, 6 + i] = -1.0
            H[rows + i, 9 + 3 * k + i] = 1.0
            noise[rows + i] = params[5]
        rows += 3
    if params[7] > 0.5:
        E = R_measured @ R.T
        so3_log(E, z[rows:rows + 3])
        for i in range(3):
            H[rows + i, i] = 1.0
            noise[rows + i] = params[6]
        rows += 3
    if rows == 0:
        return 0
    Hm = H[:rows]
    PHt = P @ Hm.T
    S = Hm @ PHt
    for i in range(rows):
        S[i, i] += noise[i]
    # K = P H^T S^-1 (S symmetric)
    K = np.linalg.solve(S, PHt.T).T
    delta = K @ z[:rows]
    # P - K S K^T = P - K (P H^T)^T, symmetrised (S is at least the measurement noise, so
    # well conditioned; the Joseph form cost twice as much for the same figures)
    P[:, :] -= K @ PHt.T
    for i in range(n):
        for j in range(i + 1, n):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = s
            P[j, i] = s
    # X <- exp(delta) X, biases += their corrections.
    gamma = np.empty((3, 3))
    jacobian = np.empty((3, 3))
    so3_exp(delta[0:3], gamma, jacobian)
    mean[0:9] = (gamma @ R).ravel()
    for block in range(2 + num_feet):
        start = 9 + 3 * block
        err = 3 + 3 * block
        mean[start:start + 3] = gamma @ mean[start:start + 3] + jacobian @ delta[err:err + 3]
    bias = 15 + 3 * num_feet
    mean[bias:bias + 6] += delta[9 + 3 * num_feet:15 + 3 * num_feet]
    return rows


@kernel
def ekf_tick(mean, P, flags, omega, accel, h, stance, quaternion, dt, gravity, params,
             num_feet, scratch, H, R_measured, out_quaternion, out_omega_W):
    """One tick of the filter, in place on mean, P and flags: propagate with the IMU (unless
    this is the first tick), reset the soles not in stance, correct with the stance soles and
    the orientation reading; then out_quaternion = the pelvis's [w, x, y, z] and out_omega_W =
    R (omega - b_g). scratch: (3, N, N); H: (3 K + 3, N); R_measured: (3, 3).

    Returns 0 after the tick; 1, changing nothing, if an input is not finite; 2, changing
    nothing, if the orientation reading is all zeros (the IMU's output before its first
    sample)."""
    total = 0.0
    nonzero = False
    for i in range(4):
        total += quaternion[i]
        nonzero = nonzero or quaternion[i] != 0.0
    for i in range(3):
        total += omega[i] + accel[i]
    for k in range(num_feet):
        total += h[k, 0] + h[k, 1] + h[k, 2]
    if not math.isfinite(total):
        return 1
    if not nonzero:
        return 2
    if flags[0] > 0.5:
        ekf_propagate(mean, P, omega, accel, dt, gravity, params, num_feet, scratch[0],
                      scratch[1], scratch[2])
    flags[0] = 1.0
    for k in range(num_feet):
        if stance[k] < 0.5:
            ekf_reset_foot(mean, P, k, h[k], params[5])
    quaternion_to_rotation(quaternion, R_measured)
    ekf_correct(mean, P, h, stance, R_measured, params, num_feet, H)
    for k in range(num_feet):
        flags[1 + k] = 1.0 if stance[k] > 0.5 else 0.0
    R = mean[0:9].reshape(3, 3)
    rotation_to_quaternion(R, out_quaternion)
    bias = 15 + 3 * num_feet
    out_omega_W[:] = R @ (omega - mean[bias:bias + 3])
    return 0


# The point of a sole frame whose velocity the stance correction holds at zero: its origin.
_SOLE_ORIGIN = np.zeros(3)


def sole_chains(plant, base, soles) -> np.ndarray:
    """The velocity indices of the joints between the floating base body `base` and each sole,
    (K, m) with m the longest chain's length and -1 after a shorter chain's last index: the
    only columns of a sole's Jacobian that are not zero besides the base's six. Raises
    ModelError where a sole does not hang from `base` or two soles share a joint (then their
    problems are not separate, as `stance_correction` solves them)."""
    joint_of_child = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        joint_of_child[joint.child_body().index()] = joint
    chains, owner = [], {}
    for sole in soles:
        columns, body = [], sole.body()
        while body.index() != base.index():
            joint = joint_of_child.get(body.index())
            if joint is None:
                raise ModelError(f"the stance correction needs sole frame {sole.name()!r} "
                                 f"below the floating base {base.name()!r}; its body "
                                 f"{sole.body().name()!r} is not")
            start = joint.velocity_start()
            columns[:0] = range(start, start + joint.num_velocities())
            body = joint.parent_body()
        for column in columns:
            if column in owner:
                raise ModelError(
                    f"the stance correction solves each sole's legs apart, but sole frames "
                    f"{owner[column]!r} and {sole.name()!r} share the joint of velocity "
                    f"{column}")
            owner[column] = sole.name()
        chains.append(columns)
    table = np.full((len(chains), max(map(len, chains), default=0)), -1, dtype=np.int64)
    for k, columns in enumerate(chains):
        table[k, :len(columns)] = columns
    return table


@kernel
def stance_correction(J, v, R, stance, chains, u, residuals, L, y):
    """The least change to v's joint entries (in place) that makes J[6k:6k+6] u = 0 for every
    stance sole k (stance[k] > 0.5), u = v with the base's angular and translational velocity
    (v[0:3], v[3:6], in World) rotated by R^T: J are the soles' Jacobians with the floating
    base at the World origin unrotated, and R the base's orientation, so that J u is the soles'
    spatial velocity at v expressed in the base frame (R = I for Jacobians taken at the base's
    pose). Each sole's rows have non-zero joint columns only on its
    chain (`sole_chains`), and the chains share none, so the minimum-norm least-squares
    problem of all stance soles (numpy's `lstsq` on the stacked joint columns) is one such
    problem per sole on its chain's block A (6 x m): the change A^T (A A^T)^-1 r with
    r = J[6k:6k+6] u, by a Cholesky factor of A A^T. Where A has not full row rank (the
    factor's pivot <= 1e-12 of the largest diagonal: a straight leg, or a chain of fewer than
    six joints), that sole's problem is numpy's minimum-norm `lstsq` on A instead; a sole with
    no joint above the base is left alone. u (nv), residuals (K x 6), L (6 x 6) and y (6) are
    working space (`stance_work`)."""
    u[:] = v
    u[0:3] = R.T @ v[0:3]
    u[3:6] = R.T @ v[3:6]
    residuals[:] = 0.0
    for k in range(stance.size):
        if stance[k] > 0.5:
            residuals[k] = J[6 * k:6 * k + 6] @ u
    for k in range(stance.size):
        if stance[k] <= 0.5:
            continue
        m = 0
        while m < chains.shape[1] and chains[k, m] >= 0:
            m += 1
        if m == 0:
            continue
        row0 = 6 * k
        # L L^T = A A^T, lower triangle
        full_rank = True
        scale = 0.0
        for i in range(6):
            for j in range(i + 1):
                total = 0.0
                for c in range(m):
                    total += J[row0 + i, chains[k, c]] * J[row0 + j, chains[k, c]]
                L[i, j] = total
            scale = max(scale, L[i, i])
        for j in range(6):
            pivot = L[j, j]
            for c in range(j):
                pivot -= L[j, c] * L[j, c]
            if pivot <= 1e-12 * scale:
                full_rank = False
                break
            L[j, j] = math.sqrt(pivot)
            for i in range(j + 1, 6):
                total = L[i, j]
                for c in range(j):
                    total -= L[i, c] * L[j, c]
                L[i, j] = total / L[j, j]
        if full_rank:
            for i in range(6):             # L z = r
                total = residuals[k, i]
                for c in range(i):
                    total -= L[i, c] * y[c]
                y[i] = total / L[i, i]
            for i in range(5, -1, -1):     # L^T y = z
                total = y[i]
                for c in range(i + 1, 6):
                    total -= L[c, i] * y[c]
                y[i] = total / L[i, i]
            for c in range(m):             # v -= A^T y
                total = 0.0
                for i in range(6):
                    total += J[row0 + i, chains[k, c]] * y[i]
                v[chains[k, c]] -= total
        else:
            block = np.empty((6, m))
            for c in range(m):
                block[:, c] = J[row0:row0 + 6, chains[k, c]]
            change = np.linalg.lstsq(block, residuals[k], max(6, m) * 2.220446049250313e-16)[0]
            for c in range(m):
                v[chains[k, c]] -= change[c]


def sole_jacobians(plant, context, soles, stance, J) -> None:
    """J[6k:6k+6] = sole k's spatial velocity Jacobian (kV; in World, about its origin) at
    `context`'s positions, for every sole with stance[k] > 0.5."""
    world = plant.world_frame()
    for k, (sole, standing) in enumerate(zip(soles, stance)):
        if standing > 0.5:
            J[6 * k:6 * k + 6] = plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, sole, _SOLE_ORIGIN, world, world)


def stance_joint_velocities(plant, context, soles, chains, stance, x, nq) -> None:
    """Corrects the joint velocities of x = [q; v] (in place), by the least change, so that
    every sole with stance[k] > 0.5 is still at x's base velocity: J_q v_q = -J_b v_b, with
    the soles' spatial velocity Jacobians (about their origins) at x's positions and the
    floating base's quaternion and six velocities (angular, translational, in World) first in
    q and v. It takes the Jacobians as the estimator's step does: `context` (`plant`'s) gets
    x's joint positions with the base at the World origin, unrotated, and x's base velocity
    is rotated into the base frame (`stance_correction`). `chains` is `sole_chains`."""
    q = x[:nq].copy()
    q[0:7] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant.SetPositions(context, q)
    correct_at_base_origin(plant, context, soles, chains, np.asarray(stance, dtype=float),
                           x[0:4], x[nq:], stance_work(plant.num_velocities(), len(soles)))


def stance_work(nv, num_soles):
    """The stance correction's working space for nv velocities and num_soles soles: the
    soles' Jacobians (6 K x nv), the base's rotation (3 x 3), then `stance_correction`'s u,
    residuals, L and y."""
    return (np.zeros((6 * num_soles, nv)), np.empty((3, 3)), np.empty(nv),
            np.empty((num_soles, 6)), np.empty((6, 6)), np.empty(6))


def correct_at_base_origin(plant, context, soles, chains, stance, quaternion, v, work) -> None:
    """`stance_joint_velocities`' correction of v (in place) with `context` already at the
    joints' positions and the base at the World origin, unrotated; `quaternion` is the base's
    [w, x, y, z]; `work` is `stance_work`'s."""
    J, R, u, residuals, L, y = work
    sole_jacobians(plant, context, soles, stance, J)
    quaternion_to_rotation(quaternion, R)
    stance_correction(J, v, R, stance, chains, u, residuals, L, y)


class InvariantEkfEstimator(LeafSystem):
    """Estimates [q; v] of the floating-base robot by an invariant EKF on the IMU (gyro,
    accelerometer, orientation reading) and the stance soles' positions from leg kinematics.

    The ports are `StateEstimator`'s plus the accelerometer:
    Input ports:
        joint_state: measured [q_j; v_j] of the actuated joints, actuator order (2 n).
        imu_orientation: quaternion [w, x, y, z] of the pelvis in World (4).
        imu_angular_velocity: the pelvis angular velocity in the pelvis frame [rad/s] (3).
        imu_linear_acceleration: the IMU's specific force in the pelvis frame [m/s^2] (3)
            (reads +9.81 up at rest).
        references: the controller's reference vector (its contact flags say which feet stand).
        foot_wrenches: optional, the feet's F/T readings [torque; force] in their sensor
            frames, 6 per foot; gates the flags as `StateEstimator` does
            (`estimator.stance_force_threshold_n`).
    Output port:
        estimated_state: [q; v] in the plant's layout: the pelvis pose and velocity from the
            filter (angular velocity: the gyro minus its estimated bias), the joints from the
            joint sensors. `output: direct` computes it from this tick's inputs, `held` is the
            last update's.

    The filter's mean and covariance and which feet stood are discrete state; the periodic
    update advances them with the step the direct output computes (a cache entry of the
    Context, on the inputs, the state and the time), so a copied or reset Context carries the
    filter with it. The IMU is taken at the pelvis origin with the pelvis's axes (as
    `drake_hid.sim.builder` mounts it). With no foot in stance the filter runs on the IMU
    alone.

    Args:
        plant: A finalized MultibodyPlant of the robot (the controller's copy will do); the
            system keeps a Context of it for the leg kinematics.
        robot: The `RobotQuantities` of that plant (joint indices, sole frames).
        config: `EstimatorConfig`, its `ekf` block the noise model.
        initial_state: The state at the start: the filter's prior mean.
        reference_layout: Layout of the `references` input.
    """

    def __init__(self, plant, robot, config: EstimatorConfig, initial_state, reference_layout):
        super().__init__()
        config.validate()
        self.config = config
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.base = robot.base
        self.soles = robot.foot_frames
        self.contact_slice = reference_layout.contact
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self._stance_velocities = config.joint_velocities == "stance"
        self._chains = sole_chains(plant, self.base, self.soles) if self._stance_velocities \
            else None
        self._stance_work = stance_work(self.nv, len(self.soles))
        self._q_index = np.asarray(robot.actuated_q)
        self._v_index = np.asarray(robot.actuated_v)
        n = len(self._q_index)
        nf = self._num_feet = len(self.soles)
        self._initial_state = np.array(initial_state, dtype=float)
        self._gravity = np.array(plant.gravity_field().gravity_vector(), dtype=float)
        self._dt = float(config.update_period)
        noise = config.ekf
        dt = self._dt
        params = np.zeros(_NUM_PARAMS)
        # per-sample standard deviations -> continuous densities (sigma^2 dt)
        params[_GYRO_VAR] = noise.gyro_noise_std ** 2 * dt
        params[_ACCEL_VAR] = noise.accelerometer_noise_std ** 2 * dt
        params[_FOOT_VAR] = noise.foot_velocity_noise ** 2
        params[_GYRO_WALK_VAR] = noise.gyro_bias_random_walk ** 2
        params[_ACCEL_WALK_VAR] = noise.accelerometer_bias_random_walk ** 2
        params[_KIN_VAR] = noise.kinematics_noise_m ** 2
        params[_ORIENT_VAR] = noise.orientation_noise_std ** 2
        params[_FUSE_ORIENTATION] = 1.0 if noise.fuse_orientation else 0.0
        self._params = params

        # The prior: the initial state, the soles where it puts them, no bias.
        plant.SetPositionsAndVelocities(self.context, self._initial_state)
        X_WB = self.base.EvalPoseInWorld(self.context)
        mean = np.zeros(mean_size(nf))
        mean[_R:_R + 9] = X_WB.rotation().matrix().ravel()
        mean[_V:_V + 3] = self._initial_state[self.nq + 3:self.nq + 6]
        mean[_P:_P + 3] = X_WB.translation()
        for k, frame in enumerate(self.soles):
            mean[_D + 3 * k:_D + 3 * k + 3] = frame.CalcPoseInWorld(self.context).translation()
        ne = error_size(nf)
        std = np.concatenate([
            [noise.initial_orientation_std] * 3, [noise.initial_velocity_std] * 3,
            [noise.initial_position_std] * 3, [noise.initial_position_std] * (3 * nf),
            [noise.initial_gyro_bias_std] * 3, [noise.initial_accelerometer_bias_std] * 3])
        covariance = np.diag(std ** 2)
        # [initialised (1), stood last tick (nf)]
        flags = np.zeros(1 + nf)

        # Scratch of the kernels and of the output, allocated once.
        self._mean = np.empty_like(mean)
        self._covariance = np.empty((ne, ne))
        self._flags = np.empty_like(flags)
        self._scratch = np.empty((3, ne, ne))
        self._omega_W = np.empty(3)
        self._H = np.empty((3 * nf + 3, ne))
        self._h = np.empty((nf, 3))
        self._R_measured = np.empty((3, 3))
        self._quaternion = np.empty(4)
        self._contact = np.zeros(nf)
        self._q_kinematics = self._initial_state[:self.nq].copy()
        # the pelvis at the World origin: the soles' World poses are then in the pelvis frame
        self._q_kinematics[0:7] = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

        self.joint_port = self.DeclareVectorInputPort("joint_state", 2 * n)
        self.orientation_port = self.DeclareVectorInputPort("imu_orientation", 4)
        self.gyro_port = self.DeclareVectorInputPort("imu_angular_velocity", 3)
        self.accelerometer_port = self.DeclareVectorInputPort("imu_linear_acceleration", 3)
        self.references_port = self.DeclareVectorInputPort("references",
                                                           reference_layout.size)
        self.foot_wrenches_port = self.DeclareVectorInputPort("foot_wrenches", 6 * nf)
        self._state_index = self.DeclareDiscreteState(self._initial_state)
        self._mean_index = self.DeclareDiscreteState(mean)
        self._covariance_index = self.DeclareDiscreteState(covariance.ravel())
        self._flags_index = self.DeclareDiscreteState(flags)
        tickets = {self.input_port_ticket(port.get_index()) for port in (
            self.joint_port, self.orientation_port, self.gyro_port,
            self.accelerometer_port, self.references_port, self.foot_wrenches_port)}
        tickets |= {self.discrete_state_ticket(index) for index in (
            self._mean_index, self._covariance_index, self._flags_index)}
        tickets.add(self.time_ticket())
        self._step_entry = declare_step_cache(
            self, "filter step", (self.nq + self.nv, mean.size, ne * ne, flags.size),
            self._step_of, tickets)
        if config.output == "held":
            self.DeclareStateOutputPort("estimated_state", self._state_index)
        else:
            self.DeclareVectorOutputPort("estimated_state", self.nq + self.nv,
                                         self._calc_output,
                                         prerequisites_of_calc={self._step_entry.ticket()})
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)

    def covariance(self, context) -> np.ndarray:
        """The filter's covariance in `context`, shape (15 + 3 K, 15 + 3 K): errors of the
        orientation [rad], velocity [m/s], position [m], soles [m], gyro bias [rad/s],
        accelerometer bias [m/s^2], in that order (World-aligned, right-invariant)."""
        ne = error_size(self._num_feet)
        return context.get_discrete_state(self._covariance_index).value().reshape(ne, ne)

    def mean(self, context) -> np.ndarray:
        """The filter's mean in `context`: R_WB row-major (9), v_WB (3), p_WB (3), soles
        (3 K), gyro bias (3), accelerometer bias (3)."""
        return context.get_discrete_state(self._mean_index).value()

    def _step_of(self, context):
        """`step` on `context`'s inputs, filter state and time."""
        state = context.get_discrete_state()
        return self.step(context.get_time(), self.joint_port.Eval(context),
                         self.orientation_port.Eval(context), self.gyro_port.Eval(context),
                         self.accelerometer_port.Eval(context),
                         stance_flags(self, context, self._contact),
                         state.get_value(self._mean_index),
                         state.get_value(self._covariance_index),
                         state.get_value(self._flags_index))

    def _evaluate(self, context):
        """(estimate, mean, covariance (flat), flags) after this tick: the Context's cached
        filter step (arrays of its cache; copy to keep)."""
        return self._step_entry.EvalAbstract(context).get_value()

    def _calc_output(self, context, output):
        output.SetFromVector(self._evaluate(context)[0])

    def _update(self, context, discrete_state):
        x, mean, covariance, flags = self._evaluate(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(x)
        discrete_state.get_mutable_vector(self._mean_index).SetFromVector(mean)
        discrete_state.get_mutable_vector(self._covariance_index).SetFromVector(
            covariance.ravel())
        discrete_state.get_mutable_vector(self._flags_index).SetFromVector(flags)
        return EventStatus.Succeeded()

    def _check_finite(self, t, values):
        for name, value in values:
            if not np.all(np.isfinite(value)):
                raise SignalError(f"state estimator input {name} is not finite at t = {t}: "
                                  f"{value}")

    def step(self, t, joints, quaternion, gyro, accel, contact, mean, covariance, flags):
        """One filter step: returns ([q; v], mean, covariance (flat), flags) after it, in
        arrays the system owns (copy to keep); pure in its arguments."""
        m, P, f = self._mean, self._covariance, self._flags
        m[:] = mean
        P.ravel()[:] = covariance
        f[:] = flags
        x = self._initial_state.copy()
        n = len(self._q_index)
        q_kin = self._q_kinematics
        q_kin[self._q_index] = joints[:n]
        h = self._h
        correct = self._stance_velocities and contact.max() > 0.5
        if all_finite(joints):
            self.plant.SetPositions(self.context, q_kin)
            for k, frame in enumerate(self.soles):
                h[k] = frame.CalcPoseInWorld(self.context).translation()
        else:
            h[:] = np.nan
        status = ekf_tick(m, P, f, gyro, accel, h, contact, quaternion, self._dt,
                          self._gravity, self._params, self._num_feet, self._scratch, self._H,
                          self._R_measured, self._quaternion, self._omega_W)
        if status == 1:
            inputs = (("joint_state", joints), ("imu_orientation", quaternion),
                      ("imu_angular_velocity", gyro), ("imu_linear_acceleration", accel))
            self._check_finite(t, inputs)
            # every entry finite, but the tick's sums of them are not: entries so large that
            # adding them overflows (no sensor reads that), or sole positions the kinematics
            # could not give
            raise SignalError(
                f"state estimator inputs at t = {t} are finite but too large to sum (entries "
                f"up to {max(float(np.max(np.abs(v))) for _, v in inputs):.3g}; "
                f"sole positions {h.tolist()}): each input must be a sensor reading, far "
                f"below 1e300 in magnitude")
        if status == 2:
            # The sensors' outputs before their initialization events ran: the prior.
            return x, m, P.ravel(), f
        nq = self.nq
        x[0:4] = self._quaternion
        x[4:7] = m[_P:_P + 3]
        x[self._q_index] = joints[:n]
        x[nq:nq + 3] = self._omega_W
        x[nq + 3:nq + 6] = m[_V:_V + 3]
        x[nq + self._v_index] = joints[n:]
        if correct:
            # the Jacobians in the kinematics context the soles' positions came from (the
            # pelvis at the World origin), and the rotation x's quaternion gives
            correct_at_base_origin(self.plant, self.context, self.soles, self._chains, contact,
                                   self._quaternion, x[nq:], self._stance_work)
        return x, m, P.ravel(), f
