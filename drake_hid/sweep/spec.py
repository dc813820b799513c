"""A sweep file: one scenario and the runs made from it.

    scenario: {file: ../experiments.yaml, name: push_recovery, scenario_text: "{duration_s: 3}"}
    grid:
      ground.friction_coefficient: [0.3, 0.5, 0.8]   # a field path: a list of values
      feedback:                                     # a labelled axis: label -> overrides
        pd: {}
        lqr: {controller: !Hierarchical {levels: [...]}}
    runs:                                           # explicit runs
      - labels: {point: torso front, impulse_ns: 9.5}
        overrides: {pushes: [{body: torso, ...}]}
    samples:                                        # seeded random samples
      count: 32
      seed: 1
      uniform:
        model_error.link_mass_scale: {low: 0.9, high: 1.1, per_link: true}

The runs are the product of the grid's axes (in the file's order), the explicit runs and the
samples, the last varying fastest; a part left out adds nothing to the product. `file` is
relative to the sweep file. Each run's overrides go on top of the base `scenario_text` (mappings
field by field, lists whole) into one override text, and every run's scenario is loaded with it
(`ScenarioFile.load`) and checked against the robot's links when the sweep is loaded, so a bad
value is an error naming the run before anything runs. Top-level keys starting with `_` are
ignored (templates for YAML anchors).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import pathlib
import re
import typing
import zlib
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from drake_hid import yaml_safety
from drake_hid.errors import ScenarioError, SweepError
from drake_hid.robot.model import link_names
from drake_hid.sim.scenario import MAX_SCENARIO_BYTES, Scenario, ScenarioFile, moved_key_hint
from drake_hid.yaml_safety import schema_fields

SWEEP_KEYS = ("description", "scenario", "grid", "runs", "samples")
MAX_RUNS = 100_000
MAX_SWEEP_BYTES = MAX_SCENARIO_BYTES
# Columns every results row has: a label or a field path must not take their names.
RESERVED_COLUMNS = ("run", "run_key", "seed", "sample", "error", "wall_time_s", "worker",
                    "scenario_text")


@dataclass(frozen=True)
class _Choice:
    """One value of one axis: the columns it gives a run, its overrides (plain YAML data) and
    where in the sweep file it comes from (for messages)."""

    columns: dict
    overrides: dict
    origin: str


@dataclass
class SweepRun:
    """One simulation of a sweep.

    Attributes:
        index: Its place in the sweep (the results' row order).
        columns: What varies between runs, by column name: a grid field's value (a
            non-scalar as JSON text), a labelled axis's label, an explicit run's labels (or,
            with none, its overrides flattened), the sample's index and sampled values.
        scenario_text: The whole override text: `drake-hid run FILE --scenario_name NAME
            --scenario_text TEXT` runs it alone.
        key: A digest of the scenario's file entry, the override text and the scenario they
            resolve to (every field, the code's defaults included): a results row belongs to
            this run only if its key is this, so a changed default does not pass old results
            off as this run's.
        seed: The scenario's `random_seed` (its sensors' noise).
    """

    index: int
    columns: dict
    scenario_text: str
    key: str
    seed: int


@dataclass
class Sweep:
    """A loaded sweep: the scenario and its runs, every one checked.

    Attributes:
        source: The sweep file (or what stood for it), for messages.
        scenario_file: The scenario file's path. scenario_file_text: its contents as read
            when the sweep was loaded; every run is loaded from them.
    """

    source: str
    description: str
    scenario_file: pathlib.Path
    scenario_file_text: str
    scenario_name: str
    scenario_text: str
    runs: list = field(default_factory=list)

    def select(self, keep) -> "Sweep":
        """The same sweep with only the runs for which `keep(run)` is true (indices kept, so
        that their results are those of the whole sweep's runs)."""
        return dataclasses.replace(self, runs=[run for run in self.runs if keep(run)])


# --- The override text ------------------------------------------------------------------------

_PLAIN_TEXT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# Words plain YAML reads as something other than text.
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null"}


def _text(value: str) -> str:
    if _PLAIN_TEXT.match(value) and value.lower() not in _YAML_WORDS:
        return value
    return json.dumps(value)  # a JSON string is a YAML double-quoted string


def _number(value: float) -> str:
    """A float as YAML text that reads back as the same float (PyYAML's resolver wants a dot
    in the mantissa: `1e-05` would be text)."""
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = repr(value)
    mantissa, _, exponent = text.partition("e")
    if exponent and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def flow_yaml(value) -> str:
    """Plain YAML data (tags as `_tag` entries, as `yaml_safety.parse_yaml` gives them) as one
    line of flow-style YAML that parses back to the same data."""
    if isinstance(value, dict):
        body = "{" + ", ".join(f"{_text(str(k))}: {flow_yaml(v)}" for k, v in value.items()
                               if k != "_tag") + "}"
        return f"{value['_tag']} {body}" if "_tag" in value else body
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(flow_yaml(v) for v in value) + "]"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, str):
        return _text(value)
    raise SweepError(f"cannot write {value!r} ({type(value).__name__}) as YAML")


