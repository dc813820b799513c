"""The `drake-hid` command line: run a scenario and print or save its summary.

    drake-hid run FILE [--scenario_name NAME] [--scenario_text YAML] [--duration S]
                       [--meshcat] [--meshcat_host HOST] [--html OUT.html] [--log OUT.npz]
                       [--summary OUT.json] [--realtime_rate R] [--quiet]
    drake-hid list FILE
    drake-hid plot OUT.npz --out DIR
    drake-hid diagram FILE [--scenario_name NAME] [--scenario_text YAML] --out diagram.svg
    drake-hid sweep SWEEP.yaml --out DIR [--scheduler tcp://HOST:8786] [--workers N]
                    [--serial] [--retry-errors] [--quiet]
    drake-hid sweep-plot RESULTS.csv --x FIELD --y FIELD [--value fell] [--stat mean]
                    [--out map.png]
    drake-hid sweep-compare A.csv B.csv
"""

import argparse
import json
import math
import pathlib
import signal
import sys

from drake_hid.errors import DrakeHidError


def _add_scenario_arguments(parser):
    parser.add_argument("file", help="scenario YAML file (e.g. diagrams/scenarios.yaml)")
    parser.add_argument("--scenario_name", default=None,
                        help="which scenario of the file (required if it holds several)")
    parser.add_argument("--scenario_text", default="{}",
                        help="YAML overrides applied on top, e.g. \"{duration_s: 2}\"")


def _format_summary(summary) -> str:
    if "torque_amplitude_ratio" in summary:
        return "\n".join([
            f"scenario: {summary['scenario']}",
            f"  torque bench on {summary['torque_bench_joint']}, velocity compensation "
            f"{'on' if summary['velocity_compensation'] else 'off'}",
            f"  amplitude ratio {summary['torque_amplitude_ratio']:.3f}, phase lag "
            f"{summary['torque_phase_lag_deg']:.1f} deg, RMS error "
            f"{summary['torque_rms_error_nm']:.2f} N m"])
    lines = [f"scenario: {summary['scenario']}",
             f"  fell: {summary['fell']}" + (f" at {summary['fall_time_s']:.3f} s "
                                             f"({summary['fall_reason']})" if summary["fell"]
                                             else ""),
             f"  simulated {summary['duration_s']:.2f} s, real-time factor "
             f"{summary['realtime_factor']:.2f}",
             f"  CoM error: final {1e3 * summary['com_error_final_m']:.2f} mm, "
             f"max {1e3 * summary['com_error_max_m']:.2f} mm",
             f"  controller tick: median {summary['tick_ms_median']:.3f} ms, "
             f"p99 {summary['tick_ms_p99']:.3f} ms, max {summary['tick_ms_max']:.3f} ms",
             "  levels:"]
    tolerance = summary.get("slack_tolerance") or 0.0
    for k, level in enumerate(summary["levels"]):
        lines.append(f"    {k + 1}. {level['name']:<14} {level['eq_rows']:3d} eq "
                     f"{level['ineq_rows']:3d} ineq   max slack {level['max_slack']:.2e}   "
                     f"QP on {100 * level['qp_fraction']:.1f} % of ticks")
        # The tasks whose inequality rows took slack beyond the solver's tolerance: what the
        # level's conflict was between.
        slack = [t for t in level.get("tasks", []) if t["max_slack"] > tolerance]
        if slack:
            lines.append("         slack on: " + ", ".join(
                f"{t['name']} {t['max_slack']:.2e}" for t in slack))
        residual = [t for t in level.get("tasks", []) if t["max_eq_residual"] > tolerance]
        if residual:
            lines.append("         residual: " + ", ".join(
                f"{t['name']} {t['max_eq_residual']:.2e}" for t in residual))
    if summary.get("failed_ticks"):
        lines.append(f"  failed ticks: {summary['failed_ticks']} "
                     f"({100 * summary['failed_tick_fraction']:.2f} % of ticks; the scenario "
                     f"allows {100 * summary['max_failed_tick_fraction']:.2f} %, "
                     f"monitor.max_failed_tick_fraction)"
                     + ("" if summary["healthy"] else ": TOO MANY, the run is not healthy"))
    for push in summary.get("pushes", []):
        recovery = push["recovery_time_s"]
        status = push.get("recovery", "recovered" if recovery is not None else "not recovered")
        if status == "recovered":
            back = f"back within 1 cm after {recovery:.2f} s"
        elif status == "unknown":
            back = ("recovery unknown (the run ended before the CoM could be seen to stay "
                    "within 1 cm)")
        else:
            back = "back within 1 cm after never (not by the run's end)"
        lines.append(f"  push on {push['body']} at {push['start_s']:.2f} s "
                     f"({push['impulse_ns']:.1f} Ns): CoM excursion "
                     f"{1e3 * push['com_excursion_m']:.1f} mm, {back}")
    for push in summary.get("pushes_not_applied", []):
        lines.append(f"  push on {push['body']} at {push['start_s']:.2f} s: not applied, the run "
                     f"ends at {summary['duration_s']:.2f} s")
    return "\n".join(lines)


