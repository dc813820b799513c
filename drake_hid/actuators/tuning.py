"""Identification and tuning of the hydraulic force loops on a joint-level model.

The joint-level model is one `HydraulicCore` joint driving a rigid load: inertia I about the joint
axis, a centring spring k about q0 (stands in for gravity and posture stiffness) and viscous
damping b, integrated with semi-implicit Euler at the actuator's sub-step (so the hydraulic
stiffness against light loads stays resolved). Every routine runs many copies in parallel: the
core is vectorised, so a frequency sweep of all gain candidates is one simulation.

- `fit_force_gains`: least squares of ``Fdot = k_u u - k_x xdot - k_f F`` (REFERENCE section 2,
  plus the valve's flow-pressure term k_f).
- `identify_joint`: an open-loop valve excitation at several joint positions gives k_u, k_x and
  the schedule ``K_vc(q) = k_x / k_u``.
- `frequency_response` / `torque_bandwidth`: stepped sines; bandwidth is the lowest frequency
  where the load-cell/command amplitude ratio falls below -3 dB.
- `tune_joint`: grid over (Kp, Kd), keeps the widest bandwidth whose resonance peak is below
  `max_peak_db` (3 dB by default: the stated stability margin) and whose response is settled.

Gains file (`TunedActuatorGains.to_file` / `from_file`), YAML::

    joints:
    - name: l_KFE                 # joint name (or kind) the gains belong to
      proportional_gain: 0.0004   # [1/(N m)]
      derivative_gain: 1.0e-07    # [s/(N m)]
      integral_corner_hz: 2.0     # [Hz] integral_gain = proportional_gain 2 pi corner
      velocity_compensation_positions: [0.01, 0.53, ...]   # [rad]
      velocity_compensation_gains: [1.1, 1.2, ...]         # [s/m]
      k_u: [...]                  # identified [N/s] at those positions
      k_x: [...]                  # identified [N/m]
      bandwidth_hz: 61.0          # -3 dB, joint-level model, tuned gains
      peak_db: 1.2
      hand_bandwidth_hz: 35.0     # same, hand-set gains
      hand_peak_db: 0.3
      load_inertia: 0.3           # [kg m^2] load used
"""


import copy
from dataclasses import dataclass, field
from typing import List, Sequence

import numpy as np
import yaml

from drake_hid.actuators.hydraulic import (
    INTEGRAL_CORNER_HZ, HydraulicActuatorConfig, HydraulicCore, HydraulicJointConfig,
    sarcos_joint_kind)
from drake_hid.errors import ScenarioError


@dataclass
class JointLoad:
    """Rigid load of one joint on the fixed-base leg."""

    # Inertia of the distal links about the joint axis [kg m^2].
    inertia: float = 0.3
    # Natural frequency of the centring spring with this inertia [Hz] (gravity stand-in).
    spring_frequency: float = 1.0
    # Viscous damping [N m s/rad].
    damping: float = 0.05

    @property
    def stiffness(self) -> float:
        return self.inertia * (2 * np.pi * self.spring_frequency) ** 2


# Representative in-air loads of a fixed-base leg [est]: the distal chain's mass (link masses
# [cfg]) at its centre of mass distance from the axis, plus a solid-body estimate of its own
# inertia; the knee's shank+foot 5.2 kg at about 0.2 m.
SARCOS_JOINT_LOADS = {
    "HAA": JointLoad(inertia=1.9), "HFE": JointLoad(inertia=1.9),
    "HFR": JointLoad(inertia=0.08), "KFE": JointLoad(inertia=0.30),
    "AR": JointLoad(inertia=0.03), "AFE": JointLoad(inertia=0.012),
    "AAA": JointLoad(inertia=0.008),
}


def _copies(joint: HydraulicJointConfig, count: int, **overrides) -> List[HydraulicJointConfig]:
    """`count` copies of `joint`, each field in `overrides` taken per copy from a sequence."""
    result = []
    for i in range(count):
        c = copy.deepcopy(joint)
        for key, values in overrides.items():
            setattr(c, key, values[i])
        result.append(c)
    return result


