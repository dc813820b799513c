"""Can the planar model capture the logged push with its feet flat? Direct transcription.

    python docs/studies/push_capture/capture.py --log tf.npz --objective heel --out results/heel

Decision variables at each knot: q, v, a (AFE, KFE, HFE; both legs merged) and two scalars,
x_heel (the CoP's heel bound) and alpha (a scale on the push). The acceleration is piecewise
linear in time and q, v are its exact integrals. At every knot and at every interval's midpoint
the inverse dynamics must respect the joint torque limits, a unilateral normal force (>= fz_min),
the friction cone and the CoP interval [x_heel, x_toe]. The start is the logged state at
t_start (the push's start, or after its end); the motion must come to rest (v = a = 0) at the
horizon. Objectives: "heel" maximises x_heel (the CoP needed furthest back is as small as can
be), "alpha" maximises the push scale with x_heel fixed, "feasible" only finds a motion.
After solving, the solution is also checked on a grid 10 times finer than the knots.
"""

import argparse
import json
import pathlib
import time

import numpy as np
from drake_hid.robot import model as hid_model
from drake_hid.robot import planar as planar_model
from pydrake import math as pydrake_math
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

import initial_state

ACCELERATION_WEIGHT = 1e-6      # regulariser, per s and (rad/s^2)^2
ACCELERATION_BOUND = 500.0      # |a| [rad/s^2], only to keep the solver in a sane region
CONSTRAINT_ROWS = 11


def default_cop_interval():
    """The controller's CoP interval in x in the sole frame [m]: the region from the heel of
    length COP_REGION_LENGTH, shrunk by COP_SHRINK_FACTOR about its middle (drake_hid.robot.model)."""
    middle = hid_model.FOOT_HEEL_X + hid_model.COP_REGION_LENGTH / 2
    half = hid_model.COP_SHRINK_FACTOR * hid_model.COP_REGION_LENGTH / 2
    return middle - half, middle + half


def time_grid(horizon, push_duration, push_knots, knots):
    """Knot times from t_start [s]: push_knots + 1 knots over [0, push_duration], a second knot
    at push_duration (an interval of length 0, where the push force and the accelerations may
    jump) and `knots` more up to the horizon. Returns (t (N,), during (N,): 1 on the first
    push_knots + 1 knots, else 0); the grid is the same whether the push acts in it or not.
    """
    during = np.linspace(0, push_duration, push_knots + 1)
    after = np.linspace(push_duration, horizon, knots + 1)
    return np.r_[during, after], np.r_[np.ones(push_knots + 1), np.zeros(knots + 1)]


def interpolation(h, s):
    """(9, 12) matrix: (q, v, a) at t_k + s h from (q_k, v_k, a_k, a_k+1), a linear in time."""
    tau = s * h
    eye = np.eye(3)
    zero = np.zeros((3, 3))
    return np.block([
        [eye, tau * eye, (tau**2 / 2 - tau**3 / (6 * h)) * eye, tau**3 / (6 * h) * eye],
        [zero, eye, (tau - tau**2 / (2 * h)) * eye, tau**2 / (2 * h) * eye],
        [zero, zero, (1 - s) * eye, s * eye]])


class Limits:
    """Bounds of one optimisation: torques [N m], CoP [m], friction, normal force [N]."""

    def __init__(self, params, x_toe, mu, fz_min):
        self.tau_max = params.tau_max
        self.x_toe = x_toe
        self.mu = mu
        self.fz_min = fz_min
        self.weight = params.mass * params.gravity          # row scaling [N]


