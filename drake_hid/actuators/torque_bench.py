"""The torque-tracking bench: one hydraulic joint of a fixed-base leg tracking a sine torque.

The seed's test (REFERENCE section 2): the knee of a leg hanging from a pelvis welded to the
world, shank and foot as load, commanded ``tau_hold + 5 sin(2 pi 15 t)`` N m, where ``tau_hold``
balances gravity at the initial angle. Every other joint of the robot is welded at 0 (held), so
the plant has one degree of freedom. The load-cell torque is compared with the command.

`build_torque_bench` returns the Diagram; `run_torque_bench` simulates it and fits the response.
"""


import copy
import dataclasses
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import WeldJoint
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder, ConstantVectorSource, Linearize, LogVectorOutput, Sine)

from drake_hid.actuators.hydraulic import (
    _INTEGRAL_LIMIT as _INTEGRAL_LIMIT_ROW, HydraulicActuator, HydraulicActuatorConfig,
    Hydraulic, sarcos_joint_config)
from drake_hid.actuators.tuning import JointLoad, TunedActuatorGains, sine_fit
from drake_hid.errors import ModelError
from drake_hid.robot.model import add_robot, BASE_LINK, nominal_joint_positions
from drake_hid.validation import check_number


@dataclass
class TorqueBench:
    """The seed's torque-tracking test: one joint of a fixed-base leg commanded a sine torque
    (a scenario's `run: !TorqueBench {...}`, and the bench's own settings).

    A scenario with this run runs the bench instead of a balance simulation (with the
    scenario's `duration_s`, `plant.time_step`, `plant.use_sampled_output_ports` and
    `actuator: !Hydraulic` settings) and reports amplitude ratio, phase lag and RMS error of
    the load-cell torque against the command.

    Attributes:
        joint: The driven joint (the knee by default; shank and foot are its load; all other
            joints are welded at 0).
        initial_position: Its initial (and mean) angle [rad] (nominal stance knee [cfg]).
        frequency_hz, amplitude_nm: The sine command [seed: 15 Hz, 5 N m].
        settle_s: The initial part of the run left out of the fit [s].
    """

    joint: str = "L_KFE"
    initial_position: float = 0.7
    frequency_hz: float = 15.0
    amplitude_nm: float = 5.0
    settle_s: float = 0.3

    def validate(self, key: str = "TorqueBench") -> None:
        """Raises ScenarioError naming `key` and the field for a bad sine or position (the
        joint and its range are checked against the robot when the bench is built)."""
        check_number(f"{key}.frequency_hz", self.frequency_hz, 0.0, strict=True)
        check_number(f"{key}.amplitude_nm", self.amplitude_nm, 0.0, strict=True)
        check_number(f"{key}.settle_s", self.settle_s, 0.0)
        check_number(f"{key}.initial_position", self.initial_position)


@dataclass
class BenchRun:
    """What a bench run takes besides the bench (`TorqueBench`), with the defaults of a
    scenario's: the run's length [s], the plant's time step [s] and sampled output ports
    (Drake's `MultibodyPlantConfig` fields of those names; the bench's plant keeps Drake's
    other defaults), the hydraulic settings, and optionally the driven joint's actuator (else
    the Sarcos defaults for that joint with `hydraulic`'s sub-steps and tuned gains; its
    velocity compensation and pressure scaling are `hydraulic`'s either way)."""

    duration_s: float = 1.0
    time_step: float = 1e-3
    use_sampled_output_ports: bool = True
    hydraulic: Hydraulic = field(default_factory=Hydraulic)
    actuator: Optional[HydraulicActuatorConfig] = None


@dataclass
class TorqueBenchResult:
    """The fitted response of the load-cell torque to the sine command."""

    # Load-cell / command amplitude at the command frequency [-].
    amplitude_ratio: float = 0.0
    # Phase lag of the load-cell torque behind the command [deg] (positive = lag).
    phase_lag_deg: float = 0.0
    # RMS of (load-cell torque - command) after `settle` [N m].
    rms_error_nm: float = 0.0
    # Samples: times [s], command and load-cell torque [N m], joint angle [rad].
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    command: np.ndarray = field(default_factory=lambda: np.zeros(0))
    measured: np.ndarray = field(default_factory=lambda: np.zeros(0))
    position: np.ndarray = field(default_factory=lambda: np.zeros(0))