def _check_output_path(flag, path):
    """A file the run will write: its directory must exist and it must not be a directory."""
    if path is None:
        return
    path = pathlib.Path(path)
    if path.is_dir():
        raise DrakeHidError(f"{flag} {str(path)!r} is a directory; give a file name")
    if not path.parent.is_dir():
        raise DrakeHidError(f"{flag} {str(path)!r}: directory {str(path.parent)!r} does not exist")


def command_run(args) -> int:
    from drake_hid.actuators.torque_bench import TorqueBench
    from drake_hid.sim.scenario import load_scenario, validate
    from drake_hid.sim.simulation import run_scenario

    scenario = load_scenario(args.file, args.scenario_name, args.scenario_text)
    if args.realtime_rate is not None and not (math.isfinite(args.realtime_rate) and
                                               args.realtime_rate >= 0):
        raise DrakeHidError(f"--realtime_rate must be a finite number >= 0, got "
                            f"{args.realtime_rate}")
    if args.duration is not None:
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise DrakeHidError(f"--duration must be a finite time > 0 [s], got {args.duration}")
        # As if the scenario said so: its checks against the run's length apply.
        scenario.duration_s = args.duration
        validate(scenario)
    # Every output path is checked before the run, not after it.
    for flag, path in (("--summary", args.summary), ("--log", args.log), ("--html", args.html)):
        _check_output_path(flag, path)
    if args.log_dir is not None and pathlib.Path(args.log_dir).exists() and \
            not pathlib.Path(args.log_dir).is_dir():
        raise DrakeHidError(f"--log_dir {args.log_dir!r} is a file, not a directory")
    if isinstance(scenario.run, TorqueBench) and (args.log or args.log_dir or args.html
                                                   or args.meshcat):
        raise DrakeHidError("--log, --log_dir, --html and --meshcat show a balance run; the "
                            "torque bench (run: !TorqueBench) has no robot to show: use "
                            "--summary, or examples/torque_tracking.py for its plot")
    if args.meshcat_host is not None and not (args.meshcat or args.html):
        raise DrakeHidError("--meshcat_host is the interface of the Meshcat server that "
                            "--meshcat or --html starts; give one of them")
    meshcat = None
    if args.meshcat or args.html:
        from drake_hid.viz.meshcat_host import DEFAULT_HOST, check_host, start_meshcat
        from drake_hid.viz.replay import set_default_camera

        host = check_host(args.meshcat_host) if args.meshcat_host is not None else DEFAULT_HOST
        # Drake's Meshcat cannot record without a server. One that only feeds --html is not for
        # a browser: an ephemeral port, not one of the 7000s a --meshcat run would take.
        meshcat = start_meshcat(host, port=None if args.meshcat else 0)
        set_default_camera(meshcat)
        if args.meshcat:
            print(f"Meshcat: open {meshcat.web_url()} in a browser", flush=True)
    built = None
    if meshcat is not None:
        from drake_hid.sim.builder import build_diagram

        # Recorded either way: --html writes the recording, --meshcat leaves it to replay.
        built = build_diagram(scenario, meshcat=meshcat, record=True)
    realtime_rate = args.realtime_rate
    if realtime_rate is None and args.meshcat:
        realtime_rate = 1.0
    result = run_scenario(scenario, meshcat=meshcat, progress=not args.quiet, built=built,
                          realtime_rate=realtime_rate, live_view=args.meshcat,
                          log_directory=args.log_dir)
    print(_format_summary(result.summary))
    if args.html:
        from drake_hid.viz.replay import write_replay_html

        print(f"replay written to {write_replay_html(meshcat, args.html)}")
    if args.log_dir:
        from drake_hid.viz.replay import save_run_log_directory

        save_run_log_directory(result, args.log_dir, scenario)
        print(f"logs streamed to {args.log_dir} (`drake-hid plot {args.log_dir}` draws them)")
    if args.log:
        from drake_hid.viz.replay import save_run_log

        print(f"log written to {save_run_log(result, args.log, scenario)}")
    if args.summary:
        with open(args.summary, "w") as f:
            json.dump(result.summary, f, indent=2)
        print(f"summary written to {args.summary}")
    if args.meshcat:
        from drake_hid.viz.replay import keep_meshcat_open

        keep_meshcat_open(meshcat)
    if not result.summary.get("healthy", True):
        print(f"drake-hid: {result.summary['failed_ticks']} failed ticks, more than "
              f"monitor.max_failed_tick_fraction ({result.summary['max_failed_tick_fraction']}) "
              f"allows", file=sys.stderr)
        return 3
    return 0


