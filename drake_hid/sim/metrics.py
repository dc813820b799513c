"""Figures computed from a run's logs for the summary: one function per experiment kind.

`experiment_metrics(scenario, built, logs, com, reference)` returns the keys an experiment adds to
the common summary (push recovery, squat tracking, ...). Each helper reads only logged signals.
"""

import numpy as np

from drake_hid.geometry.polygons import convex_hull_2d, polygon_margin, rectangle_corners
from drake_hid.tasks import HandPosition


def capture_margins(built, logs, push):
    """How far the push left the robot inside what its CoP can recover, at the push's end.

    With the CoM c, its height z over the support, omega = sqrt(g / z), the centroidal momentum
    [L; p] and the mass m, the capture point (divergent component of motion) is
    xi = c_xy + p_xy / (m omega). The first margin is xi's signed distance from the support
    polygon's edges (the convex hull of the stance feet's shrunk CoP rectangles); negative: the
    linear inverted pendulum cannot stop the CoM with the CoP alone. Bringing the angular
    momentum L back to zero moves the centroidal moment pivot by Ldot / (m g) (x by Ldot_y,
    y by -Ldot_x), which shifts xi by omega / (m g) [L_y, -L_x] when done at once; the second
    margin is that of the shifted point. Both in m; None when the run ended before the push did.
    """
    controller = built.controller
    robot, lay = controller.robot, controller.diagnostics_layout
    end = push.start_s + push.duration_s
    if logs["diagnostics_time"][-1] < end or logs["state_time"][-1] < end:
        return None
    k = min(int(np.searchsorted(logs["diagnostics_time"], end)), len(logs["diagnostics_time"]) - 1)
    com = logs["diagnostics"][k, lay.com]
    momentum = logs["diagnostics"][k, lay.momentum]
    ks = min(int(np.searchsorted(logs["state_time"], end)), len(logs["state_time"]) - 1)
    # The run is over: the controller's robot quantities may be moved to the logged state.
    robot.update(logs["state"][ks])
    in_contact = built.references.evaluate(end)[controller.reference_layout.contact] > 0.5
    corners = []
    for i, foot in enumerate(robot.feet):
        if in_contact[i]:
            corners.append(foot.p_WS + rectangle_corners(controller.rectangles[i]) @ foot.R_WS.T)
    corners = np.vstack(corners)
    gravity = float(np.linalg.norm(built.plant.gravity_field().gravity_vector()))
    omega = np.sqrt(gravity / (com[2] - np.mean(corners[:, 2])))
    mass = robot.mass
    xi = com[:2] + momentum[3:5] / (mass * omega)
    xi_angular = xi + omega / (mass * gravity) * np.array([momentum[1], -momentum[0]])
    hull = convex_hull_2d(corners[:, :2])
    return polygon_margin(hull, xi), polygon_margin(hull, xi_angular)


def pushes_in_run(scenario, logs):
    """The scenario's pushes split into (those that start before the run's last logged state,
    those that do not: a run cut short by `--duration` or a fall never applies them)."""
    last = logs["state_time"][-1]
    applied = [push for push in scenario.pushes if push.start_s < last]
    return applied, [push for push in scenario.pushes if push.start_s >= last]