def add_fixed_base_leg(plant, driven_joints):
    """Adds the robot with its pelvis welded to the world and all but `driven_joints` welded.

    Args:
        plant: a MultibodyPlant, not finalized.
        driven_joints: names of the joints left free (and actuated).
    Returns:
        The robot's ModelInstanceIndex.
    """
    instance = add_robot(plant, weld_torso=True)
    driven = set(driven_joints)
    for index in list(plant.GetJointIndices(instance)):
        joint = plant.get_joint(index)
        if joint.num_velocities() != 1 or joint.name() in driven:
            continue
        for actuator_index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(actuator_index)
            if actuator.joint().index() == joint.index():
                plant.RemoveJointActuator(actuator)
        parent, child = joint.frame_on_parent(), joint.frame_on_child()
        plant.RemoveJoint(joint)
        plant.AddJoint(WeldJoint(f"{joint.name()}_held", parent, child, RigidTransform()))
    names = {plant.get_joint(i).name() for i in plant.GetJointIndices(instance)}
    missing = driven - names
    if missing:
        # Every one-DoF joint was welded as "<name>_held" (none was driven).
        valid = sorted(n.removesuffix("_held") for n in names if n.endswith("_held"))
        raise ModelError(f"joints {sorted(missing)} are not in the robot model; valid joints: "
                         f"{valid}")
    # High enough that the hanging leg never reaches the ground (there is none anyway).
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, instance),
                     RigidTransform([0, 0, 1.2]))
    return instance


def leg_joint_loads(joint_names, positions=None, variant="lower_body") -> dict:
    """Each joint's load on the fixed-base robot: the inertia its actuator sees, others held.

    The inertia is the joint's diagonal entry of the mass matrix with the pelvis welded, at
    `positions` (default the variant's nominal stance angles), i.e. the distal links and the
    model's reflected actuator inertia about the axis with every other joint locked. A torso
    joint's includes the arms in the 25-DoF variant; a leg joint's differs between the
    variants only by their stances (the 25-DoF one's ankles are a little different).

    Args:
        joint_names: joints of `variant` (the torso's are not welded here).
        positions: {joint name: angle [rad]} (default `nominal_joint_positions(variant)`).
        variant: "lower_body" or "25dof".

    Returns:
        {joint name: JointLoad}.
    """
    from pydrake.multibody.plant import MultibodyPlant
    plant = MultibodyPlant(time_step=0.0)
    instance = add_robot(plant, variant=variant, weld_torso=False)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, instance))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    if positions is None:
        positions = nominal_joint_positions(variant)
    for name, value in dict(positions).items():
        if plant.HasJointNamed(name):
            plant.GetJointByName(name).set_angle(context, value)
    mass = plant.CalcMassMatrix(context)
    loads = {}
    for name in joint_names:
        if not plant.HasJointNamed(name):
            raise ModelError(f"joint {name!r} is not in the {variant!r} model")
        joint = plant.GetJointByName(name)
        i = joint.velocity_start()
        loads[name] = JointLoad(inertia=float(mass[i, i]))
    return loads