def command_list(args) -> int:
    """A line per scenario of the file (name, duration, actuators and controller, the levels or
    the torque bench), then its description indented below it. Every scenario is loaded: one
    that does not load is listed on stderr with its error, and the command then exits 2. The
    file is parsed once, each scenario built from the parsed data."""
    from drake_hid.actuators.torque_bench import TorqueBench
    from drake_hid.control.controller import Hierarchical
    from drake_hid.sim.scenario import ScenarioFile

    scenarios = ScenarioFile(args.file)
    bad = 0
    for name in scenarios.names:
        try:
            scenario = scenarios.load(name)
        except DrakeHidError as error:
            print(f"{name}: does not load: {error}", file=sys.stderr)
            bad += 1
            continue
        if isinstance(scenario.run, TorqueBench):
            what = f"torque bench on {scenario.run.joint}"
        elif isinstance(scenario.controller, Hierarchical):
            # Unnamed levels as the hierarchy names them.
            levels = [level.name or f"level {k + 1}"
                      for k, level in enumerate(scenario.controller.levels)]
            what = f"hierarchical, levels {' | '.join(levels)}"
        else:
            what = type(scenario.controller).__name__.lower()
        actuator = type(scenario.actuator).__name__.lower()
        print(f"{name}: {scenario.duration_s:g} s, {actuator} actuators, {what}"
              + "".join(f"\n    {line}" for line in scenario.description.splitlines()))
    return 2 if bad else 0


def command_plot(args) -> int:
    from drake_hid.viz.plotting import plot_run_log

    for path in plot_run_log(args.log, args.out):
        print(f"plot written to {path}")
    return 0


def command_diagram(args) -> int:
    from drake_hid.actuators.torque_bench import TorqueBench
    from drake_hid.sim.builder import build_diagram
    from drake_hid.viz.plotting import render_diagram
    from drake_hid.sim.scenario import load_scenario

    scenario = load_scenario(args.file, args.scenario_name, args.scenario_text)
    _check_output_path("--out", args.out)
    if isinstance(scenario.run, TorqueBench):
        from drake_hid.sim.simulation import build_torque_bench_scenario

        diagram = build_torque_bench_scenario(scenario)[0]
    else:
        diagram = build_diagram(scenario).diagram
    print(f"diagram written to {render_diagram(diagram, args.out, args.max_depth)}")
    return 0


