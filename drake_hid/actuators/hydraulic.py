"""Valve-controlled hydraulic joint actuators with the seed's force loop, as a Drake LeafSystem.

Each joint is a double-acting piston (HFR: a rotary actuator, modelled as an equivalent piston on
a constant moment arm) driven by a four-way servo valve between supply and tank. Per joint:

    spool:      xv'' = wn^2 (u - xv) - 2 zeta wn xv'                 (xv, u in [-1, 1])
    flow:       Q = K_v * opening * sqrt(|dp|) * sign(dp)            (metering edge in use)
    chambers:   pa' = beta / Va(x) (Qa - Aa x' - C_leak (pa - pb))
                pb' = beta / Vb(x) (Qb + Ab x' + C_leak (pa - pb))
    force:      F = Aa pa - Ab pb,  torque = r(q) F,  x' = r(q) q'
    controller: u = Kp e + Kd de/dt + I + s(p) K_vc(q) x' + c, clipped to [-1, 1], e = tau_des - tau_meas
                I' = Ki e, I held to [-I_max, I_max] and frozen while u, or the chambers'
                force, saturate in e's direction; s(p) = 1, or with
                `pressure_scaled_compensation` the valve's flow gain at half supply over
                its flow gain at the chambers' pressures p

The linkage is a position-dependent moment arm ``r(q) = c0 + c1 q + c2 q^2``; the piston position
is its integral, so ``x' = r(q) q'`` and ``torque = r(q) F`` are consistent by virtual work.

Integration: the hydraulics are stiff (the square-root law has an unbounded slope at zero
pressure drop). Every period (1 kHz by default) the update takes ``substeps`` sub-steps; the force
loop runs once per sub-step (an onboard loop faster than the 1 kHz whole-body controller), the
linear spool is stepped with its exact zero-order-hold discretisation and each chamber pressure
with a linearly implicit Euler step, which is unconditionally stable because ``dQ/dp <= 0``. The
piston velocity is extrapolated over the sub-steps with the last period's piston acceleration
(the plant is a 1 ms discrete system: the update sees one joint state per period; with Drake's
sampled plant ports it is the state the plant's step has just reached, whose velocity is the
one that step moved with). Pressures are then limited to [tank, supply]: physically the supply
relief valve and the anti-cavitation check valves to tank.

The integral term I is the seed's PID force loop's: with P + D alone a joint that holds a torque
needs a standing valve opening against the null leakage and the piston leakage, which only a
standing error gives (every joint delivered 1-5 % less than commanded). I is kept in valve units,
so its limit I_max (anti-windup) reads as the share of the valve's travel it may hold; while the
valve saturates in the direction the error pushes it, I stops growing (conditional integration).

The ``torque`` output is ``r(q) F`` with the pressures held in the discrete state (integrated up
to the current time in the previous update) and the current joint angle, so the plant gets the
pistons' torque without an extra tick of delay.
"""


import copy
import dataclasses
import math
import types
from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import sqrt as _sqrt
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_hid.compiled import kernel
from drake_hid.errors import ScenarioError, SignalError
from drake_hid.geometry.kernels import all_finite
from drake_hid.validation import check_integer, check_number

_LITRE_PER_MINUTE = 1e-3 / 60.0


# Rows of `HydraulicCore`'s per-joint table, the compiled step's constants (and the torque
# command, set per step).
_JOINT_ROWS = (
    "q_lower", "q_upper", "c0", "c1", "c2", "c1_half", "c2_third", "x_lower", "stroke",
    "area_a", "area_b", "dead_volume", "beta_h", "leak", "kp", "kd", "keep", "rate", "lead",
    "offset", "null", "kv", "supply", "tank", "laminar_sq", "period", "ki_h", "integral_limit",
    "force_high", "force_low", "pressure_scaled", "desired")
(
    _Q_LOWER, _Q_UPPER, _C0, _C1, _C2, _C1_HALF, _C2_THIRD, _X_LOWER, _STROKE, _AREA_A, _AREA_B,
    _DEAD_VOLUME, _BETA_H, _LEAK, _KP, _KD, _KEEP, _RATE, _LEAD, _OFFSET, _NULL, _KV, _SUPPLY,
    _TANK, _LAMINAR_SQ, _PERIOD, _KI_H, _INTEGRAL_LIMIT, _FORCE_HIGH, _FORCE_LOW, _PRESSURE_SCALED, _DESIRED) = range(len(_JOINT_ROWS))


@kernel(inline="always")
def _orifice(dp, laminar_sq, opening):  # pragma: no cover (compiled)
    """One metering edge's flow per unit flow gain and its slope: the orifice law regularised
    below the laminar drop dl, g = dp / (dp^2 + dl^2)^(1/4) and
    dg/d(dp) = (dp^2 / 2 + dl^2) / (dp^2 + dl^2)^(5/4), both times the edge's opening."""
    s = dp * dp + laminar_sq
    root4 = math.sqrt(math.sqrt(s))
    return dp / root4 * opening, (0.5 * (dp * dp) + laminar_sq) / (root4 * s) * opening


@kernel(inline="always")
def _compensation_scale(opening_positive, pa, pb, x, dead_volume, area_a, area_b, stroke,
                        supply, tank, root_half):  # pragma: no cover (compiled)
    """The pressure scaling of K_vc(q) x': K_vc is k_x / k_u at half-supply pressures; the
    valve's flow gain k_u at the chambers' pressures, on the edges the motion opens (supply->a
    and b->tank when `opening_positive`), over that, at most 4x."""
    volume_a = dead_volume + area_a * x
    volume_b = dead_volume + area_b * (stroke - x)
    if opening_positive:
        root_a = math.sqrt(max(supply - pa, 0.0))
        root_b = math.sqrt(max(pb - tank, 0.0))
    else:
        root_a = math.sqrt(max(pa - tank, 0.0))
        root_b = math.sqrt(max(supply - pb, 0.0))
    nominal = root_half * (area_a / volume_a + area_b / volume_b)
    actual = area_a * root_a / volume_a + area_b * root_b / volume_b
    return nominal / max(actual, 0.25 * nominal)


