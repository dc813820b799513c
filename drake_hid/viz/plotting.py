"""PNG plots of a saved run (`drake-hid run ... --log OUT.npz`, then `drake-hid plot OUT.npz`).

Each function takes the arrays and metadata of `drake_hid.viz.replay.load_run_log` and writes one
figure; `plot_run_log(path, out_dir)` writes them all and returns their paths:

- `com.png`: CoM desired (the controller's reference) vs actual, per axis, and the error; the
  CoM velocity against the reference velocity beside them;
- `momentum.png`: centroidal momentum (angular [N m s], linear [N s]);
- `cop.png`: top view of each foot's allowed CoP rectangle and the CoP traces, and each CoP in
  the frame the controller wrote its rows in (the sole's, or the ground's surface frame for
  `frame: ground`) against the rectangle's bounds over time;
- `contact_forces.png`: each foot's planned contact force (World x, y, z);
- `torques.png`: each joint's commanded torque, the torque the plant applied and, with the
  sensors on, the load cell's reading;
- `slacks.png`: per-level largest inequality slack and largest equality residual (log scale),
  and the slack of each task whose slack passed the solver's tolerance (which rows conflicted);
- `solve_time.png`: per-level histogram of solve time.

Also `render_diagram(diagram, out)`: the Diagram as Graphviz (SVG, PNG or PDF) with Debian's `dot`.
"""

from __future__ import annotations

import pathlib
import shutil
import subprocess

import numpy as np

from drake_hid.errors import DrakeHidError
from drake_hid.geometry.polygons import rectangle_corners
from drake_hid.robot.model import ARM_JOINTS
from drake_hid.viz.replay import load_run_log

PLOT_NAMES = ("com", "momentum", "cop", "contact_forces", "torques", "slacks", "solve_time")
DIAGRAM_FORMATS = ("svg", "png", "pdf", "dot")


class GraphvizMissingError(DrakeHidError):
    """Graphviz's `dot` is not installed, or failed to render."""


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _slice(meta, name):
    start, stop = meta["diagnostics_layout"][name]
    return slice(start, stop)


def _ticks(arrays):
    """Diagnostics samples after the initialisation tick (time, values)."""
    t, d = arrays["diagnostics_time"], arrays["diagnostics"]
    if len(t) > 1:
        t, d = t[1:], d[1:]
    return t, d


def _shade_pushes(axes, meta):
    for push in meta.get("pushes", []):
        for ax in np.atleast_1d(axes).ravel():
            ax.axvspan(push["start_s"], push["start_s"] + push["duration_s"], color="orange",
                       alpha=0.2, lw=0)


def _title(meta, what):
    description = meta.get("description") or "drake-hid run"
    return f"{what}\n{description}"


def plot_com(arrays, meta, out):
    """CoM desired vs actual per axis and the error; beside them the CoM velocity (the linear
    momentum over the mass) against the reference velocity, when the log has both (logs
    written before they were logged have the position column only)."""
    plt = pyplot()
    t, d = _ticks(arrays)
    com, ref = d[:, _slice(meta, "com")], d[:, _slice(meta, "com_reference")]
    with_velocity = "com_reference_velocity" in arrays and meta.get("mass_kg")
    columns = 2 if with_velocity else 1
    fig, axes = plt.subplots(4, columns, figsize=(8 * columns, 8), sharex=True, squeeze=False)
    for k, axis in enumerate("xyz"):
        axes[k, 0].plot(t, ref[:, k], "--", color="tab:green", label="desired")
        axes[k, 0].plot(t, com[:, k], color="tab:red", label="actual")
        axes[k, 0].set_ylabel(f"CoM {axis} [m]")
    axes[0, 0].legend(loc="best")
    axes[3, 0].plot(t, 1e3 * np.linalg.norm(com - ref, axis=1), color="k")
    axes[3, 0].set_ylabel("|error| [mm]")
    if with_velocity:
        velocity = d[:, _slice(meta, "momentum")][:, 3:] / meta["mass_kg"]
        # The samples `_ticks` kept: the last len(t).
        ref_velocity = arrays["com_reference_velocity"][-len(t):]
        for k, axis in enumerate("xyz"):
            axes[k, 1].plot(t, ref_velocity[:, k], "--", color="tab:green", label="desired")
            axes[k, 1].plot(t, velocity[:, k], color="tab:red", label="actual")
            axes[k, 1].set_ylabel(f"CoM velocity {axis} [m/s]")
        axes[3, 1].plot(t, 1e3 * np.linalg.norm(velocity - ref_velocity, axis=1), color="k")
        axes[3, 1].set_ylabel("|velocity error| [mm/s]")
    for ax in axes[3]:
        ax.set_xlabel("time [s]")
    _shade_pushes(axes, meta)
    fig.suptitle(_title(meta, "Centre of mass: desired vs actual"))
    return save_figure(fig, out)