def simulate_joint_load(joints: Sequence[HydraulicJointConfig], loads: Sequence[JointLoad],
                        q0: np.ndarray, torque_command, duration: float,
                        period: float = 1e-3, substeps: int = 4,
                        velocity_compensation: bool = True, open_loop_valve=None,
                        record_every: int = 1):
    """Simulates M independent joint/load pairs coupled at the sub-step.

    Args:
        joints: M joint configurations.
        loads: M loads.
        q0: spring centres and initial angles [rad], shape (M,).
        torque_command: f(t) -> desired torque [N m], shape (M,), held over each period.
        duration: simulated time [s].
        period, substeps: the actuator's update period and sub-steps; the force loop and the
            load run at period / substeps.
        open_loop_valve: optional f(t) -> valve command (M,) that replaces the force loop
            (gains, the integral's too, set to zero, offset = command) for identification.
    Returns:
        dict of arrays: t (T,), command, torque (load cell), q, v, piston_velocity,
        valve_command (T, M), pressures (T, 2M).
    """
    m = len(joints)
    h = period / substeps
    config = HydraulicActuatorConfig(joints=list(joints), update_period=h, substeps=1,
                                     velocity_compensation=velocity_compensation)
    if open_loop_valve is not None:
        config = copy.deepcopy(config)
        for j in config.joints:
            j.proportional_gain = 0.0
            j.derivative_gain = 0.0
            j.integral_gain = 0.0
        config.velocity_compensation = False
    core = HydraulicCore(config)
    inertia = np.array([ld.inertia for ld in loads])
    stiffness = np.array([ld.stiffness for ld in loads])
    damping = np.array([ld.damping for ld in loads])
    q = np.array(q0, float).copy()
    v = np.zeros(m)
    q_centre = q.copy()
    tau0 = torque_command(0.0)
    state = core.initial_state(tau0, q)
    steps = int(round(duration / period))
    records = steps // record_every
    out = {k: np.zeros((records, m)) for k in
           ["command", "torque", "q", "v", "piston_velocity", "valve_command"]}
    out["pressures"] = np.zeros((records, 2 * m))
    out["t"] = np.zeros(records)
    u = np.zeros(m)
    for step in range(steps):
        t = step * period
        command = np.asarray(torque_command(t), float)
        if open_loop_valve is not None:
            core.offset = np.asarray(open_loop_valve(t), float)
        for _ in range(substeps):
            # Symplectic Euler on the hydraulic spring: the pressures advance with v, then the
            # load with the torque of the advanced pressures. Taking the torque before the
            # step made it forward Euler: a damping ratio of -w h / 2 at the hydraulic
            # resonance w (-0.05 at the knee's 63 Hz), more than the valve's null leakage
            # damps, so with the force loop open the resonance grew until the chambers hit
            # tank and supply: a limit cycle, which the identification then fitted (the
            # knee's K_vc came out 12-17 % above the analytic one at worst, depending on the
            # positions and the seed, AAA's 13 % below).
            core.step(state, command, q, v, u)
            torque = core.torque(state, q)
            v += h * (torque - stiffness * (q - q_centre) - damping * v) / inertia
            q += h * v
        if step % record_every == 0 and step // record_every < records:
            i = step // record_every
            out["t"][i] = t + period
            out["command"][i] = command
            out["torque"][i] = core.torque(state, q)
            out["q"][i] = q
            out["v"][i] = v
            out["piston_velocity"][i] = core.moment_arm(q) * v
            out["valve_command"][i] = u
            out["pressures"][i] = state[2 * m:4 * m]
    return out


def sine_fit(t: np.ndarray, y: np.ndarray, frequency) -> tuple:
    """Least-squares fit ``y ~ c + a cos(w t) + b sin(w t)`` per column.

    Args:
        t: times (T,). y: samples (T, M). frequency: [Hz], scalar or shape (M,).
    Returns:
        (amplitude (M,), phase (M,) [rad] of y = amplitude sin(w t + phase), offset (M,)).
    """
    frequency = np.broadcast_to(np.asarray(frequency, float), (y.shape[1],))
    amplitude = np.zeros(y.shape[1])
    phase = np.zeros(y.shape[1])
    offset = np.zeros(y.shape[1])
    for i, f in enumerate(frequency):
        w = 2 * np.pi * f
        basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        c, a, b = np.linalg.lstsq(basis, y[:, i], rcond=None)[0]
        amplitude[i] = np.hypot(a, b)
        phase[i] = np.arctan2(a, b)
        offset[i] = c
    return amplitude, phase, offset