def _is_mapping(value) -> bool:
    """A mapping merged field by field (a tagged one, a task, is replaced whole)."""
    return isinstance(value, dict) and "_tag" not in value


def _merges(a, b) -> bool:
    """Whether mapping `b` on top of `a` merges field by field, as pydrake merges: both
    untagged, or a tagged union's member on the same member (another tag replaces it)."""
    return isinstance(a, dict) and isinstance(b, dict) and a.get("_tag") == b.get("_tag")


def _overridden(base: dict, top: dict) -> dict:
    """`base` with `top` on top, as a second override text would apply: mappings field by
    field (a tagged union's member when the tag is the same), anything else replaced."""
    result = dict(base)
    for key, value in top.items():
        if key in result and _merges(result[key], value):
            result[key] = _overridden(result[key], value)
        else:
            result[key] = value
    return result


def _combined(a: dict, b: dict, origins, path: str = "") -> dict:
    """The union of two axes' overrides, which must set different fields (of the same member,
    where a field is a tagged union's)."""
    result = dict(a)
    for key, value in b.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in result:
            result[key] = value
        elif key == "_tag" and result[key] == value:
            continue
        elif _merges(result[key], value):
            result[key] = _combined(result[key], value, origins, where)
        else:
            raise SweepError(f"{origins[0]} and {origins[1]} both set {where}: a run takes each "
                             f"field from one axis only")
    return result


def _nested(path: str, value, tags=None) -> dict:
    """{"a": {"b": value}} for path "a.b"; the mapping of a field whose path is in `tags` (a
    tagged union's, `field_kind`) carries that tag: {"a": {"_tag": "!Member", "b": value}}."""
    parts = path.split(".")
    for k in range(len(parts) - 1, -1, -1):
        value = {parts[k]: value}
        owner = ".".join(parts[:k])
        if tags and k > 0 and owner in tags:
            value = {"_tag": tags[owner], **value}
    return value