def build_torque_bench(config: TorqueBench, run: BenchRun | None = None):
    """Builds the bench Diagram (`run`: BenchRun's defaults if None).

    Returns:
        (diagram, parts): parts is a dict with "plant", "actuator", "hold_torque" [N m] and the
        loggers "command_log", "measured_log", "state_log".
    """
    run = run if run is not None else BenchRun()
    hydraulic = run.hydraulic
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=run.time_step,
                             use_sampled_output_ports=run.use_sampled_output_ports), builder)
    add_fixed_base_leg(plant, [config.joint])
    plant.Finalize()
    if plant.num_velocities() != 1 or plant.num_actuators() != 1:
        raise ModelError(f"the bench expects 1 DoF and 1 actuator, got "
                         f"{plant.num_velocities()} and {plant.num_actuators()}")
    joint = plant.GetJointByName(config.joint)
    lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
    if not lower <= config.initial_position <= upper:
        raise ModelError(f"initial position {config.initial_position} rad is outside "
                         f"{config.joint}'s range [{lower}, {upper}]")
    # Gravity torque to hold at the initial angle.
    context = plant.CreateDefaultContext()
    joint.set_angle(context, config.initial_position)
    hold = -float(plant.CalcGravityGeneralizedForces(context)[0])

    if run.actuator is None:
        actuator_config = HydraulicActuatorConfig(
            joints=[sarcos_joint_config(config.joint, lower, upper)], substeps=hydraulic.substeps)
        if hydraulic.gains_file:
            actuator_config = TunedActuatorGains.from_file(hydraulic.gains_file).apply(
                actuator_config)
    else:
        actuator_config = copy.deepcopy(run.actuator)
    actuator_config.velocity_compensation = hydraulic.velocity_compensation
    actuator_config.pressure_scaled_compensation = hydraulic.pressure_scaled_compensation
    actuator = builder.AddSystem(HydraulicActuator(actuator_config))
    actuator.set_name("hydraulic_actuator")

    sine = builder.AddNamedSystem(
        "torque_sine", Sine(config.amplitude_nm, 2 * np.pi * config.frequency_hz, 0.0, 1))
    offset = builder.AddNamedSystem("hold_torque", ConstantVectorSource([hold]))
    adder = builder.AddNamedSystem("desired_torque", Adder(2, 1))
    builder.Connect(sine.get_output_port(0), adder.get_input_port(0))
    builder.Connect(offset.get_output_port(), adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), actuator.GetInputPort("desired_torque"))
    builder.Connect(plant.get_state_output_port(), actuator.GetInputPort("joint_state"))
    builder.Connect(actuator.GetOutputPort("torque"), plant.get_actuation_input_port())
    period = actuator_config.update_period
    # Log at the control instants, before that instant's updates (the signals the loop sees).
    command_log = LogVectorOutput(adder.get_output_port(), builder, publish_period=period)
    measured_log = LogVectorOutput(actuator.GetOutputPort("measured_torque"), builder,
                                   publish_period=period)
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, publish_period=period)
    diagram = builder.Build()
    diagram.set_name("torque_bench")
    parts = dict(plant=plant, actuator=actuator, hold_torque=hold, command_log=command_log,
                 measured_log=measured_log, state_log=state_log)
    return diagram, parts


def _bench_simulator(config: TorqueBench, run: BenchRun | None = None):
    """The bench's Simulator at its initial state: the joint at `initial_position`, the pistons
    holding the gravity torque there. Returns (simulator, parts)."""
    diagram, parts = build_torque_bench(config, run)
    plant, actuator = parts["plant"], parts["actuator"]
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.GetJointByName(config.joint).set_angle(plant_context, config.initial_position)
    actuator.SetInitialTorque(actuator.GetMyMutableContextFromRoot(context),
                              [parts["hold_torque"]], [config.initial_position])
    return simulator, parts


def run_torque_bench(config: TorqueBench, run: BenchRun | None = None
                     ) -> TorqueBenchResult:
    """Simulates the bench (`run`: BenchRun's defaults if None) and fits amplitude ratio,
    phase lag and RMS error."""
    run = run if run is not None else BenchRun()
    simulator, parts = _bench_simulator(config, run)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(run.duration_s)
    command_log = parts["command_log"].FindLog(context)
    t = command_log.sample_times()
    command = command_log.data()[0]
    measured = parts["measured_log"].FindLog(context).data()[0]
    position = parts["state_log"].FindLog(context).data()[0]
    keep = t >= config.settle_s
    a_cmd, ph_cmd, c_cmd = sine_fit(t[keep], command[keep][:, None], config.frequency_hz)
    a_out, ph_out, _ = sine_fit(t[keep], measured[keep][:, None], config.frequency_hz)
    lag = -np.degrees(np.angle(np.exp(1j * (ph_out[0] - ph_cmd[0]))))
    rms = float(np.sqrt(np.mean((measured[keep] - command[keep]) ** 2)))
    return TorqueBenchResult(
        amplitude_ratio=float(a_out[0] / a_cmd[0]), phase_lag_deg=float(lag), rms_error_nm=rms,
        t=t, command=command, measured=measured, position=position)