def frequency_response(joints: Sequence[HydraulicJointConfig], loads: Sequence[JointLoad],
                       q0: np.ndarray, frequencies: np.ndarray, amplitude: np.ndarray,
                       duration: float = 1.0, settle: float = 0.4, **kwargs):
    """Load-cell torque / command for M copies, each driven by its own sine.

    Args:
        frequencies, amplitude: per copy [Hz], [N m], shape (M,).
        duration, settle: run length and the initial part left out of the fit [s].
    Returns:
        (amplitude ratio (M,), phase (M,) [rad], negative = lag).
    """
    frequencies = np.asarray(frequencies, float)
    amplitude = np.asarray(amplitude, float)
    w = 2 * np.pi * frequencies

    def command(t):
        return amplitude * np.sin(w * t)

    out = simulate_joint_load(joints, loads, q0, command, duration, **kwargs)
    t = out["t"]
    keep = t >= settle
    # The command is held over each period: fit it too, so the ZOH is not counted as lag.
    a_cmd, ph_cmd, _ = sine_fit(t[keep], out["command"][keep], frequencies)
    a_out, ph_out, _ = sine_fit(t[keep], out["torque"][keep], frequencies)
    phase = np.angle(np.exp(1j * (ph_out - ph_cmd)))
    return a_out / a_cmd, phase


def torque_bandwidth(frequencies: np.ndarray, ratio: np.ndarray) -> tuple:
    """(-3 dB bandwidth [Hz], resonance peak [dB]) from a sorted sweep; inf if never below."""
    gain_db = 20 * np.log10(np.maximum(ratio, 1e-12))
    peak = float(np.max(gain_db))
    below = np.nonzero(gain_db < -3.0)[0]
    if len(below) == 0:
        return float("inf"), peak
    i = below[0]
    if i == 0:
        return float(frequencies[0]), peak
    # Interpolate in log frequency between the last point above and the first below.
    f0, f1 = np.log(frequencies[i - 1]), np.log(frequencies[i])
    g0, g1 = gain_db[i - 1], gain_db[i]
    return float(np.exp(f0 + (-3.0 - g0) * (f1 - f0) / (g1 - g0))), peak


DEFAULT_SWEEP = np.geomspace(3.0, 200.0, 20)


def _sweep_amplitude(load: JointLoad, joint: HydraulicJointConfig, f_min: float) -> float:
    """Sine amplitude [N m]: the seed's 5 N m unless the load would move more than 0.03 rad."""
    w = 2 * np.pi * f_min
    motion_limited = 0.03 * abs(load.inertia * w * w - load.stiffness)
    return float(min(5.0, motion_limited))


def joint_bandwidths(joints: Sequence[HydraulicJointConfig], loads: Sequence[JointLoad],
                     q0: np.ndarray, frequencies: np.ndarray = DEFAULT_SWEEP,
                     return_low_frequency_gain: bool = False, **kwargs):
    """(bandwidth [Hz] (K,), peak [dB] (K,)) of K joint configurations, one parallel sweep.

    With `return_low_frequency_gain`, also the gain at the lowest frequency [dB] (K,).
    """
    k, f = len(joints), len(frequencies)
    all_joints, all_loads, all_q0, all_f, all_amp = [], [], [], [], []
    for i in range(k):
        amp = _sweep_amplitude(loads[i], joints[i], frequencies[0])
        for fr in frequencies:
            all_joints.append(joints[i])
            all_loads.append(loads[i])
            all_q0.append(q0[i])
            all_f.append(fr)
            all_amp.append(amp)
    ratio, _ = frequency_response(all_joints, all_loads, np.array(all_q0), np.array(all_f),
                                  np.array(all_amp), **kwargs)
    ratio = ratio.reshape(k, f)
    results = [torque_bandwidth(frequencies, ratio[i]) for i in range(k)]
    bandwidth = np.array([r[0] for r in results])
    peak = np.array([r[1] for r in results])
    if return_low_frequency_gain:
        return bandwidth, peak, 20 * np.log10(np.maximum(ratio[:, 0], 1e-12))
    return bandwidth, peak