def _cell(value):
    """A column's value: a scalar as it is, anything else as JSON text."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value)


def flatten(data, prefix: str = "") -> dict:
    """Nested mappings as one mapping with dotted names; lists and tagged mappings as JSON
    text (an override replaces them whole)."""
    if not _is_mapping(data):
        return {prefix: _cell(data)}
    out = {}
    for key, value in data.items():
        out.update(flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


# --- Checking the file's parts ----------------------------------------------------------------

def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 200 else f"{text[:200]}... ({len(text)} characters)"


def _mapping(value, key: str, required=(), optional=()) -> dict:
    """`value` as a mapping whose keys are `required` and some of `optional`."""
    if not isinstance(value, dict) or "_tag" in value:
        raise SweepError(f"{key} must be a mapping with keys {list(required) + list(optional)}, "
                         f"got {_shown(value)}")
    valid = list(required) + list(optional)
    for name in value:
        if name not in valid:
            raise SweepError(f"{key}.{name} is not a key of {key}; valid keys: {valid}")
    for name in required:
        if name not in value:
            raise SweepError(f"{key} needs the key {name!r} (keys: {valid})")
    return value


def _string(value, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise SweepError(f"{key} must be a non-empty string, got {_shown(value)}")
    return value


def _integer(value, key: str, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        raise SweepError(f"{key} must be an integer in [{minimum}, {maximum}], got {_shown(value)}")
    return value


def _number_in(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SweepError(f"{key} must be a finite number, got {_shown(value)}")
    return float(value)


def _is_scalar(value) -> bool:
    return isinstance(value, (bool, int, float, str))


def _unoptional(kind):
    if typing.get_origin(kind) is typing.Union:
        options = [k for k in typing.get_args(kind) if k is not type(None)]
        if len(options) == 1:
            return options[0]
    return kind


def _union_members(kind):
    """The member dataclasses of a tagged union field's type, else None."""
    if typing.get_origin(kind) is not typing.Union:
        return None
    members = [k for k in typing.get_args(kind) if k is not type(None)]
    if len(members) < 2 or not all(schema_fields(k) is not None for k in members):
        return None
    return members


def field_kind(path: str, key: str, base=None, tags=None):
    """The type of the scenario field at dotted `path` (`ground.friction_coefficient`, or a
    mapping field's entry, `model_error.link_mass_scale.pelvis`); `key` names where the path
    was given. Through a tagged union (`actuator.substeps`) the path follows the member the
    `base` scenario chose, and `tags` (a dict, if given) gets its tag under the union's path,
    so that the override merges into that member (`_nested`)."""
    if not isinstance(path, str) or not path:
        raise SweepError(f"{key}: a field path must be text such as ground.friction_coefficient, "
                         f"got {_shown(path)}")
    if "[" in path:
        raise SweepError(f"{key}: {path!r} indexes a list; a field path names mapping fields "
                         f"only (an override replaces a list whole: set the whole list, e.g. "
                         f"`pushes`, in runs[].overrides or a labelled axis)")
    kind = Scenario
    value = base
    parts = path.split(".")
    for k, part in enumerate(parts):
        here = ".".join(parts[:k + 1])
        kind = _unoptional(kind)
        members = _union_members(kind)
        if members is not None and value is not None:
            kind = type(value)
            if tags is not None:
                tags[".".join(parts[:k])] = f"!{kind.__name__}"
        hints = schema_fields(kind)
        if hints is not None:
            if part not in hints:
                owner = ".".join(parts[:k]) or "the scenario"
                if members is not None:
                    owner = f"{owner} (!{kind.__name__}, the scenario's member)"
                raise SweepError(f"{key}: {here!r} is not a field of {owner}; valid fields: "
                                 f"{list(hints)}{moved_key_hint(here)}")
            kind = hints[part]
            value = getattr(value, part, None) if value is not None else None
        elif typing.get_origin(kind) is dict:
            kind = typing.get_args(kind)[1]
            value = value.get(part) if isinstance(value, dict) else None
        else:
            raise SweepError(f"{key}: {'.'.join(parts[:k])!r} is a list or a tagged union, which "
                             f"a field path cannot go into; set it in runs[].overrides or a "
                             f"labelled axis (a list whole; a tagged member, e.g. actuator: "
                             f"!Hydraulic {{substeps: 2}}, merges into the scenario's member of "
                             f"the same tag)")
    return kind