@dataclass
class TorqueLoopLinearization:
    """The bench's torque loop linearised around its operating point (x[n+1] = A x[n] + B u[n],
    y[n] = C x[n] + D u[n]; u the command torque, y the delivered (load-cell) torque, both
    [N m]; period `period` [s]).

    The state is the actuator's discrete state (9N, `HydraulicActuator`) then the plant's
    [q; v]. Drake's `Linearize` takes one system with one discrete state group, so the
    actuator and the plant are each linearised by it (AutoDiffXd) and the loop between them
    (joint state into the actuator, its torque into the plant) closed here.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    period: float
    # The parts' own linear models: the actuator's from each input (desired torque, joint
    # state) to its torque, and the plant's from its actuation to its state.
    actuator_from_command: object = None
    actuator_from_joint_state: object = None
    plant: object = None
    # The operating point: the parts' float Contexts (inputs fixed), the command [N m].
    actuator_context: object = None
    plant_context: object = None
    command: float = 0.0
    # Largest |x[n+1] - x[n]| of the operating point over max(|x|, 1), per part: how far it
    # is from an equilibrium.
    equilibrium_residual: float = 0.0

    def frequency_response(self, frequency_hz) -> np.ndarray:
        """H(z) = C (z I - A)^-1 B + D at z = exp(j 2 pi f T), complex, shape of
        `frequency_hz`: the delivered over the commanded torque's phasor at f [Hz]."""
        frequency = np.atleast_1d(np.asarray(frequency_hz, float))
        identity = np.eye(self.A.shape[0])
        response = np.empty(frequency.shape, complex)
        for k, f in enumerate(frequency):
            z = np.exp(2j * np.pi * f * self.period)
            response[k] = (self.C @ np.linalg.solve(z * identity - self.A, self.B)
                           + self.D)[0, 0]
        return response.reshape(np.shape(frequency_hz))

    def gain_and_lag(self, frequency_hz: float):
        """(amplitude ratio [-], phase lag [deg], positive = lag) at `frequency_hz`, as
        `TorqueBenchResult` reports the simulated bench's."""
        h = complex(self.frequency_response(float(frequency_hz)))
        return abs(h), -float(np.degrees(np.angle(h)))