def command_sweep(args) -> int:
    from drake_hid.sweep import load_sweep, run_sweep

    if args.workers is not None and args.workers < 1:
        raise DrakeHidError(f"--workers must be >= 1, got {args.workers}")
    if args.serial and (args.scheduler or args.workers is not None):
        raise DrakeHidError("--serial runs in this process: it takes no --scheduler or "
                            "--workers")
    if args.scheduler and args.workers is not None:
        raise DrakeHidError("--workers sizes the embedded LocalCluster; a --scheduler's "
                            "cluster has the workers `dask worker` started")
    print(f"loading {args.sweep} (every run's scenario is checked)", flush=True)
    sweep = load_sweep(args.sweep)

    def stop(signum, frame):
        raise KeyboardInterrupt

    # `kill` stops the sweep as Ctrl-C does: finished runs written, the cluster shut down.
    # SIGINT too, explicitly: a process started in the background by a non-interactive shell
    # inherits SIGINT ignored, and Python then raises no KeyboardInterrupt for it.
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    try:
        outcome = run_sweep(sweep, args.out, scheduler=args.scheduler, workers=args.workers,
                            serial=args.serial, retry_errors=args.retry_errors,
                            progress=not args.quiet)
    except KeyboardInterrupt:
        return 130
    return 1 if outcome.errors else 0


def command_sweep_plot(args) -> int:
    from drake_hid.sweep.heatmap import write_heat_map

    heat, png, cells = write_heat_map(args.results, args.x, args.y, args.value, args.stat,
                                      args.out, args.title)
    print(heat.table())
    print(f"heat map written to {png} (cells: {cells})")
    return 0


def command_sweep_compare(args) -> int:
    from drake_hid.sweep.results import compare, read_csv

    a, b = read_csv(args.first), read_csv(args.second)
    problems = compare(a, b)
    for problem in problems[:50]:
        print(problem)
    if problems:
        print(f"{len(problems)} differences between {args.first} ({len(a)} rows) and "
              f"{args.second} ({len(b)} rows)")
        return 1
    print(f"{args.first} and {args.second}: the same {len(a)} rows, figure for figure (all "
          f"columns but wall_time_s, worker and timing.*)")
    return 0