def _grid_axes(grid, base) -> list:
    if not isinstance(grid, dict) or "_tag" in grid or not grid:
        raise SweepError(f"grid must be a mapping from field paths (to lists of values) or axis "
                         f"names (to mappings label -> overrides), got {_shown(grid)}")
    axes = []
    for name, values in grid.items():
        key = f"grid.{name}"
        if isinstance(values, list):
            tags = {}
            field_kind(name, key, base, tags)
            if not values:
                raise SweepError(f"{key} is an empty list; give at least one value")
            axes.append([_Choice({name: _cell(v)}, _nested(name, v, tags), f"{key}[{k}]")
                         for k, v in enumerate(values)])
        elif _is_mapping(values):
            if not isinstance(name, str) or not name:
                raise SweepError(f"{key}: an axis name must be text, got {_shown(name)}")
            if name.split(".")[0] in typing.get_type_hints(Scenario):
                raise SweepError(
                    f"{key} is a scenario field: a grid axis over a field takes a list of "
                    f"values (e.g. grid: {{ground.friction_coefficient: [0.3, 0.5]}}); a labelled "
                    f"axis (a mapping label -> overrides) needs a name that is not a field")
            if not values:
                raise SweepError(f"{key} has no labels; give at least one (label: overrides)")
            choices = []
            for label, overrides in values.items():
                if not _is_scalar(label):
                    raise SweepError(f"{key}: a label must be a scalar, got {_shown(label)}")
                if not _is_mapping(overrides):
                    raise SweepError(f"{key}.{label} must be a mapping of scenario overrides "
                                     f"(e.g. {{ground: {{friction_coefficient: 0.5}}}}), got "
                                     f"{_shown(overrides)}")
                choices.append(_Choice({name: label}, overrides, f"{key}.{label}"))
            axes.append(choices)
        else:
            raise SweepError(f"{key} must be a list of values (a field path) or a mapping label "
                             f"-> overrides (a labelled axis), got {_shown(values)}")
    return axes


def _explicit_runs(runs) -> list:
    if not isinstance(runs, list) or not runs:
        raise SweepError(f"runs must be a non-empty list of {{labels: {{...}}, overrides: "
                         f"{{...}}}}, got {_shown(runs)}")
    choices = []
    for k, entry in enumerate(runs):
        key = f"runs[{k}]"
        entry = _mapping(entry, key, optional=("labels", "overrides"))
        if not entry:
            raise SweepError(f"{key} is empty; give labels and/or overrides")
        labels = entry.get("labels", {})
        if not _is_mapping(labels):
            raise SweepError(f"{key}.labels must be a mapping of column names to scalars, got "
                             f"{_shown(labels)}")
        for name, value in labels.items():
            if not isinstance(name, str) or not _is_scalar(value):
                raise SweepError(f"{key}.labels.{name} must be a scalar under a text name, got "
                                 f"{_shown(value)}")
        overrides = entry.get("overrides", {})
        if not _is_mapping(overrides):
            raise SweepError(f"{key}.overrides must be a mapping of scenario overrides, got "
                             f"{_shown(overrides)}")
        choices.append(_Choice(dict(labels) if labels else flatten(overrides), overrides, key))
    return [choices]