def plot_momentum(arrays, meta, out):
    plt = pyplot()
    t, d = _ticks(arrays)
    h = d[:, _slice(meta, "momentum")]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, axis in enumerate("xyz"):
        axes[0].plot(t, h[:, k], label=f"k_{axis}")
        axes[1].plot(t, h[:, 3 + k], label=f"l_{axis}")
    axes[0].set_ylabel("angular [N m s]")
    axes[1].set_ylabel("linear [N s]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(loc="best", ncol=3)
    _shade_pushes(axes, meta)
    fig.suptitle(_title(meta, "Centroidal momentum about the CoM (World)"))
    return save_figure(fig, out)


def _nearest(sample_times, times):
    """Index of the sample nearest each time (the earlier one on a tie)."""
    if len(sample_times) == 1:
        return np.zeros(len(times), dtype=int)
    later = np.clip(np.searchsorted(sample_times, times), 1, len(sample_times) - 1)
    earlier = later - 1
    closer_earlier = times - sample_times[earlier] <= sample_times[later] - times
    return np.where(closer_earlier, earlier, later)


def _rectangle_loop(rectangle):
    corners = rectangle_corners(rectangle)
    return np.vstack([corners, corners[:1]])


def cops_in_row_frames(arrays, meta):
    """Each planned CoP in the frame the controller wrote its foot's CoP rows in, at the logged
    state nearest each tick: (tick times (N,), CoPs (N, F, 3) [m], loaded (N, F): f_z > 1 N).
    The frames are the log's `cop_rotations` (the soles' in logs written before them)."""
    t, d = _ticks(arrays)
    cops = d[:, _slice(meta, "cops")]
    wrenches = d[:, _slice(meta, "wrenches")]
    positions = arrays["sole_positions"]
    rotations = arrays.get("cop_rotations", arrays["sole_rotations"])
    nearest = _nearest(arrays["state_time"], t)
    num_feet = positions.shape[1]
    out = np.zeros((len(t), num_feet, 3))
    loaded = np.zeros((len(t), num_feet), dtype=bool)
    for i in range(num_feet):
        p, R = positions[nearest, i], rotations[nearest, i]
        out[:, i] = np.einsum("nji,nj->ni", R, cops[:, 3 * i:3 * i + 3] - p)
        loaded[:, i] = wrenches[:, 6 * i + 5] > 1.0
    return t, out, loaded


def plot_cop(arrays, meta, out):
    plt = pyplot()
    t, d = _ticks(arrays)
    cops = d[:, _slice(meta, "cops")]
    rectangles = arrays["cop_rectangles"]
    # The frames the controller wrote the CoP rows in (logs before cop_rotations: the soles').
    positions = arrays["sole_positions"]
    rotations = arrays.get("cop_rotations", arrays["sole_rotations"])
    _, cops_rows, loaded_feet = cops_in_row_frames(arrays, meta)
    names = meta.get("foot_names", [])
    num_feet = len(rectangles)
    colors = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    fig = plt.figure(figsize=(11, 6))
    top = fig.add_subplot(1, 2, 1)
    side = [fig.add_subplot(2 * num_feet, 2, 2 * (2 * i + j) + 2) for i in range(num_feet)
            for j in range(2)]
    for i in range(num_feet):
        name = names[i] if i < len(names) else f"foot {i}"
        loop = _rectangle_loop(rectangles[i])
        for k in sorted({0, len(positions) - 1}):
            loop_W = positions[k, i] + loop @ rotations[k, i].T
            top.plot(loop_W[:, 0], loop_W[:, 1], color=colors[i], alpha=1.0 if k == 0 else 0.4,
                     label=f"{name} CoP region" if k == 0 else None)
        loaded = loaded_feet[:, i]
        cop_W = cops[:, 3 * i:3 * i + 3]
        top.plot(cop_W[loaded, 0], cop_W[loaded, 1], ".", ms=2, color=colors[i],
                 label=f"{name} CoP")
        # The CoP in the frame of its rows, against the rectangle's bounds.
        for j, (axis, low, high) in enumerate((("x", *rectangles[i][:2]),
                                               ("y", *rectangles[i][2:]))):
            ax = side[2 * i + j]
            values = np.where(loaded, cops_rows[:, i, j], np.nan)
            ax.plot(t, 1e3 * values, color=colors[i])
            ax.axhline(1e3 * low, ls="--", color="k", lw=0.8)
            ax.axhline(1e3 * high, ls="--", color="k", lw=0.8)
            ax.set_ylabel(f"{name} CoP {axis} [mm]", fontsize=8)
            if 2 * i + j == 2 * num_feet - 1:
                ax.set_xlabel("time [s]")
            _shade_pushes(ax, meta)
    com = d[:, _slice(meta, "com")]
    top.plot(com[:, 0], com[:, 1], color="k", lw=1, label="CoM (ground projection)")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("World x [m]")
    top.set_ylabel("World y [m]")
    top.legend(loc="best", fontsize=7)
    top.set_title("top view")
    fig.suptitle(_title(meta, "Centres of pressure inside the allowed support rectangles"))
    return save_figure(fig, out)


def plot_contact_forces(arrays, meta, out):
    plt = pyplot()
    t, d = _ticks(arrays)
    wrenches = d[:, _slice(meta, "wrenches")]
    num_feet = wrenches.shape[1] // 6
    names = meta.get("foot_names", [])
    fig, axes = plt.subplots(num_feet, 1, figsize=(8, 3 * num_feet), sharex=True, squeeze=False)
    for i in range(num_feet):
        ax = axes[i, 0]
        for k, axis in enumerate("xyz"):
            ax.plot(t, wrenches[:, 6 * i + 3 + k], label=f"f_{axis}")
        ax.set_ylabel(f"{names[i] if i < len(names) else i} foot [N]")
        ax.legend(loc="best", ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    _shade_pushes(axes, meta)
    fig.suptitle(_title(meta, "Planned contact forces at the soles (World)"))
    return save_figure(fig, out)


def plot_torques(arrays, meta, out):
    """Each joint's commanded torque beside the torque the plant applied (the pistons' with
    hydraulic actuators) and, when the sensors ran, the load cells' reading."""
    plt = pyplot()
    t_cmd, command = arrays["actuation_time"], arrays["actuation"]
    t_app, applied = arrays["applied_torque_time"], arrays["applied_torque"]
    cells = arrays.get("sensor_load_cells")
    names = meta.get("actuator_names") or [f"joint {i}" for i in range(command.shape[1])]
    groups = _limb_columns(names)
    columns, rows = len(groups), max(len(g) for g in groups)
    fig, axes = plt.subplots(rows, columns, figsize=(5 * columns, 1.4 * rows + 1), sharex=True,
                             squeeze=False)
    for column, group in enumerate(groups):
        for row in range(len(group), rows):
            axes[row, column].set_visible(False)
        for row, i in enumerate(group):
            ax = axes[row, column]
            if cells is not None:
                ax.plot(arrays["sensor_load_cells_time"], cells[:, i], color="0.75", lw=0.6,
                        label="load cell")
            ax.plot(t_app, applied[:, i], lw=0.9, label="applied")
            ax.plot(t_cmd, command[:, i], "--", lw=0.9, label="commanded")
            ax.set_ylabel(f"{names[i]} [N m]", fontsize=7)
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(loc="best", fontsize=6, ncol=3)
    for column, group in enumerate(groups):
        bottom = axes[len(group) - 1, column]
        bottom.set_xlabel("time [s]")
        bottom.tick_params(labelbottom=True)
    _shade_pushes(axes, meta)
    fig.suptitle(_title(meta, "Joint torques: commanded and applied"))
    return save_figure(fig, out)


def _limb_columns(names):
    """Actuator indices grouped one limb per column, in the names' order: "R_HFE" ... on a
    leg, "L_SFE" ... on an arm, "B_TR" ... on the torso. Names without a side prefix fall
    back to seven per column."""
    groups = {}
    for i, name in enumerate(names):
        side, _, kind = name.upper().rpartition("_")
        if not side:
            groups.setdefault(f"column {i // 7}", []).append(i)
            continue
        limb = "arm" if kind in ARM_JOINTS else ("torso" if side == "B" else "leg")
        groups.setdefault((side, limb), []).append(i)
    return list(groups.values())


def _level_column(meta, k, field):
    lay = meta["diagnostics_layout"]
    return lay["per_level"] * k + lay["level_fields"][field]


def _level_names(meta):
    names = meta.get("level_names") or []
    count = meta["diagnostics_layout"]["num_levels"]
    return [names[k] if k < len(names) else f"level {k + 1}" for k in range(count)]


def tasks_with_slack(arrays, meta):
    """The tasks whose inequality slack passed the solver's tolerance at some tick (which rows
    conflicted): (tolerance, [("<level>. <task>", slack per tick after the first)])."""
    _, d = _ticks(arrays)
    tolerance = (meta.get("summary") or {}).get("slack_tolerance") or 0.0
    lay = meta["diagnostics_layout"]
    start = lay.get("task_slacks", [lay["size"], lay["size"]])[0]
    out = []
    for j, (task, k) in enumerate(zip(meta.get("task_names", []), meta.get("task_levels", []))):
        slack = d[:, start + 2 * j]
        if slack.size and np.max(slack) > tolerance:
            out.append((f"{k + 1}. {task}", slack))
    return tolerance, out


def plot_slacks(arrays, meta, out):
    plt = pyplot()
    t, d = _ticks(arrays)
    names = _level_names(meta)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    floor = 1e-12
    for k, name in enumerate(names):
        axes[0].semilogy(t, np.maximum(d[:, _level_column(meta, k, "max_slack")], floor),
                         label=f"{k + 1}. {name}")
        axes[1].semilogy(t, np.maximum(d[:, _level_column(meta, k, "max_residual")], floor),
                         label=f"{k + 1}. {name}")
    tolerance, conflicting = tasks_with_slack(arrays, meta)
    for label, slack in conflicting:
        axes[2].semilogy(t, np.maximum(slack, floor), label=label)
    shown = len(conflicting)
    if not shown:
        note = (f"no task's slack passed the solver's tolerance ({tolerance:g})"
                if meta.get("task_names") else "no per-task slacks in this log")
        axes[2].text(0.5, 0.5, note, ha="center", va="center", transform=axes[2].transAxes)
    axes[0].set_ylabel("max inequality slack")
    axes[1].set_ylabel("max |equality residual|")
    axes[2].set_ylabel("slack per task")
    axes[2].set_xlabel("time [s]")
    for ax in axes[:3 if shown else 2]:
        ax.legend(loc="best")
    _shade_pushes(axes, meta)
    fig.suptitle(_title(meta, f"Per-level and per-task slacks (floor {floor:g} on the log scale)"))
    return save_figure(fig, out)


def plot_solve_time(arrays, meta, out):
    plt = pyplot()
    _, d = _ticks(arrays)
    names = _level_names(meta)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    times = [1e3 * d[:, _level_column(meta, k, "solve_time")] for k in range(len(names))]
    top = max((float(np.max(x)) for x in times if x.size), default=1.0) or 1.0
    bins = np.linspace(0.0, top, 60)
    for k, (name, x) in enumerate(zip(names, times)):
        ax.hist(x, bins=bins, alpha=0.6, label=f"{k + 1}. {name}: median {np.median(x):.3f} ms, "
                f"max {np.max(x):.3f} ms")
    ax.set_yscale("log")
    ax.set_xlabel("solve time per tick [ms]")
    ax.set_ylabel("ticks")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title(meta, "Per-level solve time"))
    return save_figure(fig, out)


def save_figure(fig, out):
    out = pathlib.Path(out)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return out


PLOTTERS = {"com": plot_com, "momentum": plot_momentum, "cop": plot_cop,
            "contact_forces": plot_contact_forces, "torques": plot_torques, "slacks": plot_slacks,
            "solve_time": plot_solve_time}


def plot_log_arrays(arrays, meta, out_dir, prefix: str = "") -> list:
    """Writes every plot of a run's arrays and metadata (`load_run_log`, or
    `replay.run_log_arrays` in memory) into `out_dir` (created) as `<prefix><name>.png`;
    returns the PNG paths in PLOT_NAMES order."""
    out_dir = pathlib.Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise DrakeHidError(f"--out {str(out_dir)!r} is a file; the plots need a directory")
    out_dir.mkdir(parents=True, exist_ok=True)
    # Logs written before the applied torques were logged have no torque plot.
    names = [name for name in PLOT_NAMES if name != "torques" or "applied_torque" in arrays]
    return [PLOTTERS[name](arrays, meta, out_dir / f"{prefix}{name}.png") for name in names]


def plot_run_log(path, out_dir) -> list:
    """Writes every plot of a run log into `out_dir` (created); returns the PNG paths."""
    arrays, meta = load_run_log(path)
    return plot_log_arrays(arrays, meta, out_dir)


def render_diagram(diagram, out, max_depth: int = 1) -> pathlib.Path:
    """Renders `diagram.GetGraphvizString(max_depth)` with Graphviz's `dot` into `out`.

    The format follows the extension: .svg, .png, .pdf, or .dot (the DOT text, no Graphviz
    needed).

    Raises:
        GraphvizMissingError: `dot` is not on PATH, or it failed.
        DrakeHidError: unknown extension, or max_depth < 1.
    """
    out = pathlib.Path(out)
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in DIAGRAM_FORMATS:
        raise DrakeHidError(f"--out {str(out)!r}: the extension must be one of "
                            f"{['.' + f for f in DIAGRAM_FORMATS]}, got {out.suffix!r}")
    if not isinstance(max_depth, int) or max_depth < 1:
        raise DrakeHidError(f"--max_depth must be an integer >= 1, got {max_depth!r}")
    dot_text = diagram.GetGraphvizString(max_depth=max_depth)
    if fmt == "dot":
        out.write_text(dot_text)
        return out
    dot = shutil.which("dot")
    if dot is None:
        raise GraphvizMissingError(
            "Graphviz's `dot` is not installed (needed to render the diagram as "
            f"{fmt}); install it with `apt-get install graphviz`, or write DOT text with "
            "--out diagram.dot")
    completed = subprocess.run([dot, f"-T{fmt}", "-o", str(out)], input=dot_text.encode(),
                               capture_output=True, check=False)
    if completed.returncode != 0:
        raise GraphvizMissingError(
            f"`dot -T{fmt}` failed with exit code {completed.returncode}: "
            f"{completed.stderr.decode(errors='replace').strip()}")
    return out