def fit_force_gains(force: np.ndarray, valve_command: np.ndarray,
                    piston_velocity: np.ndarray, period: float,
                    piston_position: np.ndarray | None = None) -> tuple:
    """Least squares of ``Fdot = k_u u - k_x xdot - k_f F`` (REFERENCE section 2, plus k_f).

    Fdot is the central difference of the force samples. The k_f F term is the valve's
    flow-pressure coefficient (the null opening's flow falls as the load pressure rises) and
    the piston leakage; it is fitted and not returned. Left out, it biased k_u low wherever the
    force follows the valve, i.e. on the heavy loads: the hips' K_vc came out 12 % (at small
    amplitude) to 25 % above the analytic value.

    Without `piston_position`, u, xdot and F are taken at the same (interior) samples. With
    it, each regressor is the mean over the central difference's window, as Fdot is: xdot is
    the central difference of the piston position (exact), u and F the trapezoid rule. At a
    1 ms sample the hydraulic resonance (60-120 Hz on the light loads) makes the sampled
    regressors bias K_vc by up to 0.5-0.75 % per joint kind; the windowed ones by at most
    0.22 % (the tuner's positions, seed 0).

    Args:
        force: piston force samples [N], shape (T,).
        valve_command: valve command [-], shape (T,).
        piston_velocity: piston velocity [m/s], shape (T,).
        period: sample period [s].
        piston_position: optional piston position samples [m], shape (T,).
    Returns:
        (k_u [N/s], k_x [N/m], relative residual of the fit).
    """
    fdot = (force[2:] - force[:-2]) / (2 * period)
    if piston_position is None:
        u, xdot, f = valve_command[1:-1], piston_velocity[1:-1], force[1:-1]
    else:
        def window(y):
            return 0.25 * y[:-2] + 0.5 * y[1:-1] + 0.25 * y[2:]

        u, f = window(valve_command), window(force)
        xdot = (piston_position[2:] - piston_position[:-2]) / (2 * period)
    regressors = np.column_stack([u, -xdot, -f])
    coefficients, *_ = np.linalg.lstsq(regressors, fdot, rcond=None)
    residual = np.linalg.norm(regressors @ coefficients - fdot) / np.linalg.norm(fdot)
    return float(coefficients[0]), float(coefficients[1]), float(residual)


def _excitation(count: int, seed: int, period: float, amplitude: float, bandwidth_hz: float):
    """Band-limited random valve commands, f(t) -> (count,), reproducible from `seed`."""
    rng = np.random.default_rng(seed)
    steps = 20000
    raw = rng.standard_normal((steps, count))
    alpha = 1 - np.exp(-2 * np.pi * bandwidth_hz * period)
    filtered = np.zeros_like(raw)
    for i in range(1, steps):
        filtered[i] = filtered[i - 1] + alpha * (raw[i] - filtered[i - 1])
    filtered *= amplitude / (filtered.std(axis=0) + 1e-12)

    def command(t):
        return filtered[min(int(round(t / period)), steps - 1)]

    return command