def _samples(samples, base) -> list:
    samples = _mapping(samples, "samples", required=("count", "uniform"), optional=("seed",))
    count = _integer(samples["count"], "samples.count", 1, MAX_RUNS)
    seed = _integer(samples.get("seed", 0), "samples.seed", 0, 2 ** 63 - 1)
    uniform = samples["uniform"]
    if not _is_mapping(uniform) or not uniform:
        raise SweepError(f"samples.uniform must map field paths to {{low: ..., high: ..., "
                         f"per_link: false}}, got {_shown(uniform)}")
    fields = []
    for path, spec in uniform.items():
        key = f"samples.uniform.{path}"
        spec = _mapping(spec, key, required=("low", "high"), optional=("per_link",))
        low, high = _number_in(spec["low"], f"{key}.low"), _number_in(spec["high"], f"{key}.high")
        if low > high:
            raise SweepError(f"{key}: low must be <= high, got low {low}, high {high}")
        per_link = spec.get("per_link", False)
        if not isinstance(per_link, bool):
            raise SweepError(f"{key}.per_link must be true or false, got {_shown(per_link)}")
        tags = {}
        kind = field_kind(path, key, base, tags)
        if per_link and kind != typing.Dict[str, float]:
            raise SweepError(f"{key}: per_link needs a mapping of link names to numbers (such "
                             f"as model_error.link_mass_scale); {path} is {kind}")
        if not per_link and kind is not float:
            raise SweepError(f"{key}: a uniform sample needs a number field; {path} is {kind}"
                             + (" (per_link: true samples each link)"
                                if typing.get_origin(kind) is dict else ""))
        fields.append((path, low, high, per_link, tags))
    links = link_names(base.robot.variant)
    choices = []
    for k in range(count):
        columns, overrides = {"sample": k}, {}
        for path, low, high, per_link, tags in fields:
            # One stream per (seed, sample, field): a sample's values do not change when
            # samples or fields are added.
            rng = np.random.default_rng([seed, k, zlib.crc32(path.encode())])
            if per_link:
                value = {name: float(x) for name, x in zip(links, rng.uniform(low, high,
                                                                                len(links)))}
            else:
                value = float(rng.uniform(low, high))
            overrides = _combined(overrides, _nested(path, value, tags),
                                  (f"samples.uniform.{path}", "another sampled field"))
            columns.update(flatten(value, path))
        choices.append(_Choice(columns, overrides, f"samples[{k}]"))
    return [choices]


def _describe(columns: dict) -> str:
    text = ", ".join(f"{k}={v}" for k, v in columns.items())
    return text if len(text) <= 200 else f"{text[:200]}..."


def _check_links(scenario, where: str) -> None:
    """The links and bodies a run's scenario names exist (the builder would find out only when
    the run starts)."""
    variant = scenario.robot.variant
    bodies = link_names(variant, massless=True)
    for k, push in enumerate(scenario.pushes):
        if push.body not in bodies:
            raise SweepError(f"{where}pushes[{k}].body: no body of the robot named "
                             f"{push.body!r}; valid bodies: {list(bodies)}")
    for table in ("link_mass_scale", "link_com_offset_m"):
        for name in getattr(scenario.model_error, table):
            if name not in bodies:
                raise SweepError(f"{where}model_error.{table}: the robot has no link {name!r}; "
                                 f"its links: {list(bodies)}")


# --- Loading ----------------------------------------------------------------------------------


