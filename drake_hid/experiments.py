"""Helpers shared by the experiment examples (`examples/squat.py`, ...): running a named scenario
of `diagrams/experiments.yaml`, a compact text summary, and the plots a reader of the seed looks
for (CoM desired vs actual, momentum, CoPs in the support polygon, contact forces, per-level
slacks over time, solve-time histograms per level).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np

from drake_hid.errors import ScenarioError
from drake_hid.polygons import rectangle_corners

REPO = pathlib.Path(__file__).resolve().parent.parent
EXPERIMENTS_FILE = REPO / "diagrams" / "experiments.yaml"
SOLVE_TIME_MAXIMA_MS = {
    # The seed's maximum solve times per control tick (REFERENCE section 3), i7-2600, C++.
    "squat_high": 0.9, "squat_low": 0.9, "single_support": 1.05, "push_recovery": 0.4,
    "full_stack_25dof": 3.0, "full_stack_25dof_no_substitution": 5.0,
}


# The plant and loop an experiment runs with: the seed's experiments by default use ideal
# actuators on the true state; the others put in the hydraulic actuators (with their joint and
# foot sensors) and/or the state estimator, which reads the sensors.
VARIANTS = {
    "ideal": "",
    "hydraulic": "actuator: hydraulic, sensors: {enabled: true}",
    "estimator": "sensors: {enabled: true}, estimator: {enabled: true}",
    "hydraulic+estimator": ("actuator: hydraulic, sensors: {enabled: true}, "
                            "estimator: {enabled: true}"),
}


def with_variant(scenario_text: str, variant: str) -> str:
    """The scenario override text `scenario_text` (a YAML flow mapping) with `variant`'s keys
    (one of VARIANTS) put in front."""
    if variant not in VARIANTS:
        raise ScenarioError(f"variant must be one of {list(VARIANTS)}, got {variant!r}")
    text = scenario_text.strip()
    if not (text.startswith("{") and text.endswith("}")):
        raise ScenarioError(f"scenario text must be a YAML flow mapping {{...}}, got {text!r}")
    body = text[1:-1].strip()
    keys = ", ".join(k for k in (VARIANTS[variant], body) if k)
    return "{" + keys + "}"


def run(name: str, scenario_text: str = "{}", meshcat=None, filename=EXPERIMENTS_FILE,
        variant: str = "ideal", cop_shrink: float | None = None):
    """Loads scenario `name` (with overrides, in the given VARIANTS entry) and simulates it;
    returns the RunResult. `cop_shrink`, if given, replaces the `shrink` of every
    `!CenterOfPressure` task of the hierarchy (a sensitivity study of the CoP region)."""
    from drake_hid.scenario import load_scenario
    from drake_hid.simulation import run_scenario
    from drake_hid.tasks import CenterOfPressure

    scenario = load_scenario(filename, name, with_variant(scenario_text, variant))
    if cop_shrink is not None:
        if not 0.0 < cop_shrink <= 1.0:
            raise ScenarioError(f"cop_shrink must be in (0, 1], got {cop_shrink}")
        for level in scenario.hierarchical_controller.levels:
            for task in level.tasks:
                if isinstance(task, CenterOfPressure):
                    task.shrink = cop_shrink
    return run_scenario(scenario, meshcat=meshcat)


def add_variant_argument(parser) -> None:
    """Adds `--variant` (one of VARIANTS, default `ideal`) to an example's argument parser."""
    parser.add_argument("--variant", choices=list(VARIANTS), default="ideal",
                        help="ideal actuators on the true state (the seed's runs), or with the "
                             "hydraulic actuators and/or the state estimator")


def start_meshcat(no_meshcat: bool):
    """A Meshcat for an example to draw into, or None when it runs with --no-meshcat."""
    if no_meshcat:
        return None
    from pydrake.geometry import StartMeshcat

    return StartMeshcat()


def output_name(base: str, variant: str) -> str:
    """File-name stem of an example's results: `base` for the ideal variant, else
    `base_<variant>` (`+` spelled `_`)."""
    return base if variant == "ideal" else f"{base}_{variant.replace('+', '_')}"


def timing_row(name: str, summary: dict) -> dict:
    """Solve times of a run beside the seed's maximum for that hierarchy [ms]."""
    return {"scenario": name, "tick_ms_median": summary["tick_ms_median"],
            "tick_ms_p99": summary["tick_ms_p99"], "tick_ms_max": summary["tick_ms_max"],
            "cascade_ms_median": summary["tick_split_ms_median"]["cascade"],
            "seed_max_ms": SOLVE_TIME_MAXIMA_MS.get(name)}


def levels_text(levels: list) -> str:
    """One line per level: rows and solve times."""
    lines = []
    for k, level in enumerate(levels):
        lines.append(f"{k + 1}. {level['name']}: {level['eq_rows']} eq, {level['ineq_rows']} ineq"
                     + (f", solve median {level['solve_ms_median']:.3f} ms, max "
                        f"{level['solve_ms_max']:.3f} ms" if "solve_ms_median" in level else ""))
    return "\n".join(lines)


def write_json(path, data) -> None:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        json.dump(data, f, indent=2, default=float)


def _support_polygons(result):
    """Each foot's CoP rectangle corners in World at the start, (num_feet, 5, 3) closed loops."""
    controller = result.built.controller
    robot = controller.robot
    robot.update(result.built.initial_state)
    loops = []
    for i, foot in enumerate(robot.feet):
        corners = rectangle_corners(controller.rectangles[i])
        loops.append(foot.p_WS + np.vstack([corners, corners[:1]]) @ foot.R_WS.T)
    return np.array(loops)