@kernel(inline="always")
def _chamber_step(pa, pb, xv, xdot, denominator_a, denominator_b, null, supply, tank,
                  laminar_sq, kv, leak, area_a, area_b):  # pragma: no cover (compiled)
    """The chamber pressures after one sub-step, (pa, pb) [Pa]: the valve's flows at spool
    position xv, the piston's at velocity xdot [m/s] and the leakage, over -d(flow)/dp plus
    the volumes' stiffness terms (`denominator_a`, `_b`: V / (h beta) + leak), limited to
    [tank, supply]."""
    # Metering edges: xv > 0 opens supply->a and b->tank, xv < 0 supply->b and a->tank;
    # plus the null opening.
    open_positive = max(xv, 0.0) + null
    open_negative = max(-xv, 0.0) + null
    # Orifice law per metering edge (`_orifice`).
    g_sa, dg_sa = _orifice(supply - pa, laminar_sq, open_positive)
    g_sb, dg_sb = _orifice(supply - pb, laminar_sq, open_negative)
    g_at, dg_at = _orifice(pa - tank, laminar_sq, open_negative)
    g_bt, dg_bt = _orifice(pb - tank, laminar_sq, open_positive)
    # Chamber flows [a; b] over -d(flow)/dp (plus the volume's stiffness term).
    leak_flow = leak * (pb - pa)
    flow_a = (g_sa - g_at) * kv + xdot * -area_a + leak_flow
    flow_b = (g_sb - g_bt) * kv + xdot * area_b - leak_flow
    slope_a = (dg_sa + dg_at) * kv + denominator_a
    slope_b = (dg_sb + dg_bt) * kv + denominator_b
    return (min(max(pa + flow_a / slope_a, tank), supply),
            min(max(pb + flow_b / slope_b, tank), supply))


@kernel("void(float64[:], float64[:], float64[:], float64[:, :], float64[:], float64[:], "
        "int64[:], float64[:])")
def _schedule_gains(q, first, last, knots, gains_flat, slopes_flat, row_start,
                    out):  # pragma: no cover (compiled)
    """`HydraulicCore.velocity_compensation_gain`'s piecewise-linear schedules on floats, into
    out: per joint q held to its schedule's span, the knot at or below it (how many knots lie
    at or below, less one: the padding knots are +inf) and that knot's line."""
    for i in range(q.shape[0]):
        qi = min(max(q[i], first[i]), last[i])
        count = 0
        for k in range(knots.shape[1]):
            if knots[i, k] <= qi:
                count += 1
        knot = count + row_start[i]
        out[i] = gains_flat[knot] + slopes_flat[knot] * (qi - knots.ravel()[knot])


@kernel("void(float64[:], float64[:], float64[:], float64[:], float64[:, :], "
        "float64[:, :], float64[:, :], float64[:])")
def _step(state, q, v, kvc, joint, spool, substep_times, u_out):  # pragma: no cover (compiled)
    """`HydraulicCore.step`, compiled: per joint the piston's motion over the period, then per
    sub-step and joint the force loop, the spool's ZOH step and the chambers' linearly implicit
    Euler step. `state` (8N) is updated in place; `joint` holds the per-joint constants by
    rows (`HydraulicCore._JOINT_ROWS`), `spool` the spool's ZOH coefficients by rows
    [A00, A10, A01, A11, B0, B1] ((xv, xv') <- A (xv, xv') + B u), `substep_times` the rows
    [k h, k h / 2] of the sub-steps. Non-finite values propagate as in numpy (min/max keep a
    NaN first argument)."""
    n = q.shape[0]
    substeps = substep_times.shape[0]
    period = joint[_PERIOD, 0]
    for i in range(n):
        q_lower = joint[_Q_LOWER, i]
        q_upper = joint[_Q_UPPER, i]
        c0 = joint[_C0, i]
        c1 = joint[_C1, i]
        c2 = joint[_C2, i]
        c1_half = joint[_C1_HALF, i]
        c2_third = joint[_C2_THIRD, i]
        x_lower = joint[_X_LOWER, i]
        stroke = joint[_STROKE, i]
        area_a = joint[_AREA_A, i]
        area_b = joint[_AREA_B, i]
        dead_volume = joint[_DEAD_VOLUME, i]
        beta_h = joint[_BETA_H, i]
        leak = joint[_LEAK, i]
        kp = joint[_KP, i]
        kd = joint[_KD, i]
        keep = joint[_KEEP, i]
        rate = joint[_RATE, i]
        lead = joint[_LEAD, i]
        offset = joint[_OFFSET, i]
        null = joint[_NULL, i]
        kv = joint[_KV, i]
        supply = joint[_SUPPLY, i]
        tank = joint[_TANK, i]
        laminar_sq = joint[_LAMINAR_SQ, i]
        ki_h = joint[_KI_H, i]
        integral_limit = joint[_INTEGRAL_LIMIT, i]
        force_high = joint[_FORCE_HIGH, i]
        force_low = joint[_FORCE_LOW, i]
        pressure_scaled = joint[_PRESSURE_SCALED, i] > 0.5
        root_half = math.sqrt(0.5 * (supply - tank))
        qc = min(max(q[i], q_lower), q_upper)
        r = c0 + qc * (c1 + qc * c2)
        x = qc * (c0 + qc * (c1_half + qc * c2_third)) - x_lower
        xdot = r * v[i]
        # Piston acceleration over the last period; the velocity is extrapolated with it over
        # the sub-steps, and the compensation leads by `lead`.
        xddot = (xdot - state[6 * n + i]) * (1.0 / period)
        state[6 * n + i] = xdot
        # Load cell r(q) F = (r Aa) pa + (r (-Ab)) pb.
        r_area_a = r * area_a
        r_area_b = r * -area_b
        u = 0.0
        for k in range(substeps):
            t = substep_times[k, 0]
            t_half = substep_times[k, 1]
            xdot_k = xdot + xddot * t
            x_k = min(max(x + (xdot + xddot * t_half) * t, 0.0), stroke)
            # Linearly implicit Euler per chamber, p+ = p + h beta/V f / (1 - h beta/V df/dp),
            # written p+ = p + f / (V / (h beta) - df/dp); the leak's part of -df/dp is leak.
            denominator_a = (dead_volume + area_a * x_k) / beta_h + leak
            denominator_b = ((dead_volume + area_b * stroke) + -area_b * x_k) / beta_h + leak
            pa = state[2 * n + i]
            pb = state[3 * n + i]
            # Force loop on the load cell.
            error = joint[_DESIRED, i] - (r_area_a * pa + r_area_b * pb)
            de = state[5 * n + i] * keep + (error - state[4 * n + i]) * rate
            state[5 * n + i] = de
            state[4 * n + i] = error
            # Integral, held to its limit; frozen while the valve, or the chambers, saturate
            # the way the error pushes (conditional integration: no wind-up against the
            # valve's stop or against a force the supply cannot give).
            integral = state[7 * n + i]
            grown = min(max(integral + ki_h * error, -integral_limit), integral_limit)
            compensation = kvc[i] * (xdot_k + lead * xddot)
            if pressure_scaled:
                compensation *= _compensation_scale(
                    compensation >= 0.0, pa, pb, x_k, dead_volume, area_a, area_b, stroke,
                    supply, tank, root_half)
            rest = kp * error + kd * de + (compensation + offset)
            u = rest + grown
            force = area_a * pa - area_b * pb
            if error > 0.0:
                frozen = u > 1.0 or force > force_high
            else:
                frozen = u < -1.0 or force < force_low
            if frozen:
                grown = min(max(integral, -integral_limit), integral_limit)
                u = rest + grown
            state[7 * n + i] = grown
            u = min(max(u, -1.0), 1.0)
            # Spool, exact ZOH step, limited to its travel.
            x0 = state[i]
            x1 = state[n + i]
            state[n + i] = spool[1, i] * x0 + spool[3, i] * x1 + spool[5, i] * u
            xv = min(max(spool[0, i] * x0 + spool[2, i] * x1 + spool[4, i] * u, -1.0), 1.0)
            state[i] = xv
            # Chambers, one linearly implicit Euler step (`_chamber_step`).
            pa, pb = _chamber_step(pa, pb, xv, xdot_k, denominator_a, denominator_b, null,
                                   supply, tank, laminar_sq, kv, leak, area_a, area_b)
            state[2 * n + i] = pa
            state[3 * n + i] = pb
        u_out[i] = u