def identify_joint(joint: HydraulicJointConfig, load: JointLoad, positions: np.ndarray,
                   seed: int = 0, duration: float = 2.0, period: float = 1e-3,
                   valve_amplitude: float = 3e-4, excitation_bandwidth: float = 5.0):
    """Identifies k_u, k_x at each joint position from an open-loop valve excitation.

    The valve is driven with band-limited noise around null (force loop off) while the load
    moves on its centring spring; the valve command u, piston force and velocity are sampled at
    `period` and fitted with `fit_force_gains`. The excitation is slow next to the spool
    (5 Hz against 150 Hz) because the spool's lag, absent from the fitted model, biases k_u
    low; the small amplitude keeps the joint near its position and the pressures near half
    supply, where the linearisation holds: at 0.003 the heavy loads (hips, torso) swung the
    chambers by up to 0.4 of supply and the square-root flow law cut k_u by up to 5 %.
    Positions should be inside the joint range (the joint-level model has no stops).

    Returns:
        (k_u (P,), k_x (P,), residual (P,)).
    """
    positions = np.asarray(positions, float)
    p = len(positions)
    joints = [joint] * p
    loads = [load] * p
    valve = _excitation(p, seed, period, valve_amplitude, excitation_bandwidth)
    out = simulate_joint_load(joints, loads, positions, lambda t: np.zeros(p), duration,
                              period=period, open_loop_valve=valve)
    arms = np.array([joint.moment_arm(q) for q in out["q"].T]).T
    force = out["torque"] / arms
    valve = spool_response(joint, out["valve_command"], period)
    k_u = np.zeros(p)
    k_x = np.zeros(p)
    residual = np.zeros(p)
    for i in range(p):
        k_u[i], k_x[i], residual[i] = fit_force_gains(
            force[:, i], valve[:, i], out["piston_velocity"][:, i], period,
            piston_position=joint.piston_position(out["q"][:, i]))
    return k_u, k_x, residual


def spool_response(joint: HydraulicJointConfig, command: np.ndarray, period: float):
    """The valve commands (T, M) passed through the valve's datasheet spool dynamics.

    The regression then sees the spool position the flow follows rather than the command,
    which removes the bias the spool's lag puts on k_u.
    """
    core = HydraulicCore(HydraulicActuatorConfig(joints=[joint], update_period=period,
                                                 substeps=1))
    a, b = core.spool_a[0], core.spool_b[0]
    x = np.zeros((2, command.shape[1]))
    out = np.zeros_like(command)
    # Commands are held over the period, as the loop holds them. Sample k is the spool at the
    # end of period k, where the force and velocity samples it is fitted with are taken (the
    # force's centred difference at k spans periods k and k + 1: the spool's midpoint there).
    for k in range(command.shape[0]):
        x = a @ x + np.outer(b, command[k])
        out[k] = x[0]
    return out


# A gains file holds a few numbers per joint; anything far larger is not one.
_GAINS_FILE_MAX_BYTES = 1 << 20


@dataclass
class TunedJointGains:
    """Tuned force-loop gains of one joint, and what they achieved on the joint-level model."""

    # Joint name (or kind, e.g. "KFE") these gains apply to.
    name: str = ""
    # [1/(N m)]
    proportional_gain: float = 0.0
    # [s/(N m)]
    derivative_gain: float = 0.0
    # Corner of the integral term [Hz]: integral_gain = proportional_gain 2 pi corner.
    integral_corner_hz: float = INTEGRAL_CORNER_HZ
    # Velocity compensation schedule: positions [rad] and gains [s/m].
    velocity_compensation_positions: List[float] = field(default_factory=list)
    velocity_compensation_gains: List[float] = field(default_factory=list)
    # Identified k_u [N/s] and k_x [N/m] at the schedule's positions.
    k_u: List[float] = field(default_factory=list)
    k_x: List[float] = field(default_factory=list)
    # -3 dB bandwidth [Hz] and resonance peak [dB], tuned and hand-set gains.
    bandwidth_hz: float = 0.0
    peak_db: float = 0.0
    hand_bandwidth_hz: float = 0.0
    hand_peak_db: float = 0.0
    # Load inertia used [kg m^2].
    load_inertia: float = 0.0


