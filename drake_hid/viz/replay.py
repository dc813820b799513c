"""Saving what a run showed: a self-contained Meshcat replay (HTML) and the logged signals (.npz).

`write_replay_html(meshcat, path)` writes `meshcat.StaticHtml()`: one file with the scene and the
recorded animation inlined, that plays from `file://` with no server and no network.

`save_run_log(result, path)` writes `RunResult.logs` plus what `drake_hid.viz.plotting` needs to read
them without building the Diagram again: the diagnostics layout's indices, the level names, each
foot's allowed CoP rectangle, the soles' poses at the logged states, the CoM reference velocity,
the mass and the pushes. `run_log_arrays(result)` builds the same arrays in memory;
`save_run_log_directory(result, directory)` adds them to the .npy files a run streamed its logs
into.
"""

from __future__ import annotations

import json
import pathlib
import zipfile

import numpy as np

from drake_hid.errors import DrakeHidError
from drake_hid.geometry.surface import surface_rotation_of

LOG_FORMAT_VERSION = 1

# Where the camera looks from in replays and screenshots: from the robot's right, a little ahead,
# so pushes from behind or ahead, both feet and the overlays between them are in view.
CAMERA_IN_WORLD = np.array([0.6, -1.7, 0.8])
CAMERA_TARGET_IN_WORLD = np.array([0.0, 0.0, 0.45])


class LogFileError(DrakeHidError):
    """A run log (.npz) is missing, unreadable, or lacks a field the reader needs."""


def set_default_camera(meshcat) -> None:
    """Points Meshcat's camera at the robot (see CAMERA_IN_WORLD)."""
    meshcat.SetCameraPose(CAMERA_IN_WORLD, CAMERA_TARGET_IN_WORLD)


def keep_meshcat_open(meshcat) -> None:
    """The Meshcat server lives as long as this process: says where the recording is and, on an
    interactive terminal, waits for Enter before returning, so that it can be replayed."""
    import sys

    print(f"Meshcat: the run is recorded at {meshcat.web_url()} (replay it from the controls' "
          f"Animation folder)", flush=True)
    if sys.stdin is not None and sys.stdin.isatty():
        try:
            input("press Enter to exit ")
        except (EOFError, KeyboardInterrupt):
            pass


def write_replay_html(meshcat, path) -> pathlib.Path:
    """Writes Meshcat's static export (scene and recording, one file) to `path`."""
    path = pathlib.Path(path)
    if path.parent and not path.parent.exists():
        raise DrakeHidError(f"--html {str(path)!r}: directory {str(path.parent)!r} does not exist")
    path.write_text(meshcat.StaticHtml(), encoding="utf-8")
    return path


def _layout_indices(layout) -> dict:
    out = {"num_levels": layout.num_levels, "num_feet": layout.num_feet,
           "per_level": layout.PER_LEVEL, "size": layout.size}
    for name, value in vars(layout).items():
        if isinstance(value, slice):
            out[name] = [value.start, value.stop]
        elif isinstance(value, int) and name not in out:
            out[name] = value
    out["level_fields"] = {name: layout.level(0, name) for name in (
        "max_slack", "max_residual", "solve_time", "status", "iterations")}
    return out