def _interpreted(*kernels):
    """The kernels' own Python sources, bound to one namespace in which they call each other
    uncompiled and math.sqrt is pydrake's (which takes AutoDiffXd): {name: function}."""
    namespace = {**globals(), "math": types.SimpleNamespace(sqrt=_sqrt)}
    for compiled in kernels:
        namespace[compiled.__name__] = types.FunctionType(
            compiled.py_func.__code__, namespace, compiled.__name__)
    return {compiled.__name__: namespace[compiled.__name__] for compiled in kernels}


# `_step` for any scalar type (AutoDiffXd for Drake's `Linearize`): the compiled step's own
# Python source, run by the interpreter with pydrake's sqrt (which takes AutoDiffXd) in place of
# math.sqrt, on object arrays; one set of equations for both. Slow: for linearisation, not
# simulation. min/max pick one argument, so a saturated quantity's derivative is the bound's
# (zero), as the model's. On floats it equals the compiled `_step`
# (tests/test_torque_loop_linearization.py).
_step_scalar = _interpreted(_step, _orifice, _compensation_scale, _chamber_step)["_step"]


@dataclass
class HydraulicJointConfig:
    """Physical parameters and force-loop gains of one joint's actuator (SI units).

    Source tags: [seed] stated in the seed slides, [cfg] read from the robot's public
    configuration, [est] an engineering estimate of this project.
    """

    # Joint name (matched against the plant's joint names by the builder).
    name: str = "KFE"
    # Supply pressure [Pa] [seed/cfg: 3000 psi].
    supply_pressure: float = 21e6
    # Tank (return) pressure [Pa] [est: ~0].
    tank_pressure: float = 0.0
    # Oil bulk modulus including hose compliance [Pa] [est: 0.7-1.4 GPa].
    bulk_modulus: float = 1.0e9
    # Valve rated flow [m^3/s] [seed: Moog 30 series, about 12 L/min].
    rated_flow: float = 12.0 * _LITRE_PER_MINUTE
    # Total valve pressure drop at which rated_flow is given (two metering edges) [Pa] [seed: 7 MPa].
    rated_valve_drop: float = 7e6
    # Equivalent opening of each metering edge at null, as a fraction of full opening; models the
    # null leakage of a real valve, which holds the chambers near half supply [est].
    null_opening: float = 0.002
    # Pressure drop below which the orifice law is regularised to laminar flow [Pa] [est].
    laminar_pressure_drop: float = 1e5
    # Spool natural frequency [Hz] [seed/est: ~150 Hz].
    spool_natural_frequency: float = 150.0
    # Spool damping ratio [-] [seed/est: ~0.7].
    spool_damping: float = 0.7
    # Cap-side piston area [m^2] [est, within the 0.8-4.4 cm^2 of REFERENCE section 2].
    piston_area_a: float = 4.4e-4
    # Rod-side piston area [m^2] [est: double-ended rod, equal to piston_area_a].
    piston_area_b: float = 4.4e-4
    # Hose and port volume of each chamber [m^3] [est].
    dead_volume: float = 4e-6
    # Leakage across the piston [m^3/(s Pa)] [est].
    piston_leakage: float = 2e-14
    # Moment arm polynomial r(q) = c0 + c1 q + c2 q^2 [m, m/rad, m/rad^2]
    # [seed: knee 0.032 m at zero angle, up to 0.077 m flexed; shape est].
    moment_arm_coefficients: List[float] = field(
        default_factory=lambda: [0.032, 0.035, -0.0064])
    # Joint range that sets the piston stroke [rad] [cfg].
    joint_lower_limit: float = 0.01
    joint_upper_limit: float = 2.08
    # Force loop gains: proportional [1/(N m)] [est, hand-set].
    proportional_gain: float = 2.5e-4
    # Derivative gain on the torque error [s/(N m)] [est, hand-set].
    derivative_gain: float = 0.0
    # Integral gain on the torque error [1/(N m s)] [seed: the force loop is a PID; value est].
    integral_gain: float = 0.0
    # Most the integral term may command, as a share of the valve's travel [-] (anti-windup)
    # [est: the standing opening it holds against the leakages is at most about 0.01, at a
    # joint's whole torque (4 % short x Kp x torque)].
    integral_limit: float = 0.05
    # Cut-off of the first-order filter on the error derivative [Hz] [est].
    derivative_filter_frequency: float = 300.0
    # Velocity compensation schedule K_vc(q) [s/m], piecewise linear over joint position [rad];
    # an empty list of gains means: use the analytic mid-stroke value k_x / k_u (hand-set).
    velocity_compensation_positions: List[float] = field(default_factory=list)
    velocity_compensation_gains: List[float] = field(default_factory=list)
    # Lead of the velocity compensation [s]: K_vc (x' + lead x'') with x'' estimated from the
    # last period, so the flow command arrives through the spool's lag (about 2 zeta / wn)
    # when the piston's flow does [est].
    velocity_compensation_lead: float = 1.5e-3
    # Constant valve offset c (null bias) [-].
    valve_offset: float = 0.0

    def flow_gain(self) -> float:
        """K_v of one metering edge [m^3/(s sqrt(Pa))], rated flow at half the rated valve drop."""
        return self.rated_flow / np.sqrt(0.5 * self.rated_valve_drop)

    def moment_arm(self, q):
        """r(q) [m] for joint angle(s) q [rad]."""
        c0, c1, c2 = self.moment_arm_coefficients
        q = np.clip(q, self.joint_lower_limit, self.joint_upper_limit)
        return c0 + q * (c1 + q * c2)

    def piston_position(self, q):
        """x(q) - x(q_lower) [m]: the integral of the moment arm from the lower joint limit."""
        c0, c1, c2 = self.moment_arm_coefficients

        def prim(a):
            return a * (c0 + a * (c1 / 2 + a * c2 / 3))

        q = np.clip(q, self.joint_lower_limit, self.joint_upper_limit)
        return prim(q) - prim(self.joint_lower_limit)

    def stroke(self) -> float:
        """Piston stroke over the joint range [m]."""
        return float(self.piston_position(self.joint_upper_limit))

    def chamber_volumes(self, q):
        """(Va, Vb) [m^3] at joint angle(s) q."""
        x = self.piston_position(q)
        return (self.dead_volume + self.piston_area_a * x,
                self.dead_volume + self.piston_area_b * (self.stroke() - x))

    def linearised_force_gains(self, q, pa=None, pb=None):
        """(k_u, k_x) of ``Fdot = k_u u - k_x xdot`` at angle q and pressures (default half supply).

        Small-signal model around a centred spool: k_u [N/s per unit valve command],
        k_x [N/m].
        """
        ps, pt = self.supply_pressure, self.tank_pressure
        pa = 0.5 * (ps + pt) if pa is None else pa
        pb = 0.5 * (ps + pt) if pb is None else pb
        va, vb = self.chamber_volumes(q)
        kv = self.flow_gain()
        beta = self.bulk_modulus
        aa, ab = self.piston_area_a, self.piston_area_b
        # Opening the valve (u > 0) connects supply->a and b->tank.
        k_u = beta * kv * (aa * np.sqrt(max(ps - pa, 0.0)) / va
                           + ab * np.sqrt(max(pb - pt, 0.0)) / vb)
        k_x = beta * (aa * aa / va + ab * ab / vb)
        return k_u, k_x

    def analytic_velocity_compensation(self, q) -> float:
        """k_x / k_u at angle q, half-supply pressures [s/m]."""
        k_u, k_x = self.linearised_force_gains(q)
        return k_x / k_u

    def validate(self, where: str = "actuator.joints[]") -> None:
        """Raises ScenarioError for a non-physical value, naming the key."""
        positive = ["supply_pressure", "bulk_modulus", "rated_flow", "rated_valve_drop",
                    "laminar_pressure_drop", "spool_natural_frequency", "spool_damping",
                    "piston_area_a", "piston_area_b", "dead_volume",
                    "derivative_filter_frequency"]
        for key in positive:
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise ScenarioError(
                    f"{key} must be > 0, got {value} (scenario key {where}.{key})")
        for key in ["null_opening", "piston_leakage", "proportional_gain", "derivative_gain",
                    "integral_gain", "integral_limit"]:
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ScenarioError(
                    f"{key} must be >= 0, got {value} (scenario key {where}.{key})")
        if not self.tank_pressure < self.supply_pressure:
            raise ScenarioError(
                f"tank_pressure must be < supply_pressure, got {self.tank_pressure} >= "
                f"{self.supply_pressure} (scenario key {where}.tank_pressure)")
        if len(self.moment_arm_coefficients) != 3:
            raise ScenarioError(
                f"moment_arm_coefficients needs 3 values, got {self.moment_arm_coefficients} "
                f"(scenario key {where}.moment_arm_coefficients)")
        if not self.joint_lower_limit < self.joint_upper_limit:
            raise ScenarioError(
                f"joint_lower_limit must be < joint_upper_limit, got {self.joint_lower_limit}, "
                f"{self.joint_upper_limit} (scenario key {where}.joint_lower_limit)")
        grid = np.linspace(self.joint_lower_limit, self.joint_upper_limit, 41)
        if np.any(self.moment_arm(grid) <= 0):
            raise ScenarioError(
                f"moment arm must stay > 0 over the joint range, coefficients "
                f"{self.moment_arm_coefficients} (scenario key {where}.moment_arm_coefficients)")
        if len(self.velocity_compensation_positions) != len(self.velocity_compensation_gains):
            raise ScenarioError(
                f"velocity_compensation_positions and _gains must have equal lengths, got "
                f"{len(self.velocity_compensation_positions)} and "
                f"{len(self.velocity_compensation_gains)} (scenario key {where})")
        if np.any(np.diff(self.velocity_compensation_positions) <= 0):
            raise ScenarioError(
                f"velocity_compensation_positions must increase, got "
                f"{self.velocity_compensation_positions} (scenario key {where})")