@dataclass
class TunedActuatorGains:
    """A gains file: one entry per joint (see the module docstring for the format)."""

    joints: List[TunedJointGains] = field(default_factory=list)

    @staticmethod
    def from_file(filename: str) -> "TunedActuatorGains":
        """Loads a YAML gains file (unknown keys are errors).

        Raises:
            ScenarioError: the file cannot be read, is not YAML text, is empty, is not a
                gains file (e.g. a scenario file), or holds a gain that is not finite and >= 0.
        """
        from pydrake.common.yaml import yaml_load_typed

        what = f"actuator.gains_file {str(filename)!r}"
        hint = "write one with examples/tune_actuators.py --output FILE"
        try:
            with open(filename, "rb") as f:
                raw = f.read(_GAINS_FILE_MAX_BYTES + 1)
        except OSError as error:
            raise ScenarioError(f"{what} cannot be read: {error.strerror}") from None
        if len(raw) > _GAINS_FILE_MAX_BYTES:
            raise ScenarioError(f"{what} is larger than {_GAINS_FILE_MAX_BYTES} bytes; "
                                f"a gains file is a few kB ({hint})")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = None
        if text is None or "\x00" in text:
            raise ScenarioError(f"{what} is not a YAML text file (binary content); {hint}")
        if not text.strip():
            raise ScenarioError(f"{what} is empty; {hint}")
        try:
            # The node tree only (tags and aliases not constructed): what the file holds.
            root = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.YAMLError as error:
            raise ScenarioError(f"{what} is not valid YAML: {error}") from None
        keys = ([str(key.value) for key, _ in root.value]
                if isinstance(root, yaml.MappingNode) else None)
        if keys != ["joints"]:
            keys = sorted(keys) if keys is not None else "not a mapping"
            raise ScenarioError(
                f"{what} is not a gains file: it must hold one key, joints (a list of per-joint "
                f"gains), got {keys}; {hint}")
        try:
            gains = yaml_load_typed(schema=TunedActuatorGains, data=text,
                                    defaults=TunedActuatorGains())
        except (RuntimeError, ValueError, TypeError, AssertionError) as error:
            raise ScenarioError(f"{what}: {error}") from None
        for k, joint in enumerate(gains.joints):
            for name in ("proportional_gain", "derivative_gain", "integral_corner_hz"):
                value = getattr(joint, name)
                if not np.isfinite(value) or value < 0:
                    raise ScenarioError(f"{what}: joints[{k}] ({joint.name!r}).{name} must be a "
                                        f"finite number >= 0, got {value}")
            positions = joint.velocity_compensation_positions
            values = joint.velocity_compensation_gains
            if len(positions) != len(values) or not np.all(np.isfinite(positions)) \
                    or not np.all(np.isfinite(values)) or np.any(np.asarray(values) < 0):
                raise ScenarioError(
                    f"{what}: joints[{k}] ({joint.name!r}) velocity_compensation_positions and "
                    f"_gains must be finite lists of one length, the gains >= 0, got "
                    f"{positions} and {values}")
        return gains

    def to_file(self, filename: str) -> None:
        from pydrake.common.yaml import yaml_dump_typed
        with open(filename, "w") as f:
            f.write(yaml_dump_typed(self))

    def apply(self, config: HydraulicActuatorConfig) -> HydraulicActuatorConfig:
        """A copy of `config` with these gains on the joints whose name (or kind) matches.

        An entry named exactly like a joint wins over one named by the joint's kind.
        """
        result = copy.deepcopy(config)
        by_name = {g.name: g for g in self.joints}
        for joint in result.joints:
            gains = by_name.get(joint.name)
            if gains is None:
                try:
                    gains = by_name.get(sarcos_joint_kind(joint.name))
                except ScenarioError:
                    gains = None
            if gains is None:
                continue
            joint.proportional_gain = gains.proportional_gain
            joint.derivative_gain = gains.derivative_gain
            joint.integral_gain = gains.proportional_gain * 2 * np.pi * gains.integral_corner_hz
            joint.velocity_compensation_positions = list(gains.velocity_compensation_positions)
            joint.velocity_compensation_gains = list(gains.velocity_compensation_gains)
        return result