def plot_run(result, out_dir, prefix: str) -> list:
    """Writes the run's PNG figures into out_dir; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    logs, built = result.logs, result.built
    lay = built.controller.diagnostics_layout
    d, t = logs["diagnostics"], logs["diagnostics_time"]
    paths = []

    def save(fig, name):
        path = out_dir / f"{prefix}_{name}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    # CoM desired vs actual, position and velocity.
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    com, ref = d[:, lay.com], d[:, lay.com_reference]
    com_v = d[:, lay.momentum][:, 3:] / built.controller.robot.mass
    ref_v = np.array([built.references.evaluate(s)[3:6].copy() for s in t])
    for j, axis in enumerate("xyz"):
        axes[j, 0].plot(t, ref[:, j], "k--", label="desired")
        axes[j, 0].plot(t, com[:, j], label="actual")
        axes[j, 0].set_ylabel(f"CoM {axis} [m]")
        axes[j, 1].plot(t, ref_v[:, j], "k--", label="desired")
        axes[j, 1].plot(t, com_v[:, j], label="actual")
        axes[j, 1].set_ylabel(f"CoM velocity {axis} [m/s]")
    axes[0, 0].legend()
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    save(fig, "com")

    # Centroidal momentum.
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    momentum = d[:, lay.momentum]
    for j, axis in enumerate("xyz"):
        axes[0].plot(t, momentum[:, j], label=f"k_{axis}")
        axes[1].plot(t, momentum[:, 3 + j], label=f"l_{axis}")
    axes[0].set_ylabel("angular [N m s]")
    axes[1].set_ylabel("linear [N s]")
    axes[0].legend(ncol=3)
    axes[1].legend(ncol=3)
    axes[1].set_xlabel("time [s]")
    save(fig, "momentum")

    # CoPs in the support polygons (top view) and over time.
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    cops = d[:, lay.cops].reshape(len(d), -1, 3)
    wrenches = d[:, lay.wrenches].reshape(len(d), -1, 6)
    for i, loop in enumerate(_support_polygons(result)):
        loaded = wrenches[:, i, 5] > 5.0
        axes[0].plot(loop[:, 0], loop[:, 1], "k-")
        axes[0].plot(cops[loaded, i, 0], cops[loaded, i, 1], ".", ms=2,
                     label=["left CoP", "right CoP"][i])
        axes[1].plot(t, np.where(loaded, cops[:, i, 0], np.nan), label=f"{'lr'[i]} x")
        axes[1].plot(t, np.where(loaded, cops[:, i, 1], np.nan), label=f"{'lr'[i]} y")
    axes[0].plot(com[:, 0], com[:, 1], "r-", lw=0.8, label="CoM")
    axes[0].set_aspect("equal")
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("CoP in World [m] (feet loaded > 5 N)")
    axes[1].legend(fontsize=8, ncol=2)
    save(fig, "cop")

    # Contact forces (controller's wrenches, World, at the sole).
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for i in range(wrenches.shape[1]):
        for j, axis in enumerate("xyz"):
            axes[i].plot(t, wrenches[:, i, 3 + j], label=f"f_{axis}")
        axes[i].set_ylabel(f"{['left', 'right'][i]} foot [N]")
        axes[i].legend(ncol=3)
    axes[-1].set_xlabel("time [s]")
    save(fig, "forces")

    # Per-level slacks over time and solve-time histograms.
    num_levels = lay.num_levels
    names = [level.name for level in built.controller.hierarchy.levels]
    names += [f"level {k + 1}" for k in range(len(names), num_levels)]
    fig, axis = plt.subplots(figsize=(9, 4))
    for k in range(num_levels):
        axis.semilogy(t, np.maximum(d[:, lay.level(k, "max_slack")], 1e-12), label=names[k])
    axis.set_xlabel("time [s]")
    axis.set_ylabel("max inequality slack")
    axis.legend(fontsize=8)
    save(fig, "slacks")
    fig, axes = plt.subplots(1, num_levels, figsize=(3 * num_levels, 3), squeeze=False)
    for k in range(num_levels):
        times_ms = 1e3 * d[1:, lay.level(k, "solve_time")]
        axes[0, k].hist(times_ms, bins=50, log=True)
        axes[0, k].set_title(names[k], fontsize=9)
        axes[0, k].set_xlabel("solve time [ms]")
    save(fig, "solve_times")

    # Hands desired vs actual, when a HandPosition task reaches (simulated plant's kinematics).
    if "hand_error_max_m" in result.summary:
        from drake_hid.metrics import hand_tracks

        times, positions, targets = hand_tracks(built, logs)
        fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
        for i, side in enumerate(("left", "right")):
            for j, axis in enumerate("xyz"):
                axes[j, i].plot(times, targets[:, i, j], "k--", label="desired")
                axes[j, i].plot(times, positions[:, i, j], label="actual")
                axes[j, i].set_ylabel(f"{side} hand {axis} [m]")
            axes[-1, i].set_xlabel("time [s]")
        axes[0, 0].legend()
        save(fig, "hands")
    return paths


def require_scenario(name: str, filename=EXPERIMENTS_FILE) -> None:
    from drake_hid.scenario import scenario_names

    names = scenario_names(filename)
    if name not in names:
        raise ScenarioError(f"scenario {name!r} is not in {filename}; valid names: {names}")