# Per-joint estimates, by joint kind (a leg's, the torso's, an arm's). Torque limits set the
# areas: the largest torque at supply pressure on the smallest moment arm is about the joint's
# torque limit.
_SARCOS_JOINTS = {
    # kind: (area [m^2], moment arm coefficients, range [rad], hand-set Kp [1/(N m)])
    "HFE": (2.2e-4, [0.050, 0.0, -0.004], (-0.49, 1.59), 4.0e-4),   # 226 N m [cfg]
    "HAA": (1.3e-4, [0.040, 0.004, 0.0], (-0.51, 0.25), 7.0e-4),    # 107 N m [cfg]
    # Rotary actuator [seed]: constant moment arm, displacement = area * arm = 2.0e-6 m^3/rad.
    "HFR": (0.8e-4, [0.025, 0.0, 0.0], (-0.44, 0.44), 2.0e-3),     # 42 N m [cfg]
    "KFE": (4.4e-4, [0.032, 0.035, -0.0064], (0.01, 2.08), 5.0e-4),  # 293 N m [cfg]
    "AR": (1.2e-4, [0.030, 0.0, 0.0], (-0.26, 0.26), 1.2e-3),      # 74 N m [cfg]
    # Ankle linkages: the moment arm varies most (the seed's hard case) [est].
    "AFE": (2.2e-4, [0.045, 0.020, -0.020], (-0.53, 0.69), 5.0e-4),  # 202 N m [cfg]
    "AAA": (2.0e-4, [0.040, 0.030, 0.050], (-0.27, 0.26), 6.0e-4),   # 167 N m [cfg]
    # Torso and the 25-DoF model's arms: every number [est], sized the same way from the
    # model's torque limits (models/sarcos_lower_body/README.md), Kp scaled with 1 / area as
    # the legs' are. Rotations (TR, HR) are rotary actuators like HFR.
    "TR": (1.9e-4, [0.025, 0.0, 0.0], (-0.31, 0.31), 6.0e-4),       # 100 N m [est]
    "TAA": (1.8e-4, [0.040, 0.0, 0.0], (-0.48, 0.48), 6.0e-4),      # 150 N m [est]
    "TFE": (1.9e-4, [0.050, 0.0, -0.004], (-0.17, 0.61), 5.0e-4),   # 200 N m [est]
    "SFE": (1.4e-4, [0.040, 0.0, 0.0], (-1.0, 2.8), 7.0e-4),        # 120 N m [est]
    "SAA": (1.4e-4, [0.040, 0.0, 0.0], (-1.6, 0.2), 7.0e-4),        # 120 N m [est]
    "HR": (1.1e-4, [0.025, 0.0, 0.0], (-1.0, 1.0), 1.5e-3),         # 60 N m [est]
    "EB": (1.1e-4, [0.035, 0.0, 0.0], (0.0, 2.4), 1.2e-3),          # 80 N m [est]
}

SARCOS_JOINT_KINDS = tuple(_SARCOS_JOINTS)