def tune_joint(joint: HydraulicJointConfig, load: JointLoad, q0: float | None = None,
               proportional_gains: np.ndarray | None = None,
               derivative_ratios: Sequence[float] = (0.0, 1e-3),
               compensation_scales: Sequence[float] = (0.85, 0.9, 0.94, 0.97, 1.0),
               schedule_points: int = 5, max_peak_db: float = 3.0, seed: int = 0,
               frequencies: np.ndarray = DEFAULT_SWEEP) -> TunedJointGains:
    """Identifies the K_vc schedule and picks (Kp, Kd) for the widest -3 dB bandwidth, the
    worst over q0 and the schedule's positions.

    The candidate set is a grid of Kp (geometric, around the hand-set value) times
    Kd = ratio * Kp [s] times a scale of the identified K_vc schedule (over-compensation makes
    the loop unstable: on the 15 Hz bench the knee's cliff is 2 % above the analytic value,
    while the identification is within 0.5 % of it; smaller scales are tried). A candidate is
    admissible when its closed-loop resonance peak is below `max_peak_db` (the stated stability
    margin) and its gain at the lowest swept frequency is within 1 dB of unity (it tracks slow
    commands).

    Args:
        joint: the joint's configuration (hand-set gains are its current values).
        load: its load on the joint-level model.
        q0: angle of the sweeps [rad] (default mid-range).
    """
    lower, upper = joint.joint_lower_limit, joint.joint_upper_limit
    q0 = 0.5 * (lower + upper) if q0 is None else q0
    # Interior points: the joint-level model has no joint stops.
    positions = np.linspace(lower, upper, schedule_points + 2)[1:-1]
    k_u, k_x, _ = identify_joint(joint, load, positions, seed=seed)
    scheduled = copy.deepcopy(joint)
    scheduled.velocity_compensation_positions = [float(p) for p in positions]
    scheduled.velocity_compensation_gains = [float(g) for g in k_x / k_u]
    if proportional_gains is None:
        proportional_gains = joint.proportional_gain * np.geomspace(0.7, 5.0, 6)
    # The integral keeps the joint's corner (Ki / Kp) on every candidate.
    corner = (joint.integral_gain / (2 * np.pi * joint.proportional_gain)
              if joint.proportional_gain > 0 else 0.0)
    candidates = []
    for kp in proportional_gains:
        for ratio in derivative_ratios:
            for scale in compensation_scales:
                c = copy.deepcopy(scheduled)
                c.proportional_gain = float(kp)
                c.derivative_gain = float(kp * ratio)
                c.integral_gain = float(kp * 2 * np.pi * corner)
                c.velocity_compensation_gains = [float(g * scale) for g in k_x / k_u]
                candidates.append(c)
    # Every candidate is swept at q0 and at each schedule position, and judged by its worst
    # angle: the identified K_vc varies along the range, and a schedule admissible at q0 alone
    # over-compensated the knee at the stance's 0.7 rad (the 15 Hz bench's amplitude ratio fell
    # from 0.98 to 0.86 and its RMS error rose from 1.4 to 5.2 N m).
    angles = np.concatenate([[q0], positions])
    sweep_joints = [joint] + candidates
    count = len(sweep_joints)
    bandwidth, peak, low = joint_bandwidths(
        [j for j in sweep_joints for _ in angles], [load] * (count * len(angles)),
        np.tile(angles, count), frequencies, return_low_frequency_gain=True)
    bandwidth = np.where(np.isfinite(bandwidth), bandwidth, -np.inf).reshape(count, -1).min(axis=1)
    peak = np.where(np.isfinite(peak), peak, np.inf).reshape(count, -1).max(axis=1)
    low = np.abs(low).reshape(count, -1).max(axis=1)
    hand_bandwidth, hand_peak = bandwidth[0], peak[0]
    bandwidth, peak, low = bandwidth[1:], peak[1:], low[1:]
    admissible = np.isfinite(bandwidth) & (peak < max_peak_db) & (low < 1.0)
    if not np.any(admissible):
        best_joint, best_bw, best_peak = joint, float(hand_bandwidth), float(hand_peak)
    else:
        score = np.where(admissible, bandwidth, -np.inf)
        best = int(np.argmax(score))
        best_joint, best_bw, best_peak = candidates[best], bandwidth[best], peak[best]
    return TunedJointGains(
        name=joint.name, proportional_gain=best_joint.proportional_gain,
        derivative_gain=best_joint.derivative_gain, integral_corner_hz=float(corner),
        velocity_compensation_positions=list(best_joint.velocity_compensation_positions),
        velocity_compensation_gains=list(best_joint.velocity_compensation_gains),
        k_u=[float(v) for v in k_u], k_x=[float(v) for v in k_x],
        bandwidth_hz=float(best_bw), peak_db=float(best_peak),
        hand_bandwidth_hz=float(hand_bandwidth), hand_peak_db=float(hand_peak),
        load_inertia=float(load.inertia))