def sole_poses(built, states: np.ndarray):
    """Positions (N, F, 3) and rotations (N, F, 3, 3) of the soles at the logged states."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(name, built.robot_instance)
              for name in built.description.sole_frames]
    positions = np.zeros((len(states), len(frames), 3))
    rotations = np.zeros((len(states), len(frames), 3, 3))
    for k, x in enumerate(states):
        plant.SetPositionsAndVelocities(context, x)
        for i, frame in enumerate(frames):
            X_WS = frame.CalcPoseInWorld(context)
            positions[k, i] = X_WS.translation()
            rotations[k, i] = X_WS.rotation().matrix()
    return positions, rotations


def cop_frame_rotations(controller, sole_rotations: np.ndarray) -> np.ndarray:
    """Orientations (N, F, 3, 3) of the frames the controller wrote each foot's CoP rows in, at
    the logged soles' orientations: the ground's surface frame (the surface normal as z, the
    sole's x projected onto the surface as x) when its CoP task has `frame: ground`, else the
    sole's own."""
    ground = getattr(controller, "check_ground_frame", (False, False))
    nominal = getattr(getattr(controller, "inputs", None), "nominal_sole_rotations", None)
    if not ground[0] or nominal is None:
        return sole_rotations.copy()
    out = np.empty_like(sole_rotations)
    for i, R_nominal in enumerate(nominal):
        z = R_nominal[:, 2]
        for k in range(len(sole_rotations)):
            out[k, i] = surface_rotation_of(sole_rotations[k, i], z)
    return out


def run_log_arrays(result, scenario=None):
    """The arrays and metadata a run log holds (what `save_run_log` writes and
    `load_run_log` returns), built in memory: `RunResult.logs`, the soles' poses at the logged
    states and the orientations of the frames the CoP rows are written in, each foot's CoP
    rectangle, the CoM reference velocity at the diagnostics samples, and the layout, level
    names, joint names, mass and pushes. `scenario` defaults to the one the result was run
    from."""
    scenario = scenario if scenario is not None else getattr(result, "scenario", None)
    built = result.built
    controller = built.controller
    arrays = {key: np.asarray(value) for key, value in result.logs.items()
              if isinstance(value, np.ndarray)}
    positions, rotations = sole_poses(built, result.logs["state"])
    arrays["sole_positions"] = positions
    arrays["sole_rotations"] = rotations
    arrays["cop_rotations"] = cop_frame_rotations(controller, rotations)
    arrays["cop_rectangles"] = np.array(getattr(controller, "rectangles", []), dtype=float)
    reference_layout = getattr(controller, "reference_layout", None)
    if reference_layout is not None and "diagnostics_time" in arrays:
        # The diagnostics are the controller's held discrete state, logged at its period: the
        # sample logged at t_k holds the tick of t_(k-1) (the first two, the initialisation's
        # and the first periodic update's, both read the references at t_0).
        times = arrays["diagnostics_time"]
        ticks = np.concatenate([times[:1], times[:-1]])
        arrays["com_reference_velocity"] = np.array(
            [built.references.evaluate(t)[reference_layout.com_velocity].copy()
             for t in ticks]).reshape(-1, 3)
    pushes = []
    if scenario is not None:
        pushes = [{"body": p.body, "start_s": p.start_s, "duration_s": p.duration_s,
                   "force_W": list(map(float, p.force_W))} for p in scenario.pushes]
    robot = getattr(controller, "robot", None)
    hierarchy = getattr(controller, "hierarchy", None)
    meta = {
        "format_version": LOG_FORMAT_VERSION,
        "description": scenario.description if scenario is not None else "",
        "level_names": [name for name, _, _ in controller.level_row_counts()]
        if hasattr(controller, "level_row_counts") else [],
        # Each task's name and level, in the order of the diagnostics' task_slacks.
        "task_names": [task.name for task in getattr(hierarchy, "tasks", [])],
        "task_levels": list(getattr(hierarchy, "task_levels", [])),
        "diagnostics_layout": _layout_indices(controller.diagnostics_layout),
        "foot_names": ["left", "right"],
        "actuator_names": list(getattr(robot, "actuator_names", [])),
        "mass_kg": float(robot.mass) if robot is not None else None,
        "pushes": pushes,
        "summary": {k: v for k, v in result.summary.items()
                    if isinstance(v, (int, float, str, bool, type(None)))},
    }
    return arrays, meta


def save_run_log(result, path, scenario=None) -> pathlib.Path:
    """Writes a run's logs and the metadata the plots need (`run_log_arrays`) to `path`
    (.npz, compressed)."""
    path = pathlib.Path(path)
    if path.parent and not path.parent.exists():
        raise DrakeHidError(f"--log {str(path)!r}: directory {str(path.parent)!r} does not exist")
    arrays, meta = run_log_arrays(result, scenario)
    arrays["meta_json"] = np.array(json.dumps(meta))
    np.savez_compressed(path, **arrays)
    return path


def save_run_log_directory(result, directory, scenario=None) -> pathlib.Path:
    """Completes the directory a run streamed its logs into (`run_scenario(log_directory=...)`)
    as a run log `load_run_log` reads: beside the logs' .npy files, the arrays
    `run_log_arrays` derives from them (the soles' poses, the CoP rectangles, ...) as .npy
    files and the metadata as meta.json."""
    directory = pathlib.Path(directory)
    arrays, meta = run_log_arrays(result, scenario)
    for key, value in arrays.items():
        if key not in result.logs:
            np.save(directory / f"{key}.npy", value, allow_pickle=False)
    (directory / "meta.json").write_text(json.dumps(meta))
    return directory


def _load_run_log_directory(path: pathlib.Path):
    """(arrays as read-only memory maps, meta) of a directory `save_run_log_directory` wrote."""
    meta_path = path / "meta.json"
    if not meta_path.is_file():
        raise LogFileError(f"log directory {str(path)!r} has no meta.json: not written by "
                           f"`drake-hid run --log_dir`; files found: "
                           f"{sorted(p.name for p in path.iterdir())[:20]}")
    try:
        meta = json.loads(meta_path.read_text())
        arrays = {}
        for file in sorted(path.glob("*.npy")):
            arrays[file.stem] = np.load(file, mmap_mode="r" if file.stat().st_size > 128
                                        else None, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise LogFileError(f"log directory {str(path)!r} cannot be read as a run log: "
                           f"{error}") from None
    if not isinstance(meta, dict):
        raise LogFileError(f"log directory {str(path)!r}: meta.json is not a mapping")
    return arrays, meta


def load_run_log(path):
    """Reads a log written by `save_run_log` (an .npz) or `save_run_log_directory` (a
    directory); returns (arrays dict, meta dict).

    Raises:
        LogFileError: the file is missing, not an .npz or such a directory, or not a drake-hid
            run log.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        arrays, meta = _load_run_log_directory(path)
        return _checked(path, arrays, meta)
    if not path.is_file():
        raise LogFileError(f"log file {str(path)!r} does not exist (write one with "
                           f"`drake-hid run ... --log {path.name}`, or a directory with "
                           f"`--log_dir`)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except PermissionError as error:
        raise LogFileError(f"log file {str(path)!r} cannot be read: {error}") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        # numpy reads a non-.npz file as a pickle and suggests allow_pickle: no advice to give
        # for a file that is not a run log.
        detail = "" if "pickle" in str(error) else f": {error}"
        raise LogFileError(f"log file {str(path)!r} is not an .npz run log (write one with "
                           f"`drake-hid run ... --log run.npz`){detail}") from None
    if "meta_json" not in arrays:
        raise LogFileError(f"log file {str(path)!r} has no meta_json: not written by "
                           f"`drake-hid run --log`; keys found: {sorted(arrays)}")
    meta = json.loads(str(arrays.pop("meta_json")))
    return _checked(path, arrays, meta)


def _checked(path, arrays, meta):
    """(arrays, meta) of a run log, or LogFileError naming what it lacks."""
    version = meta.get("format_version")
    if version != LOG_FORMAT_VERSION:
        raise LogFileError(f"log file {str(path)!r} has format_version {version!r}; "
                           f"this drake-hid reads version {LOG_FORMAT_VERSION}")
    required = ("diagnostics_time", "diagnostics", "state_time", "sole_positions",
                "sole_rotations", "cop_rectangles")
    missing = [key for key in required if key not in arrays]
    if missing:
        raise LogFileError(f"log file {str(path)!r} lacks {missing}; valid logs hold {required}")
    return arrays, meta