# Corner frequency of every joint's integral term, Ki = Kp 2 pi f [Hz] [est]. The integral
# raises the knee's 15 Hz / 5 N m bench response (amplitude ratio 0.98 without it, 1.04 at 2 Hz,
# 1.06 at 3 Hz, 1.11 at 5 Hz, 1.20 at 10 Hz: the seed's test wants 0.9-1.1), and on a joint held
# by a 5000 N m/rad load it brings 30 % of the torque limit within 0.5 % after 70-230 ms at 2 Hz
# (and never without it: 1.2-4.8 % short). examples/torque_tracking.py, tests/test_hydraulic_actuator.py.
INTEGRAL_CORNER_HZ = 2.0


def sarcos_joint_kind(joint_name: str) -> str:
    """The joint kind (a leg's "HAA", ..., "AAA", the torso's "TR", "TAA", "TFE", an arm's "SFE",
    "SAA", "HR", "EB") a joint name refers to, e.g. "l_KFE" -> "KFE"."""
    # The kind is the name's last "_"-separated token: "R_HR" is a humeral rotation, and a name
    # that merely contains a kind ("L_STRUT" holds "TR") is none.
    token = joint_name.upper().rsplit("_", 1)[-1]
    token = {"KNEE": "KFE"}.get(token, token)
    if token in _SARCOS_JOINTS:
        return token
    raise ScenarioError(
        f"cannot tell the Sarcos joint kind of '{joint_name}': the kind is the name's last "
        f"'_'-separated token (R_KFE, l_knee), one of {list(_SARCOS_JOINTS)} (scenario key "
        f"actuator.joints[].name)")


def sarcos_joint_config(joint_name: str, lower: float | None = None,
                        upper: float | None = None) -> HydraulicJointConfig:
    """Default parameters of a Sarcos joint, by name (kind found by `sarcos_joint_kind`).

    Args:
        joint_name: e.g. "R_KFE" or "KFE".
        lower, upper: the model's joint range [rad] (default the table's, the right side's).
            A range that mirrors the table's (the left leg's ab/adduction joints, the left
            arm's SAA) flips the sign of the odd moment-arm term, so the linkage mirrors too.
    """
    kind = sarcos_joint_kind(joint_name)
    area, coefficients, (table_lower, table_upper), kp = _SARCOS_JOINTS[kind]
    coefficients = list(coefficients)
    lower = table_lower if lower is None else float(lower)
    upper = table_upper if upper is None else float(upper)
    # A range that is the table's negated, and not the table's own, is the other side's. A
    # symmetric range cannot tell (its odd moment-arm term is 0 in every such kind). Exact to
    # 1e-6 rad: AAA's range is only 0.01 rad off symmetric, and a looser test (0.02 rad, as
    # before) took neither ankle for mirrored.
    same = abs(lower - table_lower) < 1e-6 and abs(upper - table_upper) < 1e-6
    negated = abs(lower + table_upper) < 1e-6 and abs(upper + table_lower) < 1e-6
    mirrored = negated and not same
    if mirrored:
        coefficients[1] = -coefficients[1]
    return HydraulicJointConfig(
        name=joint_name, piston_area_a=area, piston_area_b=area,
        moment_arm_coefficients=coefficients, joint_lower_limit=lower,
        joint_upper_limit=upper, proportional_gain=kp,
        integral_gain=kp * 2 * math.pi * INTEGRAL_CORNER_HZ)


def sarcos_actuator_config(plant, joint_names, update_period: float = 1e-3,
                           loop: "HydraulicLoopConfig | None" = None) -> "HydraulicActuatorConfig":
    """Actuators for `joint_names` of a finalized plant, ranges read from the plant.

    Args:
        plant: the MultibodyPlant holding the joints.
        joint_names: the driven joints in the plant's actuation order.
        update_period: the actuators' update period [s] (the control tick).
        loop: the force loops' settings (a scenario's `hydraulic` block will do); defaults if
            None.
    """
    joints = []
    for name in joint_names:
        joint = plant.GetJointByName(name)
        joints.append(sarcos_joint_config(name, joint.position_lower_limits()[0],
                                          joint.position_upper_limits()[0]))
    loop = loop if loop is not None else HydraulicLoopConfig()
    settings = {item.name: getattr(loop, item.name)
                for item in dataclasses.fields(HydraulicLoopConfig)}
    return HydraulicActuatorConfig(joints=joints, update_period=update_period, **settings)


@dataclass
class HydraulicLoopConfig:
    """The force loops' settings, shared by every joint's actuator: the fields of
    `HydraulicActuatorConfig` that a scenario chooses (through `Hydraulic`)."""

    # Velocity compensation K_vc(q) x' in the valve command on/off (bench comparison).
    velocity_compensation: bool = True
    # Sub-steps per update; the onboard force loop runs at update rate x substeps.
    substeps: int = 4
    # Scale K_vc(q) x' by the valve's flow gain at half supply (where K_vc = k_x / k_u is
    # identified) over its flow gain at the chambers' pressures, on the edges the motion opens
    # (at most 4x): a chamber near supply needs a wider opening for the same flow. Without it a
    # joint that holds a large torque while it moves gets too little compensation, and the
    # piston brakes the motion: on the 9.5 Ns torso-front push (hydraulic actuators, true
    # state) the knees lagged their command by 37-65 N m at 3-3.6 rad/s and the robot fell;
    # with it, it stands (CoM excursion 147 mm, ideal actuators 143 mm). [est]
    pressure_scaled_compensation: bool = False

    def validate_loop(self, key: str) -> None:
        """Raises ScenarioError naming `key` and the field for a bad setting."""
        check_integer(f"{key}.substeps", self.substeps)


@dataclass
class Hydraulic(HydraulicLoopConfig):
    """Hydraulic actuators, a scenario's `actuator: !Hydraulic {...}` (also the torque bench's
    actuator): the force loops' settings, and the tuned gains to apply to the Sarcos joints'
    hand-set ones.

    Attributes:
        gains_file: Tuned force-loop gains written by `examples/tune_actuators.py` ("" = the
            hand-set gains of `drake_hid.actuators.hydraulic`).
    """

    gains_file: str = ""


@dataclass
class HydraulicActuatorConfig(HydraulicLoopConfig):
    """The actuators of all driven joints, in the plant's actuation order: the force loops'
    settings (`HydraulicLoopConfig`), each joint's actuator and the update period."""

    # One entry per driven joint.
    joints: List[HydraulicJointConfig] = field(
        default_factory=lambda: [HydraulicJointConfig()])
    # Period of the discrete update [s] (the 1 kHz control tick).
    update_period: float = 1e-3

    def validate(self, key: str = "actuator") -> None:
        """Raises ScenarioError for an invalid value, naming `key` and the field."""
        if not self.joints:
            raise ScenarioError(f"{key}.joints must not be empty")
        check_number(f"{key}.update_period", self.update_period, 0.0, strict=True)
        self.validate_loop(key)
        for i, joint in enumerate(self.joints):
            joint.validate(f"{key}.joints[{i}]")