def point_constraint(model, limits, push_force, interp):
    """The constraint rows (all >= 0, scaled to about 1) at one time point.

    Returns f(z) for z = (raw, x_heel, alpha), where (q, v, a) = interp @ raw and the push
    force is alpha * push_force [N]; f accepts floats or AutoDiffXd (Drake's generic
    constraint). Rows: torque upper and lower bound for each joint, Fz >= fz_min, the two
    friction cone sides, CoP >= x_heel, CoP <= x_toe.
    """
    n_raw = interp.shape[1]
    weight = limits.weight

    def rows_and_jacobian(z):
        qva, x_heel, alpha = interp @ z[:n_raw], z[n_raw], z[n_raw + 1]
        arg = np.r_[qva, alpha * push_force]
        y = model.outputs(qva[:3], qva[3:6], qva[6:9], alpha * push_force)
        dy = model.outputs_jacobian(arg)
        # d y / d (qva, x_heel, alpha)
        jy = np.zeros((6, 11))
        jy[:, :9] = dy[:, :9]
        jy[:, 10] = dy[:, 9] * push_force
        tau, fx, fz, moment = y[:3], y[3], y[4], y[5]
        rows, jac = [], []
        for j in range(3):
            rows += [1 - tau[j] / limits.tau_max[j], 1 + tau[j] / limits.tau_max[j]]
            jac += [-jy[j] / limits.tau_max[j], jy[j] / limits.tau_max[j]]
        rows += [(fz - limits.fz_min) / weight,
                 (limits.mu * fz - fx) / weight, (limits.mu * fz + fx) / weight]
        jac += [jy[4] / weight, (limits.mu * jy[4] - jy[3]) / weight,
                (limits.mu * jy[4] + jy[3]) / weight]
        # CoP x = -moment / fz in [x_heel, x_toe], multiplied through by fz >= 0
        scale = 1 / (0.1 * weight)
        heel = -jy[5] - x_heel * jy[4]
        heel[9] = -fz
        rows += [(-moment - x_heel * fz) * scale, (limits.x_toe * fz + moment) * scale]
        jac += [heel * scale, (limits.x_toe * jy[4] + jy[5]) * scale]
        jac = np.array(jac)
        return np.array(rows), np.hstack([jac[:, :9] @ interp, jac[:, 9:]])

    def f(z):
        if z.dtype == float:
            return rows_and_jacobian(z)[0]
        rows, jac = rows_and_jacobian(ExtractValue(z).ravel())
        return InitializeAutoDiff(rows, jac @ ExtractGradient(z))

    return f


def add_barrier(prog, Q, A, q_lower, q_upper, gain):
    """The controller's joint acceleration limits (`JointAccelerationLimits`) at every knot:
    -gain tanh(q - q_lower) <= a <= -gain tanh(q - q_upper), with the padded limits."""
    def rows(z):
        q, a = z[:3], z[3:]
        tanh = np.tanh if z.dtype == float else np.vectorize(pydrake_math.tanh)
        return np.r_[a + gain * tanh(q - q_lower), -gain * tanh(q - q_upper) - a]

    for k in range(Q.shape[0]):
        prog.AddConstraint(rows, np.zeros(6), np.full(6, np.inf), np.r_[Q[k], A[k]])