def read_sweep_data(path) -> dict:
    """A sweep file's plain YAML data (bounded parse, no duplicate keys)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise SweepError(f"sweep file {str(path)!r} does not exist"
                         + (" (it is a directory)" if path.is_dir() else ""))
    try:
        return yaml_safety.read_yaml_file(path, max_bytes=MAX_SWEEP_BYTES)
    except yaml_safety.RefusedYaml as error:
        raise SweepError(f"{path}: {error}") from None
    except Exception as error:  # PyYAML's parser errors
        raise SweepError(f"{path}: not valid YAML: {error}") from None


def load_sweep(path) -> Sweep:
    """Reads a sweep file and makes its runs, each checked; see the module's docstring.

    Raises:
        SweepError: a key, type or value of the sweep file is not valid, or a run's scenario
            does not load (the message names the run and its columns, then the scenario's
            error).
    """
    path = pathlib.Path(path)
    return sweep_from_data(read_sweep_data(path), source=str(path), directory=path.parent)


def sweep_from_data(data, source: str = "sweep", directory=".") -> Sweep:
    """`load_sweep` on data already parsed (e.g. changed by an example first); `file` is
    relative to `directory`."""
    try:
        return _sweep_from_data(data, source, pathlib.Path(directory))
    except SweepError as error:
        raise SweepError(f"{source}: {error}") from None


def _sweep_from_data(data, source: str, directory: pathlib.Path) -> Sweep:
    if not _is_mapping(data):
        raise SweepError(f"a sweep file is a mapping with keys {list(SWEEP_KEYS)}, got "
                         f"{_shown(data)}")
    data = _mapping(data, "the sweep file", required=("scenario",),
                    optional=[k for k in SWEEP_KEYS if k != "scenario"])
    if not any(part in data for part in ("grid", "runs", "samples")):
        raise SweepError("the sweep has no runs: give grid, runs and/or samples")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SweepError(f"description must be text, got {_shown(description)}")
    scenario = _mapping(data["scenario"], "scenario", required=("file", "name"),
                        optional=("scenario_text",))
    file_name = _string(scenario["file"], "scenario.file")
    scenario_name = _string(scenario["name"], "scenario.name")
    base_text = scenario.get("scenario_text", "{}")
    if not isinstance(base_text, str):
        raise SweepError(f"scenario.scenario_text must be YAML text such as \"{{duration_s: "
                         f"2}}\", got {_shown(base_text)}")
    scenario_file = (directory / file_name).resolve()
    if not scenario_file.is_file():
        raise SweepError(f"scenario.file {file_name!r} does not exist (looked for "
                         f"{scenario_file}; the path is relative to the sweep file)")
    file_text = scenario_file.read_text()
    try:
        scenarios = ScenarioFile(scenario_file, text=file_text)
        if scenario_name not in scenarios.names:
            raise SweepError(f"scenario.name {scenario_name!r} is not in {scenario_file}; valid "
                             f"names: {scenarios.names}")
        base = scenarios.load(scenario_name, base_text)
        base_data = yaml_safety.parse_yaml(base_text, name="scenario_text",
                                           max_bytes=MAX_SCENARIO_BYTES) or {}
    except ScenarioError as error:
        raise SweepError(f"scenario: {error}") from None
    axes = []
    if "grid" in data:
        axes += _grid_axes(data["grid"], base)
    if "runs" in data:
        axes += _explicit_runs(data["runs"])
    if "samples" in data:
        axes += _samples(data["samples"], base)
    _check_columns(axes)
    total = math.prod(len(axis) for axis in axes)
    if total > MAX_RUNS:
        raise SweepError(f"the sweep has {total} runs ({' x '.join(str(len(a)) for a in axes)}), "
                         f"more than {MAX_RUNS}")
    entry = json.dumps(scenarios.plain(scenario_name), sort_keys=True, default=str)
    runs = []
    for index, choices in enumerate(itertools.product(*axes)):
        columns, overrides, origin = {}, {}, None
        for choice in choices:
            columns.update(choice.columns)
            overrides = _combined(overrides, choice.overrides, (origin, choice.origin))
            origin = choice.origin if origin is None else f"{origin} + {choice.origin}"
        text = flow_yaml(_overridden(base_data, overrides))
        where = f"run {index} ({_describe(columns)}): "
        try:
            run_scenario = scenarios.load(scenario_name, text)
        except ScenarioError as error:
            raise SweepError(f"{where}{error}") from None
        _check_links(run_scenario, where)
        resolved = yaml_dump_typed(run_scenario)
        key = hashlib.sha256(
            f"{entry}\n{scenario_name}\n{text}\n{resolved}".encode()).hexdigest()[:16]
        runs.append(SweepRun(index=index, columns=columns, scenario_text=text, key=key,
                             seed=run_scenario.random_seed))
    return Sweep(source=source, description=description, scenario_file=scenario_file,
                 scenario_file_text=file_text, scenario_name=scenario_name,
                 scenario_text=base_text, runs=runs)


def _check_columns(axes) -> None:
    """Each column comes from one axis and takes no reserved name."""
    owner = {}
    for axis in axes:
        names = {name: choice.origin for choice in axis for name in choice.columns}
        for name, origin in names.items():
            if name in RESERVED_COLUMNS and not (name == "sample"
                                                 and origin.startswith("samples")):
                raise SweepError(f"{origin}: column {name!r} is reserved for the results "
                                 f"(reserved: {list(RESERVED_COLUMNS)}); rename the label")
            if name in owner:
                raise SweepError(f"{owner[name]} and {origin} both give the column {name!r}")
        for name, origin in names.items():
            owner[name] = origin