def push_recovery_metrics(scenario, logs, com, reference, tolerance_m=0.01, built=None):
    """Per push that started within the run (`pushes_in_run`): the largest CoM excursion and the
    time after the push ends until the CoM stays within `tolerance_m` of its reference, with
    `recovery`: 'recovered' when it then stays within for the scenario's
    `monitor.recovery_hold_s` before the run ends, 'not recovered' when it is outside at the
    run's end `monitor.recovery_window_s` or more after the push, else 'unknown' (the run
    ended too soon to tell; the time is then None as for 'not recovered'); with `built`, also
    the capture margins at the push's end (`capture_margins`)."""
    hold = scenario.monitor.recovery_hold_s
    times = logs["state_time"]
    error = np.linalg.norm(com - reference, axis=1)
    results = []
    for push in pushes_in_run(scenario, logs)[0]:
        end = push.start_s + push.duration_s
        window = times >= push.start_s
        excursion = float(np.max(error[window])) if np.any(window) else 0.0
        after = times >= end
        outside = np.nonzero(after & (error > tolerance_m))[0]
        if not np.any(after):
            recovery, status = None, "unknown"
        elif len(outside) and outside[-1] == len(times) - 1:
            # Still outside at the end: not recovered, if the run went on long enough to say.
            long_enough = times[-1] - end >= scenario.monitor.recovery_window_s - 1e-9
            recovery, status = None, "not recovered" if long_enough else "unknown"
        else:
            back = end if len(outside) == 0 else times[outside[-1] + 1]
            recovery, status = float(back - end), "recovered"
            if times[-1] - back < hold - 1e-9:
                recovery, status = None, "unknown"
        results.append({"body": push.body, "start_s": push.start_s,
                        "impulse_ns": float(np.linalg.norm(push.force_W) * push.duration_s),
                        "com_excursion_m": excursion, "recovery_time_s": recovery,
                        "recovery": status})
        margins = None
        if built is not None and np.linalg.norm(push.force_W[:2]) > 0:
            margins = capture_margins(built, logs, push)
        if margins is not None:
            results[-1]["capture_margin_m"], results[-1]["capture_margin_with_angular_m"] = margins
    return results


def fit_sine(times, values, frequency_hz):
    """Least-squares fit of ``c + a cos(w t) + b sin(w t)`` at a known frequency.

    Returns (amplitude, phase [rad], offset) with ``values ~ offset + amplitude cos(w t + phase)``.
    """
    w = 2 * np.pi * frequency_hz
    basis = np.column_stack([np.ones_like(times), np.cos(w * times), np.sin(w * times)])
    (c, a, b), *_ = np.linalg.lstsq(basis, values, rcond=None)
    # a cos + b sin = r cos(w t + phase) with r cos(phase) = a, r sin(phase) = -b.
    return float(np.hypot(a, b)), float(np.arctan2(-b, a)), float(c)


def _wrap_deg(angle_rad):
    return float(np.degrees((angle_rad + np.pi) % (2 * np.pi) - np.pi))


def true_com_velocity(built, states) -> np.ndarray:
    """CoM velocity of the simulated robot for each logged state, shape (N, 3) [m/s]."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    out = np.zeros((len(states), 3))
    for k, x in enumerate(states):
        plant.SetPositionsAndVelocities(context, x)
        out[k] = plant.CalcCenterOfMassTranslationalVelocityInWorld(
            context, [built.robot_instance])
    return out


def squat_metrics(scenario, built, logs, com, reference) -> dict:
    """CoM sine tracking on the sine's axis of largest amplitude, from the logged (true) CoM.

    After the first period of the sine, a sine at the known frequency is fitted by least squares
    to the reference and to the actual CoM position (and velocity); the ratio of the fitted
    amplitudes and the phase of the reference minus that of the actual CoM (positive = the CoM
    lags) are reported, with RMS tracking errors over the same window.
    """
    sine = scenario.references.com_sine
    axis = int(np.argmax(np.abs(sine.amplitude_m)))
    times = logs["state_time"]
    window = times >= sine.start_s + 1.0 / sine.frequency_hz
    if np.count_nonzero(window) < 10:
        return {}
    t = times[window]
    velocity = true_com_velocity(built, logs["state"][window])[:, axis]
    reference_velocity = np.array([built.references.evaluate(s)[3 + axis] for s in t])
    out = {"com_sine_axis": "xyz"[axis], "com_sine_fit_window_s": [float(t[0]), float(t[-1])]}
    for label, actual, desired in (("", com[window, axis], reference[window, axis]),
                                   ("_velocity", velocity, reference_velocity)):
        amplitude, phase, _ = fit_sine(t, actual, sine.frequency_hz)
        amplitude_ref, phase_ref, _ = fit_sine(t, desired, sine.frequency_hz)
        out[f"com{label}_amplitude_ratio"] = amplitude / amplitude_ref
        out[f"com{label}_phase_lag_deg"] = _wrap_deg(phase_ref - phase)
        out[f"com{label}_rms_error"] = float(np.sqrt(np.mean((actual - desired) ** 2)))
    return out


def contact_switch_times(scenario) -> list:
    """[(time, foot, 'lift_off' or 'touch_down')] of the keyframes' contact flag changes."""
    frames = scenario.references.keyframes
    switches = []
    previous = [True, True]
    for frame in frames:
        for foot, (before, now) in enumerate(zip(previous, frame.contact)):
            if before != now:
                switches.append((frame.time_s, foot, "lift_off" if before else "touch_down"))
        previous = list(frame.contact)
    return switches


