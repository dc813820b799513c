"""Simulating a scenario and summarising the run."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from drake_hid.actuators.torque_bench import (
    BenchRun, TorqueBench, build_torque_bench, run_torque_bench)
from drake_hid.control.faults import MonitorConfig
from drake_hid.errors import ModelError, ScenarioError, SimulationError
from drake_hid.sim.builder import BuiltDiagram, build_diagram
from drake_hid.sim.log_stream import LogStream
from drake_hid.sim.metrics import experiment_metrics
from drake_hid.sim.model_error import apply_model_error
from drake_hid.sim.scenario import Scenario, validate

FALL_CHECK_PERIOD_S = 0.01


@dataclass
class RunResult:
    """What a run produced: the summary and the logs behind it (and where they were streamed,
    if they were: `run_scenario`'s log_directory)."""

    summary: dict
    built: BuiltDiagram
    logs: dict = field(default_factory=dict)
    scenario: Scenario | None = None
    log_stream: LogStream | None = None


class FallMonitor:
    """Watches the run for a fall, every `FALL_CHECK_PERIOD_S` of simulated time and once more
    at its end (`check_final`), by the whole state (`MonitorConfig`): any robot body but the
    feet touching the ground; the pelvis below a fraction of its initial height, or risen
    above it (thrown); the pelvis tilted from its initial orientation; the CoM far from the
    initial support's centre; no foot on the ground for too long."""

    def __init__(self, built: BuiltDiagram, progress=None, config: MonitorConfig | None = None,
                 stream=None):
        self.built = built
        self.stream = stream
        self.config = config or MonitorConfig()
        plant = built.plant
        self.plant = plant
        self.inspector = built.scene_graph.model_inspector()
        self.foot_body_indices = {b.index() for b in built.foot_bodies}
        # int(body index) -> the robot's body's name, for the robot's bodies other than the
        # feet (a contact of one is a fall); the feet map to None. Other bodies are absent.
        instance = built.robot_instance
        self._robot_bodies = {
            int(index): (None if index in self.foot_body_indices
                         else plant.get_body(index).name())
            for index in plant.GetBodyIndices(instance)}
        self.pelvis = plant.GetBodyByName(built.description.base_link,
                                          built.robot_instance)
        self.initial_height = None
        self.initial_rotation = None
        self.support_center = None
        self.last_foot_contact = 0.0
        self.fell = False
        self.fall_time = None
        self.fall_reason = ""
        self.next_check = 0.0
        self.progress = progress

    def __call__(self, root_context):
        t = root_context.get_time()
        if t + 1e-9 < self.next_check:
            return EventStatus.DidNothing()
        self.next_check = t + FALL_CHECK_PERIOD_S
        if self.progress is not None:
            self.progress(t, root_context)
        if self.stream is not None and self.stream.due(root_context):
            if self.progress is not None:
                self.progress.rewind(root_context)
            self.stream.flush(root_context)
        reason = self._check(root_context)
        return self._fall(t, reason) if reason else EventStatus.DidNothing()

    def check_final(self, root_context) -> None:
        """The last check, on the state the run ended in (between two periodic checks)."""
        if not self.fell:
            reason = self._check(root_context)
            if reason:
                self._fall(root_context.get_time(), reason)

    def _check(self, root_context) -> str:
        """The reason the state is a fall, or ''."""
        t = root_context.get_time()
        config, plant = self.config, self.plant
        plant_context = plant.GetMyContextFromRoot(root_context)
        X_WP = self.pelvis.EvalPoseInWorld(plant_context)
        height = X_WP.translation()[2]
        com = plant.CalcCenterOfMassPositionInWorld(plant_context, [self.built.robot_instance])
        if self.initial_height is None:
            self.initial_height = height
            self.initial_rotation = X_WP.rotation()
            self.support_center = np.mean([body.EvalPoseInWorld(plant_context).translation()
                                           for body in self.built.foot_bodies], axis=0)
        if not np.all(np.isfinite(com)) or not np.isfinite(height):
            return "the state is not finite"
        if height < config.min_height_fraction * self.initial_height:
            return (f"pelvis height {height:.3f} m below {config.min_height_fraction:g} of its "
                    f"initial height")
        if height > self.initial_height + config.max_rise_m:
            return (f"pelvis height {height:.3f} m, {height - self.initial_height:.3f} m above "
                    f"its initial height (thrown)")
        # The angle between the pelvis's z axis now and at the start (a turn about the
        # vertical is no tilt).
        cosine = float(self.initial_rotation.matrix()[:, 2] @ X_WP.rotation().matrix()[:, 2])
        tilt = math.acos(min(1.0, max(-1.0, cosine)))
        if tilt > config.max_tilt_rad:
            return f"pelvis tilted {tilt:.2f} rad from its initial direction"
        distance = float(np.linalg.norm(com[:2] - self.support_center[:2]))
        if distance > config.max_com_distance_m:
            return f"CoM {distance:.3f} m (horizontally) from the initial support's centre"
        contacts = plant.get_contact_results_output_port().Eval(plant_context)
        foot_contact = False
        robot_bodies = self._robot_bodies
        for i in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(i)
            for body_index in (int(info.bodyA_index()), int(info.bodyB_index())):
                if body_index not in robot_bodies:
                    continue
                name = robot_bodies[body_index]
                if name is not None:
                    return f"body {name!r} touched the ground"
                foot_contact = True
        if foot_contact:
            self.last_foot_contact = t
        elif t - self.last_foot_contact > config.max_airborne_s:
            return f"no foot on the ground for {t - self.last_foot_contact:.3f} s (airborne)"
        return ""

    def _fall(self, t, reason):
        self.fell = True
        self.fall_time = t
        self.fall_reason = reason
        return EventStatus.ReachedTermination(None, reason)


class Progress:
    """One updating line: simulated time, real-time factor, worst controller tick so far."""

    def __init__(self, built, duration, enabled):
        self.built = built
        self.duration = duration
        self.enabled = enabled
        self.start = time.perf_counter()
        self.last_print = self.start
        self.worst_tick = 0.0
        # The diagnostics log's first sample not yet read (sample 0 is the initialisation
        # tick, left out as in the summary).
        self.next_sample = 1

    def __call__(self, t, root_context=None):
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last_print < 0.5 or now - self.start < 2.0:
            return
        self.last_print = now
        self.worst_tick = max(self.worst_tick, self._worst_logged_tick(root_context))
        sys.stderr.write(f"\r  t = {t:6.2f} / {self.duration:.2f} s   real-time factor "
                         f"{t / (now - self.start):5.2f}   worst tick {1e3 * self.worst_tick:6.3f} ms")
        sys.stderr.flush()

    def rewind(self, root_context) -> None:
        """Reads the ticks not yet read before a `LogStream` clears the log."""
        if self.enabled:
            self.worst_tick = max(self.worst_tick, self._worst_logged_tick(root_context))
        self.next_sample = 0

    def _worst_logged_tick(self, root_context) -> float:
        """Worst whole-tick time [s] among the ticks logged since the last print (every tick is
        logged)."""
        lay = getattr(self.built.controller, "diagnostics_layout", None)
        if lay is None or root_context is None:
            return 0.0
        data = self.built.diagnostics_logger.FindLog(root_context).data()
        row = lay.timing.start + 3
        first = self.next_sample
        self.next_sample = max(data.shape[1], first)
        return float(np.max(data[row, first:])) if data.shape[1] > first else 0.0

    def close(self):
        if self.enabled and time.perf_counter() - self.start >= 2.0:
            sys.stderr.write("\n")


def torque_bench_run(scenario: Scenario) -> BenchRun:
    """What a scenario's bench run takes besides its `run: !TorqueBench`: the scenario's
    duration, its plant's time step and sampled output ports, and its `actuator: !Hydraulic`
    settings (which `validate` requires of a bench run)."""
    return BenchRun(duration_s=scenario.duration_s, time_step=scenario.plant.time_step,
                    use_sampled_output_ports=scenario.plant.use_sampled_output_ports,
                    hydraulic=scenario.actuator)


@contextlib.contextmanager
def _bench_model_errors(scenario: Scenario):
    """Re-raises a ModelError of the bench (its joint or position does not fit the robot) as a
    ScenarioError naming the scenario's run: !TorqueBench entries."""
    try:
        yield
    except ModelError as error:
        bench = scenario.run
        raise ScenarioError(f"run: !TorqueBench (joint {bench.joint!r}, initial_position "
                            f"{bench.initial_position}): {error}") from None


def build_torque_bench_scenario(scenario: Scenario):
    """Builds a scenario's bench Diagram: (diagram, parts) as `build_torque_bench` returns.

    Raises:
        ScenarioError: the bench's joint or position does not fit the robot.
    """

    with _bench_model_errors(scenario):
        return build_torque_bench(scenario.run, torque_bench_run(scenario))


def run_torque_bench_scenario(scenario: Scenario) -> RunResult:
    """Runs a scenario's `run: !TorqueBench`; the summary carries the tracking figures."""

    bench = scenario.run
    duration = scenario.duration_s
    start = time.perf_counter()
    with _bench_model_errors(scenario):
        result = run_torque_bench(bench, torque_bench_run(scenario))
    wall = time.perf_counter() - start
    summary = {
        "scenario": scenario.description, "fell": False, "duration_s": float(duration),
        "torque_bench_joint": bench.joint,
        "velocity_compensation": scenario.actuator.velocity_compensation,
        "torque_amplitude_ratio": float(result.amplitude_ratio),
        "torque_phase_lag_deg": float(result.phase_lag_deg),
        "torque_rms_error_nm": float(result.rms_error_nm),
        "realtime_factor": float(duration / wall) if wall > 0 else None,
        "wall_time_s": float(wall),
    }
    logs = {"time": result.t, "command": result.command, "measured": result.measured,
            "position": result.position}
    return RunResult(summary=summary, built=None, logs=logs, scenario=scenario)


def run_scenario(scenario: Scenario, duration_s=None, meshcat=None, progress=False,
                 built: BuiltDiagram | None = None, realtime_rate: float | None = None,
                 live_view: bool = False, log_directory=None,
                 log_flush_period_s: float = 1.0) -> RunResult:
    """Builds (unless given) and simulates a scenario; returns the summary and logs.

    The logs are kept in memory, unless `log_directory` is given: then they are streamed there
    as .npy files every `log_flush_period_s` of simulated time (`log_stream.LogStream`), so
    that memory stays flat however long the run, and the run's logs are read-only memory maps
    of those files (the same values).

    The Simulator is configured by the scenario's `simulator` (`ApplySimulatorConfig`);
    `realtime_rate`, where given, replaces its target_realtime_rate: > 0 paces the simulation,
    e.g. 1 to watch it in Meshcat; 0 runs as fast as possible. A diagram built with `record`
    records the run into Meshcat; `live_view` also keeps drawing it while it records (slower)."""
    if duration_s is not None and duration_s != scenario.duration_s:
        # As if the scenario said so: its checks against the run's length apply.
        scenario = validate(dataclasses.replace(scenario, duration_s=float(duration_s)))
    if isinstance(scenario.run, TorqueBench):
        return run_torque_bench_scenario(scenario)
    built = built or build_diagram(scenario, meshcat=meshcat)
    duration = scenario.duration_s
    simulator = Simulator(built.diagram)
    simulator_config = copy.deepcopy(scenario.simulator)
    if realtime_rate is not None:
        simulator_config.target_realtime_rate = realtime_rate
    ApplySimulatorConfig(simulator_config, simulator)
    root_context = simulator.get_mutable_context()
    plant_context = built.plant.GetMyMutableContextFromRoot(root_context)
    built.plant.SetPositionsAndVelocities(plant_context, built.initial_state)
    apply_model_error(scenario.model_error, built.plant, plant_context, built.robot_instance)
    reporter = Progress(built, duration, progress)
    stream = (LogStream(log_directory, log_sinks(built), log_flush_period_s)
              if log_directory is not None else None)
    monitor = FallMonitor(built, reporter, scenario.monitor, stream)
    simulator.set_monitor(monitor)
    if built.meshcat_visualizer is not None and "record" in built.extras:
        built.meshcat_visualizer.StartRecording(set_transforms_while_recording=live_view)
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except RuntimeError as error:
        reporter.close()
        if stream is not None:
            stream.close(root_context)   # the files hold what was logged up to the stop
        raise SimulationError(
            f"the simulation stopped at t = {root_context.get_time():.4f} s: {error}") from error
    wall = time.perf_counter() - wall_start
    reporter.close()
    monitor.check_final(root_context)
    if built.meshcat_visualizer is not None and "record" in built.extras:
        built.meshcat_visualizer.StopRecording()
        built.meshcat_visualizer.PublishRecording()
    simulated = root_context.get_time()
    logs = (stream.close(root_context) if stream is not None
            else collect_logs(built, root_context))
    summary = summarize(scenario, built, logs, monitor, simulated, wall, root_context)
    summary["termination"] = (f"fell at {monitor.fall_time:.3f} s: {monitor.fall_reason}"
                              if monitor.fell else "reached end time")
    return RunResult(summary=summary, built=built, logs=logs, scenario=scenario,
                     log_stream=stream)


def log_sinks(built: BuiltDiagram) -> list:
    """The run's loggers as [(time key, data key, VectorLogSink)], by the keys of its logs."""
    sinks = [("state_time", "state", built.state_logger),
             ("diagnostics_time", "diagnostics", built.diagnostics_logger),
             ("actuation_time", "actuation", built.actuation_logger)]
    if built.contact_force_logger is not None:
        sinks.append(("foot_force_time", "foot_forces", built.contact_force_logger))
    if built.applied_torque_logger is not None:
        sinks.append(("applied_torque_time", "applied_torque", built.applied_torque_logger))
    # The sensors' readings (joint state, load cells, foot F/T wrenches, IMU), when enabled.
    for name, logger in built.extras.get("sensor_loggers", {}).items():
        sinks.append((f"sensor_{name}_time", f"sensor_{name}", logger))
    if "capture_planner_logger" in built.extras:
        sinks.append(("capture_planner_time", "capture_planner",
                      built.extras["capture_planner_logger"]))
    return sinks


def collect_logs(built: BuiltDiagram, root_context) -> dict:
    """The logged signals as arrays (time along axis 0)."""
    logs = {}
    for time_key, data_key, logger in log_sinks(built):
        log = logger.FindLog(root_context)
        logs[time_key], logs[data_key] = log.sample_times().copy(), log.data().T.copy()
    return logs


def true_com(built: BuiltDiagram, states: np.ndarray) -> np.ndarray:
    """CoM of the simulated robot for each logged state, shape (N, 3)."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    out = np.zeros((len(states), 3))
    for k, x in enumerate(states):
        plant.SetPositionsAndVelocities(context, x)
        out[k] = plant.CalcCenterOfMassPositionInWorld(context, [built.robot_instance])
    return out


def summarize(scenario, built, logs, monitor, simulated, wall, root_context) -> dict:
    """The run's summary (the `drake-hid run --summary` JSON)."""
    controller = built.controller
    lay = controller.diagnostics_layout
    diagnostics = logs["diagnostics"]
    # The first sample is the initialisation tick; the ticks after it are the 1 kHz loop.
    ticks = diagnostics[1:] if len(diagnostics) > 1 else diagnostics
    tick_ms = 1e3 * ticks[:, lay.timing][:, 3]
    com = true_com(built, logs["state"])
    reference = np.array([built.references.evaluate(t)[0:3].copy()
                          for t in logs["state_time"]])
    com_error = np.linalg.norm(com - reference, axis=1)
    levels = []
    hierarchy = getattr(controller, "hierarchy", None)
    # Which of each level's tasks carry its slack and residual (largest over the run).
    level_tasks = [[] for _ in controller.level_row_counts()]
    for j, (task, k) in enumerate(zip(hierarchy.tasks, hierarchy.task_levels)
                                  if hierarchy is not None else []):
        level_tasks[k].append({
            "name": task.name, "kind": task.kind,
            "max_slack": float(np.max(ticks[:, lay.task(j, "max_slack")])),
            "max_eq_residual": float(np.max(ticks[:, lay.task(j, "max_residual")])),
        })
    for k, ((name, eq_rows, ineq_rows), tasks) in enumerate(
            zip(controller.level_row_counts(), level_tasks)):
        levels.append({
            "name": name, "eq_rows": eq_rows, "ineq_rows": ineq_rows,
            "max_slack": float(np.max(ticks[:, lay.level(k, "max_slack")])),
            "max_eq_residual": float(np.max(ticks[:, lay.level(k, "max_residual")])),
            "solve_ms_median": float(1e3 * np.median(ticks[:, lay.level(k, "solve_time")])),
            "solve_ms_max": float(1e3 * np.max(ticks[:, lay.level(k, "solve_time")])),
            "qp_fraction": float(np.mean(ticks[:, lay.level(k, "status")] == 1)),
            "tasks": tasks,
        })
    timing = 1e3 * ticks[:, lay.timing]
    failed_ticks = int(diagnostics[-1, lay.failures]) if len(diagnostics) else 0
    failed_fraction = failed_ticks / max(len(diagnostics), 1)
    summary = {
        "scenario": scenario.description,
        "fell": bool(monitor.fell),
        "fall_time_s": monitor.fall_time,
        "fall_reason": monitor.fall_reason,
        "duration_s": float(simulated),
        "com_error_final_m": float(com_error[-1]),
        "com_error_max_m": float(np.max(com_error)),
        "tick_ms_median": float(np.median(tick_ms)),
        "tick_ms_p99": float(np.percentile(tick_ms, 99)),
        "tick_ms_max": float(np.max(tick_ms)),
        "tick_split_ms_median": {
            "robot_quantities": float(np.median(timing[:, 0])),
            "task_assembly": float(np.median(timing[:, 1])),
            "cascade": float(np.median(timing[:, 2])),
        },
        "levels": levels,
        # Slacks and residuals up to this are the solver's tolerance, not a conflict.
        "slack_tolerance": float(controller.solver.options.violation_bound())
        if hierarchy is not None else None,
        "newton_euler_residual_max": float(np.max(ticks[:, lay.newton_euler_residual])),
        "friction_violation_max_n": float(np.max(ticks[:, lay.friction_violation])),
        "cop_violation_max_m": float(np.max(ticks[:, lay.cop_violation])),
        "failed_ticks": failed_ticks,
        # of those, solutions the cascade called a success that the solution check refused
        "rejected_solutions": (controller.RejectedSolutions(root_context)
                               if hasattr(controller, "RejectedSolutions") else 0),
        "failed_tick_fraction": failed_fraction,
        "max_failed_tick_fraction": scenario.monitor.max_failed_tick_fraction,
        # More failed ticks than the scenario allows: `drake-hid run` exits non-zero.
        "healthy": failed_fraction <= scenario.monitor.max_failed_tick_fraction,
        "realtime_factor": float(simulated / wall) if wall > 0 else None,
        "wall_time_s": float(wall),
    }
    if "capture_planner" in logs:
        # [solve time s, largest slack, failures so far, plans so far, of those made with
        # the position bounds widened to the URDF's] after each replan
        planner = logs["capture_planner"][1:]
        if len(planner):
            solve_ms = 1e3 * planner[:, 0]
            summary["capture_planner"] = {
                "replans": int(planner[-1, 3] + planner[-1, 2]),
                "failures": int(planner[-1, 2]),
                "relaxed": int(planner[-1, 4]),
                "solve_ms_median": float(np.median(solve_ms)),
                "solve_ms_p99": float(np.percentile(solve_ms, 99)),
                "solve_ms_max": float(np.max(solve_ms)),
                # over the replans that succeeded (a failed one logs nan)
                "max_slack": float(np.nanmax(planner[:, 1]))
                if np.any(np.isfinite(planner[:, 1])) else None,
            }
    summary.update(experiment_metrics(scenario, built, logs, com, reference))
    return summary