def solve(model, q0, v0, args, push_acts):
    """Builds and solves the transcription (push_acts: the push starts at t_start, else it is
    over). Returns a dict: success, status, solve_s, t [s], push_on (N,), Q, V, A (N, 3)
    [rad, rad/s, rad/s^2], x_heel [m], alpha."""
    push_force = args.push_force
    params = model.params
    limits = Limits(params, args.x_toe, args.mu, args.fz_min)
    t, during = time_grid(args.horizon, args.push_duration, args.push_knots, args.knots)
    push_on = during if push_acts else np.zeros_like(during)
    n = len(t)
    prog = MathematicalProgram()
    Q = prog.NewContinuousVariables(n, 3, "q")
    V = prog.NewContinuousVariables(n, 3, "v")
    A = prog.NewContinuousVariables(n, 3, "a")
    x_heel = prog.NewContinuousVariables(1, "x_heel")[0]
    alpha = prog.NewContinuousVariables(1, "alpha")[0]
    q_lower, q_upper = params.q_lower + args.pad, params.q_upper - args.pad
    if args.hfe_lo is not None:
        q_lower[2] = args.hfe_lo
    v_max = params.v_max if args.vmax is None else np.full(3, args.vmax)
    for k in range(n):
        prog.AddBoundingBoxConstraint(q_lower, q_upper, Q[k])
        prog.AddBoundingBoxConstraint(-v_max, v_max, V[k])
        prog.AddBoundingBoxConstraint(-ACCELERATION_BOUND, ACCELERATION_BOUND, A[k])
    prog.AddBoundingBoxConstraint(q0, q0, Q[0])
    prog.AddBoundingBoxConstraint(v0, v0, V[0])
    prog.AddBoundingBoxConstraint(np.zeros(6), np.zeros(6), np.r_[V[-1], A[-1]])
    if args.q_final is not None:
        prog.AddBoundingBoxConstraint(args.q_final, args.q_final, Q[-1])
    h = np.diff(t)
    for k in range(n - 1):
        for j in range(3):
            # exact integrals of a linear a: q+ = q + h v + h^2 (2 a + a+) / 6,
            # v+ = v + h (a + a+) / 2
            prog.AddLinearEqualityConstraint(
                np.array([[1, -1, -h[k], -h[k]**2 / 3, -h[k]**2 / 6]]), [0],
                [Q[k + 1, j], Q[k, j], V[k, j], A[k, j], A[k + 1, j]])
            prog.AddLinearEqualityConstraint(np.array([[1, -1, -h[k] / 2, -h[k] / 2]]), [0],
                                             [V[k + 1, j], V[k, j], A[k, j], A[k + 1, j]])
        prog.AddQuadraticCost(ACCELERATION_WEIGHT * h[k] * np.eye(3), np.zeros(3), A[k],
                              is_convex=True)
        if args.w_post > 0:
            prog.AddQuadraticErrorCost(args.w_post * h[k] * np.eye(3), q0, Q[k])
    if args.barrier_gain is not None:
        add_barrier(prog, Q, A, q_lower, q_upper, args.barrier_gain)
    lower, upper = np.zeros(CONSTRAINT_ROWS), np.full(CONSTRAINT_ROWS, np.inf)
    for k in range(n):
        f = point_constraint(model, limits, push_force * push_on[k], np.eye(9))
        prog.AddConstraint(f, lower, upper, np.r_[Q[k], V[k], A[k], x_heel, alpha])
    for k in range(n - 1):
        if h[k] > 0:
            f = point_constraint(model, limits, push_force * push_on[k], interpolation(h[k], 0.5))
            prog.AddConstraint(f, lower, upper, np.r_[Q[k], V[k], A[k], A[k + 1], x_heel, alpha])
    if args.objective == "heel":
        prog.AddBoundingBoxConstraint(-0.2, args.x_toe - 0.01, x_heel)
        prog.AddBoundingBoxConstraint(args.alpha, args.alpha, alpha)
        prog.AddLinearCost([-100.0], 0.0, [x_heel])            # x_heel in cm
    elif args.objective == "alpha":
        prog.AddBoundingBoxConstraint(args.x_heel, args.x_heel, x_heel)
        prog.AddBoundingBoxConstraint(0.0, 3.0, alpha)
        prog.AddLinearCost([-10.0], 0.0, [alpha])
    else:
        prog.AddBoundingBoxConstraint(args.x_heel, args.x_heel, x_heel)
        prog.AddBoundingBoxConstraint(args.alpha, args.alpha, alpha)
    prog.SetInitialGuess(Q, np.tile(q0, (n, 1)))
    prog.SetInitialGuess(V, np.zeros((n, 3)))
    prog.SetInitialGuess(A, np.zeros((n, 3)))
    prog.SetInitialGuess(x_heel, args.x_heel)
    prog.SetInitialGuess(alpha, args.alpha)
    options = SolverOptions()
    if args.solver == "snopt":
        solver = SnoptSolver()
        for key, value in (("Major iterations limit", 3000), ("Iterations limit", 200000),
                           ("Major optimality tolerance", 1e-6),
                           ("Major feasibility tolerance", 1e-8)):
            options.SetOption(solver.solver_id(), key, value)
    else:
        solver = IpoptSolver()
        for key, value in (("max_iter", 3000), ("tol", 1e-8), ("constr_viol_tol", 1e-8),
                           ("print_level", 0)):
            options.SetOption(solver.solver_id(), key, value)
    start = time.time()
    result = solver.Solve(prog, None, options)
    return dict(success=result.is_success(), status=str(result.get_solution_result()),
                solve_s=time.time() - start, t=t, push_on=push_on, Q=result.GetSolution(Q),
                V=result.GetSolution(V), A=result.GetSolution(A),
                x_heel=float(result.GetSolution(x_heel)), alpha=float(result.GetSolution(alpha)))