def linearize_torque_loop(config: TorqueBench, settle_s: float = 2.0,
                          run: BenchRun | None = None) -> TorqueLoopLinearization:
    """Linearises the bench's torque loop with Drake's `Linearize` at its operating point.

    The operating point is the bench with a constant command (the gravity hold torque, no
    sine) after `settle_s` [s] of simulation from its initial state, the force loop's
    integral settled. There the valve, the integral's limit and freeze, the pressure limits
    and the stroke ends are all inactive (checked; a `ModelError` says which is not), so the
    update is smooth but for the metering edges' switch at zero spool position: the model is
    the side of the spool's current sign (`HydraulicCore.step_scalar`). The plant runs without
    sampled output ports (their abstract state is no difference equation), which the 15 Hz
    bench allows: with them 1.039 / 22.6 deg, without 1.031 / 22.8 deg.
    """
    hold_config = dataclasses.replace(config, amplitude_nm=0.0)
    hold_run = dataclasses.replace(run if run is not None else BenchRun(),
                                   use_sampled_output_ports=False)
    simulator, parts = _bench_simulator(hold_config, hold_run)
    simulator.AdvanceTo(settle_s)
    root = simulator.get_context()
    plant, actuator = parts["plant"], parts["actuator"]
    command = float(parts["hold_torque"])

    # Float Contexts of the parts alone, their inputs fixed at the operating point.
    actuator_context = actuator.CreateDefaultContext()
    actuator_context.SetTime(root.get_time())
    actuator_context.SetDiscreteState(
        actuator.GetMyContextFromRoot(root).get_discrete_state_vector().CopyToVector())
    joint_state = plant.get_state_output_port().Eval(plant.GetMyContextFromRoot(root))
    actuator.GetInputPort("desired_torque").FixValue(actuator_context, [command])
    actuator.GetInputPort("joint_state").FixValue(actuator_context, joint_state)
    # The plant with its SceneGraph (it queries geometry in its step), a Diagram of one
    # discrete state group.
    leg, leg_plant = _leg_diagram(hold_config, hold_run)
    plant_context = leg.CreateDefaultContext()
    plant_context.SetTime(root.get_time())
    leg_plant.SetPositionsAndVelocities(leg_plant.GetMyMutableContextFromRoot(plant_context),
                                        joint_state)
    torque_port = actuator.GetOutputPort("torque")
    leg.get_input_port(0).FixValue(plant_context, torque_port.Eval(actuator_context))
    _check_operating_point(actuator, actuator_context)

    torque = torque_port.get_index()
    from_command = Linearize(actuator, actuator_context,
                             actuator.GetInputPort("desired_torque").get_index(), torque,
                             equilibrium_check_tolerance=np.inf)
    from_joint_state = Linearize(actuator, actuator_context,
                                 actuator.GetInputPort("joint_state").get_index(), torque,
                                 equilibrium_check_tolerance=np.inf)
    plant_linear = Linearize(leg, plant_context, leg.get_input_port(0).get_index(),
                             leg.get_output_port(0).get_index(),
                             equilibrium_check_tolerance=np.inf)
    if np.any(plant_linear.D() != 0):
        raise ModelError("the plant's state output depends directly on its actuation; the "
                         "loop cannot be closed without an algebraic loop")
    # x = [xa; xp]: xa+ = Aa xa + Bu u + Bj Cp xp, tau = Ca xa + Dj Cp xp + Du u,
    # xp+ = Ap xp + Bp tau.
    Aa, Bu, Ca, Du = (from_command.A(), from_command.B(), from_command.C(), from_command.D())
    Bj, Dj = from_joint_state.B(), from_joint_state.D()
    Ap, Bp, Cp = plant_linear.A(), plant_linear.B(), plant_linear.C()
    A = np.block([[Aa, Bj @ Cp], [Bp @ Ca, Ap + Bp @ Dj @ Cp]])
    B = np.vstack([Bu, Bp @ Du])
    C = np.hstack([Ca, Dj @ Cp])
    D = Du.copy()

    residual = 0.0
    for system, context in ((actuator, actuator_context), (leg, plant_context)):
        x = context.get_discrete_state_vector().CopyToVector()
        x_next = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector()
        residual = max(residual, float(np.max(np.abs(x_next - x) / np.maximum(np.abs(x), 1.0))))
    return TorqueLoopLinearization(
        A=A, B=B, C=C, D=D, period=from_command.time_period(),
        actuator_from_command=from_command, actuator_from_joint_state=from_joint_state,
        plant=plant_linear, actuator_context=actuator_context, plant_context=plant_context,
        command=command, equilibrium_residual=residual)


def _leg_diagram(config: TorqueBench, run: BenchRun):
    """The bench's plant and SceneGraph alone as a Diagram: input 0 the actuation, output 0
    the plant's state. Returns (diagram, plant)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=run.time_step,
                             use_sampled_output_ports=run.use_sampled_output_ports), builder)
    add_fixed_base_leg(plant, [config.joint])
    plant.Finalize()
    builder.ExportInput(plant.get_actuation_input_port(), "actuation")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    return builder.Build(), plant


def _check_operating_point(actuator, context) -> None:
    """Raises ModelError if one of the actuator's saturations is active at `context` (valve
    command, integral limit, pressure limits): the linear model would be the saturation's."""
    core = actuator.core
    n = core.num_joints
    state = context.get_discrete_state_vector().CopyToVector()
    spool, pa, pb = state[:n], state[2 * n:3 * n], state[3 * n:4 * n]
    integral, valve = state[7 * n:8 * n], state[8 * n:9 * n]
    limit = core._joint_table[_INTEGRAL_LIMIT_ROW]
    margin = 0.01 * (core.supply - core.tank)
    active = {
        "valve command at +-1": np.abs(valve) >= 1.0, "spool at its travel": np.abs(spool) >= 1.0,
        "integral at its limit": np.abs(integral) >= limit,
        "a chamber pressure within 1 % of tank or supply": (
            (np.minimum(pa, pb) <= core.tank + margin)
            | (np.maximum(pa, pb) >= core.supply - margin))}
    named = [name for name, flags in active.items() if np.any(flags)]
    if named:
        raise ModelError(f"the torque loop's operating point saturates ({', '.join(named)}): "
                         f"its linear model would be the saturation's")
