"""TSID's CoM tracking of a sine on a biped, TSID's way: its side of the tracking comparison.

Runs in TSID's own environment (see ../shared/tools/tsid_tick.py for the install), called by
`benchmarks/bench_vs_tsid.py --tracking`:

    ~/venv-tsid/bin/python benchmarks/tsid_com_sine.py URDF LEFT_SOLE RIGHT_SOLE STANCE.json
        AXIS AMPLITUDE_M FREQUENCY_HZ START_S DURATION_S

TSID's standard biped balance formulation (as its exercises' TsidBiped): two 6-D rigid contacts
with friction pyramids, a CoM task (Kp 20, critically damped, weight 1), a posture task (Kp 10,
weight 1e-2), force regularisation (1e-5), actuation and joint-acceleration bounds; one weighted
QP per 1 ms tick by eiquadprog-fast; the state integrated with TSID's accelerations as TSID's
exercises do (v += dv dt, q = integrate(q, v dt): the contacts are held by the formulation, no
contact simulator). The CoM reference is drake-hid's `ComSine`, c0 + A (cos(2 pi f (t - t0)) -
1) along AXIS (x, y or z) from t0 = START_S, with its velocity and acceleration. STANCE.json: {"base": [x, y, z, qw, qx, qy, qz], "joints": {name:
angle}} (the stance drake-hid starts from).

Prints one JSON line: the CoM's amplitude ratio and phase lag [deg] against the reference (a
least-squares sine fit from t0 + one period to the end, as drake-hid's `squat_metrics`), its RMS error [m], and the
tick time (median, p99 [us]).
"""

import json
import sys
import time

import numpy as np
import pinocchio as pin

try:
    from tsid import RobotWrapper as _  # noqa: F401
    import tsid
except ImportError:  # wheels that ship the bindings as tsid.tsid_pywrap
    import tsid.tsid_pywrap as tsid


def sine_fit(t, y, frequency):
    """(amplitude, phase) of y ~ c + a cos(w t) + b sin(w t)."""
    w = 2 * np.pi * frequency
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    c, a, b = np.linalg.lstsq(basis, y, rcond=None)[0]
    return np.hypot(a, b), np.arctan2(a, b)


def main():
    urdf, left, right, stance_file, axis = sys.argv[1:6]
    amplitude, frequency, start_s, duration = (float(v) for v in sys.argv[6:10])
    k = "xyz".index(axis)
    stance = json.loads(open(stance_file).read())
    robot = tsid.RobotWrapper(urdf, ["/tmp"], pin.JointModelFreeFlyer(), False)
    model = robot.model()
    q = pin.neutral(model)
    base = stance["base"]  # pinocchio's free flyer: [x, y, z, qx, qy, qz, qw]
    q[:3] = base[:3]
    q[3:7] = [base[4], base[5], base[6], base[3]]
    for name, angle in stance["joints"].items():
        if model.existJointName(name):
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 1:
                q[joint.idx_q] = angle
    v = np.zeros(model.nv)
    inv = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    inv.computeProblemData(0.0, q, v)
    data = inv.data()
    points = np.array([[0.1, 0.1, -0.05, -0.05], [0.05, -0.05, 0.05, -0.05], [0, 0, 0, 0]])
    contacts = []  # TSID keeps C++ references: keep the Python objects alive
    for name, frame in (("lc", left), ("rc", right)):
        contact = tsid.Contact6d(name, robot, frame, points, np.array([0, 0, 1.0]), 0.8, 1.0,
                                 1000.0)
        contact.setKp(10 * np.ones(6))
        contact.setKd(2 * np.sqrt(10) * np.ones(6))
        contact.setReference(robot.framePosition(data, model.getFrameId(frame)))
        inv.addRigidContact(contact, 1e-5)
        contacts.append(contact)
    com = tsid.TaskComEquality("com", robot)
    com.setKp(20 * np.ones(3))
    com.setKd(2 * np.sqrt(20) * np.ones(3))
    inv.addMotionTask(com, 1.0, 1, 0.0)
    posture = tsid.TaskJointPosture("posture", robot)
    posture.setKp(10 * np.ones(robot.na))
    posture.setKd(2 * np.sqrt(10) * np.ones(robot.na))
    inv.addMotionTask(posture, 1e-2, 1, 0.0)
    actuation = tsid.TaskActuationBounds("actuation", robot)
    limits = model.effortLimit[6:]
    actuation.setBounds(-limits, limits)
    inv.addActuationTask(actuation, 1.0, 0, 0.0)
    bounds = tsid.TaskJointBounds("bounds", robot, 1e-3)
    bounds.setAccelerationBounds(-50 * np.ones(robot.na), 50 * np.ones(robot.na))
    inv.addMotionTask(bounds, 1.0, 0, 0.0)
    posture_reference = tsid.TrajectoryEuclidianConstant("posture", q[7:].copy()).computeNext()
    posture.setReference(posture_reference)
    solver = tsid.SolverHQuadProgFast("qp")
    solver.resize(inv.nVar, inv.nEq, inv.nIn)
    c0 = robot.com(data).copy()
    w = 2 * np.pi * frequency
    dt = 1e-3
    steps = int(round(duration / dt))
    times, coms, references, ticks = [], [], [], []
    com_data = pin.Data(model)
    t = 0.0
    for _ in range(steps):
        reference = c0.copy()
        velocity, acceleration = np.zeros(3), np.zeros(3)
        if t >= start_s:
            phase = w * (t - start_s)
            reference[k] += amplitude * (np.cos(phase) - 1.0)
            velocity[k] = -amplitude * w * np.sin(phase)
            acceleration[k] = -amplitude * w * w * np.cos(phase)
        sample = tsid.TrajectorySample(3)
        sample.value(reference)
        sample.derivative(velocity)
        sample.second_derivative(acceleration)
        com.setReference(sample)
        start = time.perf_counter()
        problem = inv.computeProblemData(t, q, v)
        solution = solver.solve(problem)
        ticks.append(time.perf_counter() - start)
        if solution.status != 0:
            print(json.dumps({"failed_at_s": t}))
            return
        dv = inv.getAccelerations(solution)
        v = v + dt * dv
        q = pin.integrate(model, q, dt * v)
        t += dt
        times.append(t)
        coms.append(pin.centerOfMass(model, com_data, q)[k])
        references.append(c0[k] + (amplitude * (np.cos(w * (t - start_s)) - 1.0)
                                   if t >= start_s else 0.0))
    times, coms, references = np.array(times), np.array(coms), np.array(references)
    # as drake-hid's squat_metrics: from one period after the sine's start to the end
    window = times >= start_s + 1.0 / frequency
    amplitude_fit, phase = sine_fit(times[window], coms[window], frequency)
    reference_amplitude, reference_phase = sine_fit(times[window], references[window], frequency)
    lag = np.degrees((reference_phase - phase + np.pi) % (2 * np.pi) - np.pi)
    ticks = 1e6 * np.array(ticks[200:])
    print(json.dumps({
        "com_amplitude_ratio": amplitude_fit / reference_amplitude,
        "com_phase_lag_deg": lag,
        "com_rms_error_m": float(np.sqrt(np.mean((coms - references)[window] ** 2))),
        "tick_us_median": float(np.median(ticks)), "tick_us_p99": float(np.percentile(ticks, 99)),
        "nv": model.nv}))


if __name__ == "__main__":
    main()
