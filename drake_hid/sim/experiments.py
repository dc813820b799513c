"""Helpers shared by the experiment examples (`examples/squat.py`, ...): running a named scenario
of `diagrams/experiments.yaml`, a compact text summary, and the plots a reader of the seed looks
for (CoM desired vs actual, momentum, CoPs in the support polygon, contact forces, per-level
slacks over time, solve-time histograms per level).
"""

from __future__ import annotations

import argparse
import json
import pathlib

from drake_hid.errors import ScenarioError
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.metrics import hand_tracks
from drake_hid.sim.scenario import load_scenario
from drake_hid.sim.simulation import run_scenario
from drake_hid.tasks import CenterOfPressure
from drake_hid.viz import meshcat_host
from drake_hid.viz.plotting import plot_log_arrays, pyplot, save_figure
from drake_hid.viz.replay import keep_meshcat_open, run_log_arrays, set_default_camera
from drake_hid.yaml_safety import read_yaml_file



def _diagrams_dir() -> pathlib.Path:
    """The repository's diagrams/ next to the package (a source checkout, an editable install);
    else the copy a wheel carries as drake_hid/diagrams."""
    package = pathlib.Path(__file__).resolve().parent.parent
    checkout = package.parent / "diagrams"
    if (checkout / "experiments.yaml").is_file():
        return checkout
    return package / "diagrams"


DIAGRAMS_DIR = _diagrams_dir()
EXPERIMENTS_FILE = DIAGRAMS_DIR / "experiments.yaml"
PAPER_TABLES_FILE = DIAGRAMS_DIR / "tables" / "paper.yaml"


def paper_tables(filename=PAPER_TABLES_FILE) -> dict:
    """The paper's tables (`diagrams/tables/paper.yaml`): `hierarchies` maps a hierarchy's name
    to its `solve_time_max_ms` and its rows per level (`double_support`, and `one_foot` where
    the paper's table has it: a list of [equality rows, inequality rows]); `scenarios` maps each
    scenario of `diagrams/experiments.yaml` with a table to its hierarchy's name.

    Raises:
        ScenarioError: a scenario names a hierarchy the file does not hold.
    """

    data = read_yaml_file(filename, max_bytes=1 << 20)
    for scenario, hierarchy in data["scenarios"].items():
        if hierarchy not in data["hierarchies"]:
            raise ScenarioError(f"{filename}: scenario {scenario!r} names hierarchy "
                                f"{hierarchy!r}; valid names: {list(data['hierarchies'])}")
    return data


def _solve_time_maxima_ms(tables: dict) -> dict:
    return {scenario: tables["hierarchies"][hierarchy]["solve_time_max_ms"]
            for scenario, hierarchy in tables["scenarios"].items()}


# The paper's maximum solve time per control tick [ms] for each scenario of
# diagrams/experiments.yaml with a table there (i7-2600, C++).
SOLVE_TIME_MAXIMA_MS = _solve_time_maxima_ms(paper_tables())


# The plant and loop an experiment runs with: the seed's experiments by default use ideal
# actuators on the true state; `seed` is the seed's robot loop (`loop: seed`: hydraulic
# actuators, sensors, the estimator and the one-tick delay); the others put in the hydraulic
# actuators (with their joint and foot sensors) and/or the state estimator, which reads the
# sensors, with the plant's sampled output ports (no delay).
VARIANTS = {
    "ideal": "",
    "seed": "loop: seed",
    "hydraulic": "actuator: !Hydraulic {}, sensors: {enabled: true}",
    "estimator": "sensors: {enabled: true}, estimator: {enabled: true}",
    "hydraulic+estimator": ("actuator: !Hydraulic {}, sensors: {enabled: true}, "
                            "estimator: {enabled: true}"),
}
# The Sarcos robot's two stances, by the examples' `--stance` name: leaning (the pelvis 0.24 rad
# back, the scenarios' own) and upright (the pelvis level, the hips flexed instead).
STANCES = {"leaning": "sarcos_pitch_search", "upright": "sarcos_upright"}


def with_variant(scenario_text: str, variant: str) -> str:
    """The scenario override text `scenario_text` (a YAML flow mapping) with `variant`'s keys
    (one of VARIANTS) put in front."""
    if variant not in VARIANTS:
        raise ScenarioError(f"variant must be one of {list(VARIANTS)}, got {variant!r}")
    return with_keys(scenario_text, VARIANTS[variant])


def variant_of(scenario_text: str) -> str:
    """The VARIANTS entry whose keys `scenario_text` (a run's override text, as `with_variant`
    wrote it) holds: the longest such, or `ideal` when it holds none."""
    for variant in sorted(VARIANTS, key=lambda name: -len(VARIANTS[name])):
        if VARIANTS[variant] and VARIANTS[variant] in scenario_text:
            return variant
    return "ideal"


def stance_of(scenario_text: str) -> str:
    """The STANCES entry `scenario_text` (as `with_stance` wrote it) names; `leaning`, the
    scenarios' own, when it names none."""
    for stance, method in STANCES.items():
        if f"stance_method: {method}" in scenario_text:
            return stance
    return "leaning"


def with_stance(scenario_text: str, stance: str) -> str:
    """The scenario override text with `robot.stance_method` of `stance` (one of STANCES) put
    in front; the leaning stance, the scenarios' own, leaves the text as it is."""
    if stance not in STANCES:
        raise ScenarioError(f"stance must be one of {list(STANCES)}, got {stance!r}")
    if stance == "leaning":
        return scenario_text
    return with_keys(scenario_text, f"robot: {{stance_method: {STANCES[stance]}}}")