def torque_jump_metrics(scenario, logs, half_window_s=0.02) -> dict:
    """The largest change of any joint torque between consecutive ticks within +-half_window_s of
    each contact switch, and the largest elsewhere for scale: of the commanded torques (the
    logged actuation: `max_torque_jump_nm`, `torque_jumps`, `max_torque_step_elsewhere_nm`) and,
    beside them, of the torques the plant received (the pistons' with hydraulic actuators:
    the same keys with `delivered_` in front)."""
    out = _torque_jumps(scenario, logs["actuation_time"], logs["actuation"], half_window_s)
    if out and "applied_torque" in logs:
        delivered = _torque_jumps(scenario, logs["applied_torque_time"], logs["applied_torque"],
                                  half_window_s)
        out.update({f"delivered_{key}": value for key, value in delivered.items()})
    return out


def _torque_jumps(scenario, times, tau, half_window_s) -> dict:
    if len(times) < 3:
        return {}
    # Tick k -> k + 1, dated at the later tick; the first sample is the initialisation tick.
    jumps = np.abs(np.diff(tau[1:], axis=0)).max(axis=1)
    jump_times = times[2:]
    near_any = np.zeros(len(jumps), dtype=bool)
    per_switch = []
    for time_s, foot, kind in contact_switch_times(scenario):
        near = np.abs(jump_times - time_s) <= half_window_s + 1e-9
        near_any |= near
        if np.any(near):
            k = int(np.argmax(np.where(near, jumps, -1.0)))
            per_switch.append({"time_s": time_s, "foot": ["left", "right"][foot], "kind": kind,
                               "max_torque_jump_nm": float(jumps[k]),
                               "at_s": float(jump_times[k])})
    if not per_switch:
        return {}
    pushed = np.zeros(len(jumps), dtype=bool)
    for push in scenario.pushes:
        pushed |= (jump_times >= push.start_s - half_window_s) & \
                  (jump_times <= push.start_s + push.duration_s + half_window_s)
    elsewhere = ~near_any & ~pushed
    return {"max_torque_jump_nm": max(s["max_torque_jump_nm"] for s in per_switch),
            "torque_jumps": per_switch,
            "max_torque_step_elsewhere_nm": float(jumps[elsewhere].max()) if np.any(elsewhere)
            else 0.0}


def ground_normal(slope_rad: float) -> np.ndarray:
    """Unit normal of the ground tilted by `slope_rad` about World x (see builder.ground_pose)."""
    return np.array([0.0, -np.sin(slope_rad), np.cos(slope_rad)])


def foot_slip_metrics(scenario, built, logs) -> dict:
    """Each sole frame's largest displacement from its initial position along the ground plane
    (the horizontal displacement on flat ground), from the logged plant states at 100 Hz."""

    plant = built.plant
    context = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(name, built.robot_instance)
              for name in built.description.sole_frames]
    normal = ground_normal(scenario.ground.slope_rad)
    states = logs["state"]
    positions = np.zeros((len(states), len(frames), 3))
    for k, x in enumerate(states):
        plant.SetPositionsAndVelocities(context, x)
        for i, frame in enumerate(frames):
            positions[k, i] = frame.CalcPoseInWorld(context).translation()
    if len(states) == 0:
        return {}
    displacement = positions - positions[0]
    tangential = displacement - (displacement @ normal)[..., None] * normal
    slip = np.linalg.norm(tangential, axis=2).max(axis=0)
    return {"foot_slip_m": [float(s) for s in slip], "max_foot_slip_m": float(slip.max())}


