"""Numerical linearisation of a Diagram's discrete update, for loops Drake cannot autodiff.

Drake's `Linearize` needs every system of the loop converted to AutoDiffXd and one discrete
state group; the balance controller solves QPs with OSQP (no AutoDiffXd) and a whole Diagram has
a group per discrete system. `linearize_discrete_update` instead differentiates the Diagram's
periodic update x[n+1] = f(x[n]) by central differences on the float Diagram, every discrete
group at once, and reports the Jacobian's eigenvalues: a spectral radius above 1 is a growing
mode of the closed loop.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram

from drake_hid.errors import DrakeHidError
from drake_hid.sim.builder import BuiltDiagram


@dataclass
class DiscreteLinearization:
    """x[n+1] - x* ~ J (x[n] - x*) around the state x* of a Context, every discrete group."""

    # dx[n+1]/dx[n] of the kept states, shape (len(kept), len(kept)); x is the groups'
    # vectors concatenated in group order.
    jacobian: np.ndarray
    # J's eigenvalues, by decreasing modulus, and the largest modulus.
    eigenvalues: np.ndarray
    spectral_radius: float
    # x* and f(x*), shape (nx,).
    state: np.ndarray
    next_state: np.ndarray
    # Each group's slice of x: {group index: slice}.
    group_slices: dict = field(default_factory=dict)
    # The update's period [s].
    period: float = 0.0
    # Indices of the states the Jacobian covers, into `state`.
    kept: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


def _discrete_vector(discrete_values) -> np.ndarray:
    return np.concatenate([discrete_values.get_vector(i).CopyToVector()
                           for i in range(discrete_values.num_groups())])


def _systems(system):
    """`system` and, for a Diagram, every system inside it."""
    if isinstance(system, Diagram):
        return [s for child in system.GetSystems() for s in _systems(child)]
    return [system]


def linearize_discrete_update(system, context, relative_step: float = 1e-6,
                              absolute_step: float = 1e-7, steps: np.ndarray | None = None,
                              exclude=()) -> DiscreteLinearization:
    """Central-difference Jacobian of `system`'s unique periodic discrete update at `context`.

    Each state x_i is perturbed by +-h_i, h_i = steps[i] if given, else
    max(relative_step |x_i|, absolute_step), and the update `EvalUniquePeriodicDiscreteUpdate`
    evaluated; the Context is restored afterwards. States in `exclude` are neither perturbed
    nor kept: they must be outputs only (read by nothing the update computes, such as a
    controller's diagnostics, whose timings would put noise in the Jacobian).

    Args:
        system: a System (usually the root Diagram) whose discrete updates share one period.
        context: its Context at the operating point (modified during the call, restored).
        relative_step, absolute_step: the default perturbation sizes.
        steps: per-state perturbations, shape (nx,) of all states, overriding the defaults.
        exclude: indices into the concatenated discrete state to leave out.
    Returns:
        The Jacobian of the kept states (`kept` gives their indices).
    Raises:
        DrakeHidError: no discrete state, a MultibodyPlant with `use_sampled_output_ports`
            (its state is advanced by an unrestricted update, which this does not evaluate), no
            unique periodic discrete update, or a non-finite update. Other abstract state
            (the cascade's warm starts, the sensors' noise generators) is memory an update
            changes in place: it is not perturbed, and noise makes the differences noisy.
    """
    groups = context.num_discrete_state_groups()
    if groups == 0:
        raise DrakeHidError(f"{system.get_name()} has no discrete state to linearise")
    sampled = [s.get_name() for s in _systems(system)
               if isinstance(s, MultibodyPlant) and s.has_sampled_output_ports()]
    if sampled:
        raise DrakeHidError(
            f"{system.get_name()} has a MultibodyPlant with sampled output ports ({sampled}), "
            f"which steps its state in an unrestricted update that "
            f"EvalUniquePeriodicDiscreteUpdate does not run: build it with "
            f"use_sampled_output_ports false (scenario key plant.use_sampled_output_ports)")
    attribute = system.GetUniquePeriodicDiscreteUpdateAttribute()
    if attribute is None:
        raise DrakeHidError(
            f"{system.get_name()}'s discrete updates do not share one period (or it has none): "
            f"no single update x[n+1] = f(x[n]) to linearise")
    sizes = [context.get_discrete_state(i).size() for i in range(groups)]
    starts = np.concatenate([[0], np.cumsum(sizes)])
    slices = {i: slice(int(starts[i]), int(starts[i + 1])) for i in range(groups)}
    x0 = _discrete_vector(context.get_discrete_state())

    def set_state(x):
        for i, part in slices.items():
            context.SetDiscreteState(i, x[part])

    def update(x):
        set_state(x)
        value = _discrete_vector(system.EvalUniquePeriodicDiscreteUpdate(context))
        if not np.all(np.isfinite(value)):
            raise DrakeHidError(f"{system.get_name()}'s discrete update is not finite at a "
                                f"perturbed state")
        return value

    if steps is None:
        steps = np.maximum(relative_step * np.abs(x0), absolute_step)
    steps = np.asarray(steps, float)
    kept = np.setdiff1d(np.arange(x0.size), np.asarray(exclude, int))
    jacobian = np.zeros((kept.size, kept.size))
    try:
        next_state = update(x0)
        for column, j in enumerate(kept):
            x = x0.copy()
            x[j] = x0[j] + steps[j]
            plus = update(x)
            x[j] = x0[j] - steps[j]
            minus = update(x)
            jacobian[:, column] = (plus[kept] - minus[kept]) / (2.0 * steps[j])
    finally:
        set_state(x0)
    eigenvalues = np.linalg.eigvals(jacobian)
    eigenvalues = eigenvalues[np.argsort(-np.abs(eigenvalues))]
    return DiscreteLinearization(
        jacobian=jacobian, eigenvalues=eigenvalues,
        spectral_radius=float(np.abs(eigenvalues[0])), state=x0, next_state=next_state,
        group_slices=slices, period=float(attribute.period_sec()), kept=kept)


def group_offset(diagram, subsystem) -> int:
    """The index of `subsystem`'s first discrete state group among `diagram`'s (a Diagram's
    groups are its subsystems', in subsystem order)."""
    offset = 0
    for system in diagram.GetSystems():
        if system is subsystem or system.get_name() == subsystem.get_name():
            return offset
        offset += system.num_discrete_state_groups()
    raise DrakeHidError(f"{subsystem.get_name()} is not a subsystem of {diagram.get_name()}")


def linearize_balance_loop(built: BuiltDiagram, settle_s: float = 1.0,
                           **kwargs) -> DiscreteLinearization:
    """The closed balance loop of a built scenario, linearised around its stance.

    Simulates `built` from its initial stance for `settle_s` [s] (so the contacts, the
    controller's held torques and the actuators settle), then `linearize_discrete_update` on the
    whole Diagram at that state, the controller's diagnostics left out (outputs only). The
    controller's QPs are solved to OSQP's tolerance and warm-started from the last solve, so
    the differences carry that noise. Eigenvalues at 1 are directions the update leaves
    unchanged in one step: e.g. the controller's held torques, which the next tick overwrites,
    contribute 0; the CoM integral's, 1.

    Args:
        built: `build_diagram(scenario)`'s result, not yet simulated, its plant without sampled
            output ports (scenario key plant.use_sampled_output_ports: false).
        settle_s: simulated time before the linearisation [s].
        kwargs: `linearize_discrete_update`'s step options.
    """
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    plant_context = built.plant.GetMyMutableContextFromRoot(root)
    built.plant.SetPositionsAndVelocities(plant_context, built.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(settle_s)
    controller = built.controller
    exclude = kwargs.pop("exclude", None)
    if exclude is None:
        group = group_offset(built.diagram, controller)
        start = sum(root.get_discrete_state(i).size() for i in range(group))
        exclude = start + controller.report_state_entries()
    return linearize_discrete_update(built.diagram, root, exclude=exclude, **kwargs)