def with_keys(scenario_text: str, keys: str) -> str:
    """The scenario override text `scenario_text` (a YAML flow mapping) with `keys` (the body
    of one, e.g. `robot: {stance_method: sarcos_upright}`) put in front."""
    text = scenario_text.strip()
    if not (text.startswith("{") and text.endswith("}")):
        raise ScenarioError(f"scenario text must be a YAML flow mapping {{...}}, got {text!r}")
    body = text[1:-1].strip()
    return "{" + ", ".join(k for k in (keys, body) if k) + "}"


def run(name: str, scenario_text: str = "{}", meshcat=None, filename=EXPERIMENTS_FILE,
        variant: str = "ideal", cop_shrink: float | None = None):
    """Loads scenario `name` (with overrides, in the given VARIANTS entry) and simulates it;
    returns the RunResult. `cop_shrink`, if given, replaces the `shrink` of every
    `!CenterOfPressure` task of the hierarchy (a sensitivity study of the CoP region)."""

    scenario = load_scenario(filename, name, with_variant(scenario_text, variant))
    if cop_shrink is not None:
        if not 0.0 < cop_shrink <= 1.0:
            raise ScenarioError(f"cop_shrink must be in (0, 1], got {cop_shrink}")
        for level in getattr(scenario.controller, "levels", []):
            for task in level.tasks:
                if isinstance(task, CenterOfPressure):
                    task.shrink = cop_shrink
    built = None
    if meshcat is not None:
        built = build_diagram(scenario, meshcat=meshcat, record=True)
    return run_scenario(scenario, meshcat=meshcat, built=built, live_view=True)


def add_variant_argument(parser) -> None:
    """Adds `--variant` (one of VARIANTS, default `ideal`) to an example's argument parser."""
    parser.add_argument("--variant", choices=list(VARIANTS), default="ideal",
                        help="ideal actuators on the true state, the seed's robot loop "
                             "(seed), or with the hydraulic actuators and/or the state "
                             "estimator")


def add_stance_argument(parser) -> None:
    """Adds `--stance` (one of STANCES, default `leaning`) to an example's argument parser."""
    parser.add_argument("--stance", choices=list(STANCES), default="leaning",
                        help="the robot's stance: leaning (the pelvis 0.24 rad back, the "
                             "scenarios' own) or upright (robot.stance_method: sarcos_upright)")


def add_meshcat_arguments(parser, no_meshcat_help: str = "run without Meshcat") -> None:
    """Adds `--no-meshcat` and `--meshcat_host` (the interface Meshcat listens on, default
    localhost) to an example's argument parser, for `start_meshcat`."""
    parser.add_argument("--no-meshcat", action="store_true", help=no_meshcat_help)
    parser.add_argument("--meshcat_host", default=meshcat_host.DEFAULT_HOST, metavar="HOST",
                        type=_meshcat_host_argument,
                        help="interface the Meshcat server listens on (default localhost: this "
                             "machine only). Another, e.g. 0.0.0.0, serves it to other machines "
                             "with no authentication: a warning is printed")


def _meshcat_host_argument(text: str) -> str:
    """argparse's `type` for --meshcat_host: a bad host is a usage error, not a traceback."""
    try:
        return meshcat_host.check_host(text)
    except meshcat_host.MeshcatHostError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def start_meshcat(no_meshcat: bool, host: str = meshcat_host.DEFAULT_HOST):
    """A Meshcat for an example to draw into (its URL printed), or None with --no-meshcat. It
    listens on `host` (`drake_hid.viz.meshcat_host.start_meshcat`: localhost unless asked). Each run
    is drawn as it goes and recorded; `finish_meshcat` keeps the last recording up."""
    if no_meshcat:
        return None

    meshcat = meshcat_host.start_meshcat(host)
    set_default_camera(meshcat)
    print(f"Meshcat: open {meshcat.web_url()} in a browser", flush=True)
    return meshcat


def finish_meshcat(meshcat) -> None:
    """At an example's end: with a Meshcat, wait (on a terminal) so that the last run can be
    replayed before the server goes away."""
    if meshcat is not None:
        keep_meshcat_open(meshcat)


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


def plot_run(result, out_dir, prefix: str) -> list:
    """Writes the run's PNG figures into out_dir as `<prefix>_<name>.png`: the figures of
    `drake-hid plot` (plotting.PLOT_NAMES, from the same arrays a run log holds) and, when a
    HandPosition task reached, the hands desired vs actual. Returns their paths."""

    arrays, meta = run_log_arrays(result)
    paths = plot_log_arrays(arrays, meta, out_dir, f"{prefix}_")
    if "hand_error_max_m" in result.summary:
        plt = pyplot()
        times, positions, targets = hand_tracks(result.built, result.logs)
        fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
        for i, side in enumerate(("left", "right")):
            for j, axis in enumerate("xyz"):
                axes[j, i].plot(times, targets[:, i, j], "k--", label="desired")
                axes[j, i].plot(times, positions[:, i, j], label="actual")
                axes[j, i].set_ylabel(f"{side} hand {axis} [m]")
            axes[-1, i].set_xlabel("time [s]")
        axes[0, 0].legend()
        fig.suptitle(f"Hands: desired vs actual\n{meta['description']}")
        paths.append(save_figure(fig, pathlib.Path(out_dir) / f"{prefix}_hands.png"))
    return paths