def fine_grid(model, solution, push_force, subdivisions=10):
    """The solution sampled `subdivisions` times per interval (a linear in time, q and v its
    exact integrals), and at the last knot. Returns a dict of arrays: t [s], q, v, a (n, 3), outputs (n, 6) as in
    PlanarModel.outputs, centroidal (n, 5) as in PlanarModel.centroidal."""
    t, Q, V, A = solution["t"], solution["Q"], solution["V"], solution["A"]
    times, states, outputs, centroidal = [], [], [], []
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        if h <= 0:
            continue
        raw = np.r_[Q[k], V[k], A[k], A[k + 1]]
        for s in np.arange(subdivisions) / subdivisions:
            qva = interpolation(h, s) @ raw
            f_push = solution["alpha"] * push_force * solution["push_on"][k]
            times.append(t[k] + s * h)
            states.append(qva)
            outputs.append(model.outputs(qva[:3], qva[3:6], qva[6:], f_push))
            centroidal.append(model.centroidal(qva[:3], qva[3:6]))
    # and the last knot itself (the end state, at rest)
    last = np.r_[Q[-1], V[-1], A[-1]]
    times.append(t[-1])
    states.append(last)
    outputs.append(model.outputs(Q[-1], V[-1], A[-1], 0.0))
    centroidal.append(model.centroidal(Q[-1], V[-1]))
    states = np.array(states)
    return dict(t=np.array(times), q=states[:, :3], v=states[:, 3:6], a=states[:, 6:],
                outputs=np.array(outputs), centroidal=np.array(centroidal))


def summarize(model, solution, fine, args):
    """The figures of one solution (SI units unless a key says otherwise). Violations are
    those on the fine grid, between the knots: CoP bounds as the CoP shift they amount to at
    the robot's full weight [mm], friction and negative Fz [N], torque as a fraction of the
    limit."""
    params = model.params
    y = fine["outputs"]
    fx, fz, moment = y[:, 3], y[:, 4], y[:, 5]
    weight = params.mass * params.gravity
    x_heel = solution["x_heel"]
    return dict(
        success=solution["success"], status=solution["status"],
        solve_s=round(solution["solve_s"], 1), x_heel_mm=1e3 * x_heel, alpha=solution["alpha"],
        impulse_Ns=solution["alpha"] * abs(args.push_force) * args.push_duration,
        fz_min_N=float(fz.min()),
        violation_heel_mm=1e3 * max(0.0, float((x_heel * fz + moment).max())) / weight,
        violation_toe_mm=1e3 * max(0.0, float((-moment - args.x_toe * fz).max())) / weight,
        violation_friction_N=max(0.0, float((np.abs(fx) - args.mu * fz).max())),
        violation_fz_N=max(0.0, float((args.fz_min - fz).max())),
        torque_fraction_max=(np.abs(y[:, :3]) / params.tau_max).max(0).round(4).tolist(),
        q_min=solution["Q"].min(0).round(4).tolist(),
        q_max=solution["Q"].max(0).round(4).tolist(),
        v_abs_max=np.abs(solution["V"]).max(0).round(3).tolist(),
        com_final_m=fine["centroidal"][-1, :2].round(4).tolist(),
        pelvis_pitch_min=float(min(planar_model.upper_pitch(params, q) for q in fine["q"])),
        momentum_min=float(fine["centroidal"][:, 4].min()))