def build_parser():
    parser = argparse.ArgumentParser(
        prog="drake-hid",
        description="Hierarchical inverse dynamics for a torque-controlled humanoid, in Drake.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="simulate a scenario and print its summary")
    _add_scenario_arguments(run)
    run.add_argument("--duration", type=float, default=None,
                     help="simulated time [s] (default: the scenario's duration_s)")
    run.add_argument("--meshcat", action="store_true",
                     help="show the run in Meshcat, in real time (see --realtime_rate), record "
                          "it for replay and wait for Enter before exiting")
    run.add_argument("--meshcat_host", default=None, metavar="HOST",
                     help="interface the Meshcat server of --meshcat (or --html) listens on "
                          "(default localhost: this machine only). Another, e.g. 0.0.0.0, "
                          "serves the run to other machines with no authentication: a warning "
                          "is printed")
    run.add_argument("--realtime_rate", type=float, default=None,
                     help="target real-time rate of the simulation (default 1 with --meshcat, "
                          "else the scenario's simulator.target_realtime_rate, 0: as fast as "
                          "possible)")
    run.add_argument("--summary", default=None, help="write the summary JSON here")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.add_argument("--html", default=None,
                     help="record the run and write a self-contained Meshcat replay here "
                          "(Drake records only into a Meshcat server: one listens, on localhost or "
                          "--meshcat_host and an ephemeral port, while the run lasts)")
    run.add_argument("--log", default=None,
                     help="save the logged signals here (.npz), for `drake-hid plot`")
    run.add_argument("--log_dir", default=None, metavar="DIR",
                     help="stream the logged signals to .npy files in DIR as the run goes "
                          "(one per log key, e.g. state.npy, state_time.npy), so that memory "
                          "stays flat however long the run")
    run.set_defaults(func=command_run)
    listing = commands.add_parser("list", help="list a scenario file's scenarios")
    listing.add_argument("file", help="scenario YAML file (e.g. diagrams/experiments.yaml)")
    listing.set_defaults(func=command_list)
    plot = commands.add_parser("plot", help="write PNG plots of a run saved with --log")
    plot.add_argument("log", help="a run log written by `drake-hid run ... --log OUT.npz`, or "
                                  "the directory of `--log_dir DIR`")
    plot.add_argument("--out", required=True, help="directory for the PNGs (created)")
    plot.set_defaults(func=command_plot)
    diagram = commands.add_parser("diagram", help="render a scenario's Diagram with Graphviz")
    _add_scenario_arguments(diagram)
    diagram.add_argument("--out", required=True,
                         help="output file: .svg, .png, .pdf (needs Graphviz) or .dot")
    diagram.add_argument("--max_depth", type=int, default=1,
                         help="how many levels of nested diagrams to expand (default 1)")
    diagram.set_defaults(func=command_diagram)
    sweep = commands.add_parser(
        "sweep", help="run a sweep file's runs on Dask (or --serial), results into --out",
        description="Runs every run of a sweep file (diagrams/sweeps/) on Dask: an embedded "
                    "LocalCluster (one single-threaded worker process per core, on 127.0.0.1) "
                    "or, with --scheduler, the workers of a cluster that `dask scheduler` and "
                    "`dask worker` started. Results go to OUT/results.csv and "
                    "OUT/results.json as runs finish; the same command again skips the runs "
                    "already there. Exits 1 if a run raised (its row has the error), 130 if "
                    "interrupted.")
    sweep.add_argument("sweep", help="sweep YAML file (e.g. diagrams/sweeps/push_table.yaml)")
    sweep.add_argument("--out", required=True, help="results directory (created)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="a Dask scheduler's address, e.g. tcp://127.0.0.1:8786 (default: "
                            "start a LocalCluster)")
    sweep.add_argument("--workers", type=int, default=None,
                       help="worker processes of the LocalCluster (default: one per core)")
    sweep.add_argument("--serial", action="store_true",
                       help="run in this process, one run after another (no Dask)")
    sweep.add_argument("--retry-errors", action="store_true",
                       help="run again the runs whose row in --out has an error")
    sweep.add_argument("--quiet", action="store_true", help="no progress line")
    sweep.set_defaults(func=command_sweep)
    sweep_plot = commands.add_parser(
        "sweep-plot", help="heat map of a sweep's results over two columns (PNG)")
    sweep_plot.add_argument("results", help="a sweep's results.csv")
    sweep_plot.add_argument("--x", required=True, help="column across, e.g. point")
    sweep_plot.add_argument("--y", required=True,
                            help="column down, e.g. ground.friction_coefficient")
    sweep_plot.add_argument("--value", default="fell",
                            help="fell (drawn as the survival fraction) or a numeric column, "
                                 "e.g. pushes.0.com_excursion_m")
    sweep_plot.add_argument("--stat", default="mean", choices=["mean", "median", "min", "max"],
                            help="over the runs of a cell (default mean)")
    sweep_plot.add_argument("--out", default=None,
                            help="PNG to write (default: beside the CSV, map_VALUE_X_Y.png); "
                                 "the cells go to the same name with .json")
    sweep_plot.add_argument("--title", default="", help="the plot's title")
    sweep_plot.set_defaults(func=command_sweep_plot)
    sweep_compare = commands.add_parser(
        "sweep-compare", help="compare two sweeps' results figure for figure")
    sweep_compare.add_argument("first", help="a results.csv")
    sweep_compare.add_argument("second", help="another results.csv")
    sweep_compare.set_defaults(func=command_sweep_compare)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except DrakeHidError as error:
        print(f"drake-hid: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