def force_ratio_metrics(scenario, logs, min_normal_force_n=5.0) -> dict:
    """The largest tangential-to-normal ratio of each foot's summed contact force (ground frame)
    over the run, from the plant's contact results logged at 1 kHz; ticks with a normal force
    below `min_normal_force_n` (a foot barely touching) are ignored."""
    if "foot_forces" not in logs or len(logs["foot_forces"]) == 0:
        return {}
    normal = ground_normal(scenario.ground.slope_rad)
    forces = logs["foot_forces"].reshape(len(logs["foot_forces"]), -1, 3)
    f_normal = forces @ normal
    f_tangential = np.linalg.norm(forces - f_normal[..., None] * normal, axis=2)
    loaded = f_normal >= min_normal_force_n
    ratio = np.where(loaded, f_tangential / np.where(loaded, f_normal, 1.0), 0.0)
    per_foot = ratio.max(axis=0)
    return {"force_ratio_max": [float(r) for r in per_foot],
            "max_force_ratio": float(per_foot.max()),
            "friction_coefficient": float(scenario.ground.friction_coefficient)}


def experiment_metrics(scenario, built, logs, com, reference) -> dict:
    """The summary keys this scenario's experiment adds."""
    out = {}
    out.update(foot_slip_metrics(scenario, built, logs))
    out.update(force_ratio_metrics(scenario, logs))
    out.update(hand_tracking_metrics(scenario, built, logs))
    if scenario.pushes:
        out["pushes"] = push_recovery_metrics(scenario, logs, com, reference, built=built)
        not_applied = pushes_in_run(scenario, logs)[1]
        if not_applied:
            out["pushes_not_applied"] = [{"body": push.body, "start_s": push.start_s}
                                         for push in not_applied]
    if scenario.references.com_sine.frequency_hz > 0 and any(scenario.references.com_sine.amplitude_m):
        out.update(squat_metrics(scenario, built, logs, com, reference))
    switches = contact_switch_times(scenario)
    if switches:
        out.update(torque_jump_metrics(scenario, logs))
        feet = [True] * 2
        feet[switches[0][1]] = False
        out["levels_single_support"] = [
            {"name": name, "eq_rows": eq, "ineq_rows": ineq}
            for name, eq, ineq in built.controller.level_row_counts(tuple(feet))]
    return out


def hand_tracks(built, logs):
    """Each hand frame's position and its reference (initial position + the references' hand
    offset) at the logged plant states (100 Hz), from the simulated plant's kinematics (not the
    controller's). Returns (times (N,), positions (N, 2, 3), targets (N, 2, 3)), left first."""

    states, times = logs["state"], logs["state_time"]
    plant = built.plant
    context = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(name, built.robot_instance)
              for name in built.description.hand_frames]
    plant.SetPositionsAndVelocities(context, built.initial_state)
    nominal = np.array([frame.CalcPoseInWorld(context).translation() for frame in frames])
    layout = built.references.layout
    positions = np.zeros((len(states), len(frames), 3))
    targets = np.zeros_like(positions)
    for k, (t, x) in enumerate(zip(times, states)):
        plant.SetPositionsAndVelocities(context, x)
        refs = built.references.evaluate(float(t))
        for i, frame in enumerate(frames):
            positions[k, i] = frame.CalcPoseInWorld(context).translation()
            targets[k, i] = nominal[i] + refs[layout.hand_offset[i]]
    return times, positions, targets


def has_hand_task(scenario) -> bool:

    levels = getattr(scenario.controller, "levels", [])
    return any(isinstance(task, HandPosition) for level in levels for task in level.tasks)


def hand_tracking_metrics(scenario, built, logs) -> dict:
    """For scenarios with a `HandPosition` task: each hand's distance from its reference
    (`hand_tracks`). Keys: `hand_error_rms_m`, `hand_error_max_m` (per hand, left first) and
    `hand_error_at_keyframes_m` (per keyframe: its time and both hands' errors there)."""
    if not has_hand_task(scenario) or len(logs["state"]) == 0:
        return {}
    times, positions, targets = hand_tracks(built, logs)
    error = np.linalg.norm(positions - targets, axis=2)
    at_keyframes = []
    for keyframe in scenario.references.keyframes:
        k = min(int(np.searchsorted(times, keyframe.time_s)), len(times) - 1)
        at_keyframes.append({"time_s": float(keyframe.time_s),
                             "error_m": [float(e) for e in error[k]]})
    return {"hand_error_rms_m": [float(e) for e in np.sqrt(np.mean(error ** 2, axis=0))],
            "hand_error_max_m": [float(e) for e in error.max(axis=0)],
            "hand_error_at_keyframes_m": at_keyframes}