def parse_args():
    x_heel, x_toe = default_cop_interval()
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add = parser.add_argument
    add("--log", default="tf.npz", help="run log of the push (.npz) [%(default)s]")
    add("--out", help="write OUT.npz (trajectory, fine grid) and OUT.json (summary)")
    add("--objective", choices=("heel", "alpha", "feasible"), default="heel")
    add("--t-start", type=float, default=None,
        help="logged time to start from [s]: the push's start (default) or after its end")
    add("--x-heel", type=float, default=x_heel,
        help="CoP heel bound [m] (alpha, feasible; initial guess for heel) [%(default).4f]")
    add("--x-toe", type=float, default=x_toe, help="CoP toe bound [m] [%(default).4f]")
    add("--alpha", type=float, default=1.0, help="push scale (heel, feasible) [%(default)s]")
    add("--pad", type=float, nargs="+", default=[0.02],
        help="margin inside the URDF position limits [rad], one value or AFE KFE HFE "
             "(the controller's barrier padding is 0.02) [%(default)s]")
    add("--hfe-lo", type=float, default=None, help="HFE lower bound [rad], replacing the padded "
        "URDF limit")
    add("--vmax", type=float, default=None,
        help="joint speed bound [rad/s] [the URDF's velocity limits]")
    add("--fz-min", type=float, default=0.0, help="minimum total normal force [N] [%(default)s]")
    add("--barrier-gain", type=float, default=None,
        help="also bound the accelerations by the controller's barrier, -gain tanh(q - q_min') "
             "<= a <= -gain tanh(q - q_max') at the knots (the scenarios' gain: 50) [off]")
    add("--mu", type=float, default=0.8,
        help="friction coefficient (the scenario's Friction task) [%(default)s]")
    add("--q-final", nargs="+", default=None,
        help="final q: AFE KFE HFE [rad], or 'initial' for the starting posture [free]")
    add("--w-post", type=float, default=0.0,
        help="weight of the integral of |q - q_start|^2 [1/(rad^2 s)] [%(default)s]")
    add("--solver", choices=("snopt", "ipopt"), default="snopt")
    add("--horizon", type=float, default=2.5, help="[s] [%(default)s]")
    add("--push-knots", type=int, default=10, help="intervals during the push [%(default)s]")
    add("--knots", type=int, default=150, help="intervals after the push [%(default)s]")
    add("--push-point", type=float, nargs=3, default=planar_model.PUSH_POINT_TORSO,
        help="push point p_BoBq_B in the torso frame [m] (not in the log) [%(default)s]")
    args = parser.parse_args()
    if len(args.pad) not in (1, 3):
        parser.error("--pad takes one value or three (AFE KFE HFE)")
    args.pad = np.broadcast_to(np.array(args.pad, float), (3,)).copy()
    return parser, args


def main():
    parser, args = parse_args()
    state_time, state, pushes = initial_state.load_log(args.log)
    if len(pushes) != 1 or pushes[0]["body"] != hid_model.TORSO_LINK \
            or np.any(np.asarray(pushes[0]["force_W"])[1:] != 0):
        parser.error(f"the log must hold one push on the torso along world x, not {pushes}")
    push_start, push_duration = pushes[0]["start_s"], pushes[0]["duration_s"]
    args.push_force, args.push_duration = pushes[0]["force_W"][0], push_duration
    args.t_start = push_start if args.t_start is None else args.t_start
    push_acts = abs(args.t_start - push_start) < 1e-9
    if not push_acts and args.t_start < push_start + push_duration:
        parser.error(f"--t-start must be the push's start {push_start} s or past its end")
    if not push_acts and args.objective == "alpha":
        parser.error("--objective alpha needs the push: start at its start")
    plant, _ = planar_model.make_plant()
    model = planar_model.PlanarModel(planar_model.read_params(plant, args.push_point))
    context = plant.CreateDefaultContext()
    t_sample = initial_state.set_logged_state(plant, context, state_time, state, args.t_start)
    if abs(t_sample - args.t_start) > 1e-9:
        parser.error(f"no logged state at {args.t_start} s (nearest {t_sample} s)")
    q0, v0 = initial_state.planar_state(plant, context)
    if args.q_final is not None:
        args.q_final = q0 if args.q_final == ["initial"] else np.array(args.q_final, float)
    solution = solve(model, q0, v0, args, push_acts)
    if not push_acts:
        solution["alpha"] = 0.0        # the push is over: alpha has no effect
    fine = fine_grid(model, solution, args.push_force)
    summary = summarize(model, solution, fine, args)
    settings = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(args).items()}
    summary["settings"] = settings
    print(json.dumps({k: v for k, v in summary.items() if k != "settings"}))
    if args.out:
        out = pathlib.Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        np.savez(out.with_suffix(".npz"), **{k: v for k, v in solution.items()
                                             if isinstance(v, np.ndarray)},
                 x_heel=solution["x_heel"], alpha=solution["alpha"], q0=q0, v0=v0,
                 **{f"fine_{k}": v for k, v in fine.items()})
        out.with_suffix(".json").write_text(json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()