def _expm(matrix: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small matrices)."""
    norm = np.linalg.norm(matrix, ord=np.inf)
    squarings = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0.5 else 0
    scaled = matrix / (2.0 ** squarings)
    result = np.eye(matrix.shape[0])
    term = np.eye(matrix.shape[0])
    for k in range(1, 20):
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


class HydraulicCore:
    """The numeric actuator model, vectorised over N joints; no Drake dependency.

    State arrays (each shape (N,)): spool position and velocity, chamber pressures, previous
    torque error, filtered error derivative, previous piston velocity, the force loop's
    integral (in valve units). `step` advances them by one period in place.
    The LeafSystem wraps this class; the tuning tools run it directly with many parallel copies.
    """

    STATE_FIELDS = ("spool_position", "spool_velocity", "pressure_a", "pressure_b",
                    "previous_error", "error_derivative", "previous_piston_velocity",
                    "error_integral")
    STATE_SIZE_PER_JOINT = 8

    def __init__(self, config: HydraulicActuatorConfig):
        config.validate()
        self.config = copy.deepcopy(config)
        joints = self.config.joints
        self.num_joints = len(joints)
        self.period = float(config.update_period)
        self.substeps = int(config.substeps)
        self.substep_period = self.period / self.substeps
        self._read_parameters(joints)
        self._discretise_spools(joints)
        self.velocity_compensation_enabled = bool(config.velocity_compensation)
        self._tabulate_schedules(joints)
        self._tabulate_step_constants(joints)
        # The last sub-step's valve command.
        self._valve_command = np.zeros(self.num_joints)

    @staticmethod
    def _column(joints, attr) -> np.ndarray:
        """One field of every joint's config, shape (N,)."""
        return np.array([getattr(j, attr) for j in joints], dtype=float)

    def _read_parameters(self, joints) -> None:
        """The per-joint physical parameters and gains, as arrays (N,)."""
        def col(attr):
            return self._column(joints, attr)

        self.supply = col("supply_pressure")
        self.tank = col("tank_pressure")
        self.beta = col("bulk_modulus")
        self.kv = np.array([j.flow_gain() for j in joints])
        self.null_opening = col("null_opening")
        self.laminar = col("laminar_pressure_drop")
        self.area_a = col("piston_area_a")
        self.area_b = col("piston_area_b")
        self.dead_volume = col("dead_volume")
        self.leak = col("piston_leakage")
        self.coefficients = np.array([j.moment_arm_coefficients for j in joints], dtype=float)
        self.q_lower = col("joint_lower_limit")
        self.q_upper = col("joint_upper_limit")
        self.stroke = np.array([j.stroke() for j in joints])
        self.x_lower = self._primitive(self.q_lower)
        self.kp = col("proportional_gain")
        self.kd = col("derivative_gain")
        self.offset = col("valve_offset")
        self.lead = col("velocity_compensation_lead")
        # First-order filter of the error derivative, discretised exactly at the sub-step.
        self.derivative_alpha = 1.0 - np.exp(
            -2 * np.pi * col("derivative_filter_frequency") * self.substep_period)
        # Moment-arm polynomial, per joint.
        self._c0 = self.coefficients[:, 0].copy()
        self._c1 = self.coefficients[:, 1].copy()
        self._c2 = self.coefficients[:, 2].copy()

    def _discretise_spools(self, joints) -> None:
        """Exact ZOH discretisation of each joint's linear spool at the sub-step:
        `spool_a` (N, 2, 2), `spool_b` (N, 2)."""
        n, h = self.num_joints, self.substep_period
        self.spool_a = np.zeros((n, 2, 2))
        self.spool_b = np.zeros((n, 2))
        for i, j in enumerate(joints):
            wn = 2 * np.pi * j.spool_natural_frequency
            augmented = np.zeros((3, 3))
            augmented[0, 1] = 1.0
            augmented[1, 0] = -wn * wn
            augmented[1, 1] = -2 * j.spool_damping * wn
            augmented[1, 2] = wn * wn
            phi = _expm(augmented * h)
            self.spool_a[i] = phi[:2, :2]
            self.spool_b[i] = phi[:2, 2]

    def _tabulate_schedules(self, joints) -> None:
        """The velocity compensation schedules K_vc(q) (a joint without one gets the analytic
        mid-stroke k_x / k_u) and their tables for `velocity_compensation_gain`."""
        self._schedules = []
        for j in joints:
            if j.velocity_compensation_gains:
                self._schedules.append((np.array(j.velocity_compensation_positions, float),
                                        np.array(j.velocity_compensation_gains, float)))
            else:
                mid = 0.5 * (j.joint_lower_limit + j.joint_upper_limit)
                gain = j.analytic_velocity_compensation(mid)
                self._schedules.append((np.array([mid]), np.array([gain])))
        self._constant_schedule = all(len(s[0]) == 1 for s in self._schedules)
        self._constant_gains = np.array([s[1][0] for s in self._schedules])
        # The schedules padded to one (N, M) table for a vectorised np.interp: knots past a
        # schedule's end are +inf (never counted), and each knot carries the slope to the next
        # (0 at the last). Lookups use flat indices row * M + knot.
        width = max(len(s[0]) for s in self._schedules)
        self._schedule_first = np.array([s[0][0] for s in self._schedules])
        self._schedule_last = np.array([s[0][-1] for s in self._schedules])
        self._schedule_q = np.full((len(joints), width), np.inf)
        gains_table, slopes = np.zeros((len(joints), width)), np.zeros((len(joints), width))
        for i, (positions, gains) in enumerate(self._schedules):
            self._schedule_q[i, :len(positions)] = positions
            gains_table[i, :len(gains)] = gains
            slopes[i, :len(gains) - 1] = np.diff(gains) / np.diff(positions)
        self._schedule_row_start = np.arange(len(joints), dtype=np.int64) * width - 1
        self._schedule_out = np.zeros(len(joints))
        self._schedule_q_flat = self._schedule_q.ravel()
        self._schedule_k_flat = gains_table.ravel()
        self._schedule_slope_flat = slopes.ravel()

    def _tabulate_step_constants(self, joints) -> None:
        """The compiled step's inputs: per-joint constants one row each (`_JOINT_ROWS`; the row
        `desired` receives each step's torque command), the spools' ZOH rows and the sub-step
        times."""
        n, h = self.num_joints, self.substep_period
        values = {
            "q_lower": self.q_lower, "q_upper": self.q_upper, "c0": self._c0, "c1": self._c1,
            "c2": self._c2, "c1_half": self._c1 / 2, "c2_third": self._c2 / 3,
            "x_lower": self.x_lower, "stroke": self.stroke, "area_a": self.area_a,
            "area_b": self.area_b, "dead_volume": self.dead_volume, "beta_h": self.beta * h,
            "leak": self.leak, "kp": self.kp, "kd": self.kd,
            # error-derivative filter: de <- keep de + rate (e - e_prev)
            "keep": 1.0 - self.derivative_alpha, "rate": self.derivative_alpha / h,
            "lead": self.lead, "offset": self.offset, "null": self.null_opening, "kv": self.kv,
            "supply": self.supply, "tank": self.tank, "laminar_sq": self.laminar ** 2,
            "period": np.full(n, self.period),
            "ki_h": self._column(joints, "integral_gain") * h,
            "integral_limit": self._column(joints, "integral_limit"),
            # the chambers' force span, less 2 % at each end: beyond, the integral stops
            "force_high": self.area_a * self.supply - self.area_b * self.tank
            - 0.02 * (self.area_a + self.area_b) * (self.supply - self.tank),
            "force_low": self.area_a * self.tank - self.area_b * self.supply
            + 0.02 * (self.area_a + self.area_b) * (self.supply - self.tank),
            "pressure_scaled": np.full(n, float(self.config.pressure_scaled_compensation)),
            "desired": np.zeros(n)}
        self._joint_table = np.array([values[row] for row in _JOINT_ROWS], dtype=float)
        # Spool ZOH step: [xv; xv'] <- [A00; A10] xv + [A01; A11] xv' + [B0; B1] u, as rows
        # [A00, A10, A01, A11, B0, B1].
        self._spool_table = np.array([self.spool_a[:, 0, 0], self.spool_a[:, 1, 0],
                                      self.spool_a[:, 0, 1], self.spool_a[:, 1, 1],
                                      self.spool_b[:, 0], self.spool_b[:, 1]])
        # Per sub-step k: [k h, 0.5 k h].
        self._substep_times = np.array([[k * h, 0.5 * k * h] for k in range(self.substeps)])

    # --- geometry -------------------------------------------------------------------------
    def _primitive(self, q):
        c = self.coefficients
        return q * (c[:, 0] + q * (c[:, 1] / 2 + q * c[:, 2] / 3))

    def moment_arm(self, q: np.ndarray) -> np.ndarray:
        """r(q) [m], shape (N,)."""
        q = np.minimum(np.maximum(q, self.q_lower), self.q_upper)
        return self._c0 + q * (self._c1 + q * self._c2)

    def velocity_compensation_gain(self, q: np.ndarray) -> np.ndarray:
        """K_vc(q) [s/m], shape (N,); zero when compensation is disabled."""
        if not self.velocity_compensation_enabled:
            return np.zeros(self.num_joints)
        if self._constant_schedule:
            return self._constant_gains
        if isinstance(q, np.ndarray) and q.dtype == np.float64:
            _schedule_gains(q, self._schedule_first, self._schedule_last, self._schedule_q,
                            self._schedule_k_flat, self._schedule_slope_flat,
                            self._schedule_row_start, self._schedule_out)
            return self._schedule_out.copy()
        # np.interp per joint, for all joints at once: q held to each schedule's span, then
        # the knot at or below it (how many knots lie at or below q, less one).
        q = np.minimum(np.maximum(q, self._schedule_first), self._schedule_last)
        knot = np.count_nonzero(self._schedule_q <= q[:, None], axis=1) + \
            self._schedule_row_start
        return self._schedule_k_flat.take(knot) + self._schedule_slope_flat.take(knot) * (
            q - self._schedule_q_flat.take(knot))

    # --- state ----------------------------------------------------------------------------
    def initial_state(self, torque: np.ndarray | None = None,
                      q: np.ndarray | None = None) -> np.ndarray:
        """State vector, shape (8N,), holding `torque` [N m] at angle q (default zero torque).

        Chamber pressures are placed symmetrically about half supply so that
        ``r(q) (Aa pa - Ab pb) = torque`` (clipped to what the supply can give).
        """
        n = self.num_joints
        state = np.zeros(8 * n)
        mid = 0.5 * (self.supply + self.tank)
        pa = mid.copy()
        pb = mid.copy()
        if torque is not None:
            q = np.zeros(n) if q is None else np.asarray(q, float)
            force = np.asarray(torque, float) / self.moment_arm(q)
            # Aa (mid + d) - Ab (mid - d) = F  ->  d = (F - (Aa - Ab) mid) / (Aa + Ab)
            d = (force - (self.area_a - self.area_b) * mid) / (self.area_a + self.area_b)
            pa = np.clip(mid + d, self.tank, self.supply)
            pb = np.clip(mid - d, self.tank, self.supply)
        state[2 * n:3 * n] = pa
        state[3 * n:4 * n] = pb
        return state

    def piston_force(self, state: np.ndarray) -> np.ndarray:
        n = self.num_joints
        return self.area_a * state[2 * n:3 * n] - self.area_b * state[3 * n:4 * n]

    def torque(self, state: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Joint torque r(q) F [N m], shape (N,)."""
        return self.moment_arm(q) * self.piston_force(state)

    # --- dynamics -------------------------------------------------------------------------
    def step(self, state: np.ndarray, desired_torque: np.ndarray, q: np.ndarray,
             v: np.ndarray, valve_command_out: np.ndarray | None = None) -> np.ndarray:
        """Advances `state` (shape (8N,)) by one period in place and returns it.

        Args:
            state: actuator state, modified in place.
            desired_torque: torque command [N m], shape (N,), held over the period.
            q, v: joint angle [rad] and velocity [rad/s] at the period's start, shape (N,); the
                piston velocity is extrapolated over the sub-steps with the acceleration since
                the last period.
            valve_command_out: optional array (N,) receiving the last valve command.

        Cost: the update runs every control tick, so all of it but the velocity
        compensation's gain schedule runs in the compiled `_step` (numba): scalar loops over
        the joints and sub-steps, on the constants of `_joint_table`.
        """
        table = self._joint_table
        table[_DESIRED] = desired_torque
        # the valve offset read afresh: the tuning's open-loop runs set `offset` per step
        table[_OFFSET] = self.offset
        u = self._valve_command
        _step(state, np.asarray(q, float), np.asarray(v, float),
              np.asarray(self.velocity_compensation_gain(q), float), table,
              self._spool_table, self._substep_times, u)
        if valve_command_out is not None:
            valve_command_out[:] = u
        return state

    def step_scalar(self, state, desired_torque, q, v):
        """`step` for any scalar type (AutoDiffXd for `Linearize`), on copies: returns
        (new state, last valve command), object arrays. Interpreted (`_step_scalar`), so
        slow; equal to `step` on floats. Its derivatives are those of the model's smooth
        pieces: at a saturation (valve, integral limit or freeze, pressure limits, stroke
        ends) or a metering edge's switch at xv = 0 they are one side's."""
        table = self._joint_table.astype(object)
        table[_OFFSET] = self.offset
        table[_DESIRED] = list(desired_torque)
        state = np.array(list(state), dtype=object)
        q, v = np.array(list(q), dtype=object), np.array(list(v), dtype=object)
        u = np.zeros(self.num_joints, dtype=object)
        kvc = np.asarray(self.velocity_compensation_gain(q), dtype=object)
        _step_scalar(state, q, v, kvc, table, self._spool_table.astype(object),
                     self._substep_times.astype(object), u)
        return state, u


@TemplateSystem.define("HydraulicActuator_", T_list=[float, AutoDiffXd])
def HydraulicActuator_(T):
    """The actuator for scalar type T: `HydraulicActuator` (float) simulates with the compiled
    step; `HydraulicActuator_[AutoDiffXd]` (what Drake's `Linearize` converts it to) takes
    `HydraulicCore.step_scalar`, the same equations in plain Python."""

    class Impl(LeafSystem_[T]):
        """Hydraulic joint actuators with their force loops, vectorised over N joints.

        Input ports:
            desired_torque: torque command of the whole-body controller [N m], size N.
            joint_state: [q; v] of the driven joints [rad; rad/s], size 2N.
        Output ports:
            torque: torque the pistons apply on the joints [N m], size N (to the plant's
                actuation).
            measured_torque: ideal load-cell reading r(q) F [N m], size N (noise:
                sensors.LoadCell).
            pressures: chamber pressures [pa; pb] [Pa], size 2N.
            valve_command: last valve command u of the force loop [-], size N.

        Discrete state (one group, 9N, so that Drake sees a difference-equation system):
        spool position, spool velocity, pa, pb, previous error, filtered error derivative,
        previous piston velocity, the force loop's integral (the core's 8N), then the last
        valve command (N); updated periodically every `config.update_period`.
        """

        def _construct(self, config: HydraulicActuatorConfig, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.core = HydraulicCore(config)
            self.config = self.core.config
            n = self.num_joints = self.core.num_joints
            self._core_size = 8 * n
            self._state_index = self.DeclareDiscreteState(
                np.concatenate([self.core.initial_state(), np.zeros(n)]))
            self._desired = self.DeclareVectorInputPort("desired_torque", n)
            self._joint_state = self.DeclareVectorInputPort("joint_state", 2 * n)
            self.DeclarePeriodicDiscreteUpdateEvent(
                self.config.update_period, 0.0,
                self._update if T == float else self._update_scalar)
            state_ticket = self.discrete_state_ticket(self._state_index)
            inputs = {state_ticket, self._joint_state.ticket()}
            # The plant evaluates `torque` (cached on these prerequisites, so once per state);
            # `measured_torque` reads the cached `torque` instead of computing it again.
            self._torque_port = self.DeclareVectorOutputPort("torque", n, self.CalcTorque,
                                                             prerequisites_of_calc=inputs)
            self.DeclareVectorOutputPort(
                "measured_torque", n, self.CalcMeasuredTorque,
                prerequisites_of_calc={self._torque_port.cache_entry().ticket()})
            self.DeclareVectorOutputPort("pressures", 2 * n, self.CalcPressures,
                                         prerequisites_of_calc={state_ticket})
            self.DeclareVectorOutputPort("valve_command", n, self.CalcValveCommand,
                                         prerequisites_of_calc={state_ticket})
            self._scratch_u = np.zeros(n)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.config, converter=converter)
            self.core.offset = other.core.offset.copy()

        def SetInitialTorque(self, context, torque, q) -> None:
            """Sets the chamber pressures of `context` so that the pistons hold `torque` at
            `q`."""
            state = context.get_discrete_state(self._state_index).CopyToVector()
            state[:self._core_size] = self.core.initial_state(np.asarray(torque, float),
                                                              np.asarray(q, float))
            context.SetDiscreteState(self._state_index, state)

        def SetInitialJointVelocity(self, context, v, q) -> None:
            """Sets the remembered piston velocity (used to estimate acceleration) from
            [q, v]."""
            n = self.num_joints
            state = context.get_discrete_state(self._state_index).CopyToVector()
            state[6 * n:7 * n] = self.core.moment_arm(np.asarray(q, float)) * np.asarray(v,
                                                                                         float)
            context.SetDiscreteState(self._state_index, state)

        def _inputs(self, context):
            tau = self._desired.Eval(context)
            xq = self._joint_state.Eval(context)
            if not (all_finite(_values(tau)) and all_finite(_values(xq))):
                time = _value(context.get_time())
                raise SignalError(
                    f"HydraulicActuator got a non-finite input at t={time:.4f}: "
                    f"desired_torque={_values(tau)}, joint_state={_values(xq)}")
            return tau, xq

        def _update(self, context, discrete_state):
            tau, xq = self._inputs(context)
            n = self.num_joints
            values = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
            # the core's 8N in place (a view), then the valve command
            self.core.step(values[:self._core_size], tau, xq[:n], xq[n:], self._scratch_u)
            values[self._core_size:] = self._scratch_u

        def _update_scalar(self, context, discrete_state):
            tau, xq = self._inputs(context)
            n = self.num_joints
            state = context.get_discrete_state(self._state_index).CopyToVector()
            core_state, u = self.core.step_scalar(state[:self._core_size], tau, xq[:n], xq[n:])
            discrete_state.get_mutable_vector(self._state_index).SetFromVector(
                np.concatenate([core_state, u]))

        def CalcTorque(self, context, output):
            xq = self._joint_state.Eval(context)
            state = _read(context.get_discrete_state(self._state_index))
            torque = self.core.torque(state[:self._core_size], xq[:self.num_joints])
            if not all_finite(_values(torque)):
                raise SignalError(f"HydraulicActuator torque is not finite: {_values(torque)}")
            output.SetFromVector(torque)

        def CalcMeasuredTorque(self, context, output):
            output.SetFromVector(self._torque_port.Eval(context))

        def CalcPressures(self, context, output):
            n = self.num_joints
            state = _read(context.get_discrete_state(self._state_index))
            output.SetFromVector(state[2 * n:4 * n])

        def CalcValveCommand(self, context, output):
            state = _read(context.get_discrete_state(self._state_index))
            output.SetFromVector(state[self._core_size:])

    return Impl


# The actuator on floats (the one a Diagram is built with).
HydraulicActuator = HydraulicActuator_[None]


def _read(vector) -> np.ndarray:
    """A BasicVector's values: a view on floats, a copy on AutoDiffXd (pydrake cannot
    reference object arrays)."""
    return vector.value() if isinstance(vector, BasicVector_[float]) else vector.CopyToVector()


def _value(scalar) -> float:
    """A scalar's value (an AutoDiffXd's, or a float)."""
    return scalar.value() if isinstance(scalar, AutoDiffXd) else float(scalar)


def _values(array) -> np.ndarray:
    """An array's values as floats (AutoDiffXd entries' values)."""
    array = np.asarray(array)
    if array.dtype != object:
        return array
    return np.array([_value(x) for x in array.ravel()]).reshape(array.shape)
