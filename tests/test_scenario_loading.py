"""Tier 1: reading scenario YAML within bounds (drake_hid.yaml_safety, the loading path of
drake_hid.sim.scenario and `drake-hid list`): YAML bombs and oversize input refused with a short
message, duplicate keys refused with both lines, a file parsed once however many scenarios it
holds."""

import faulthandler
import pathlib
import re
import time
import tracemalloc

import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from drake_hid import cli, yaml_safety
from drake_hid.errors import ScenarioError
from drake_hid.sim.scenario import (
    MAX_SCENARIO_BYTES, Scenario, ScenarioFile, load_scenario, scenario_names)

DIAGRAMS = pathlib.Path(__file__).resolve().parent.parent / "diagrams"
SCENARIOS = DIAGRAMS / "scenarios.yaml"

# A "billion laughs" document of nine levels of ten aliases each (about 500 bytes, 10^9 nodes
# expanded), as in issue 20.
ALIAS_BOMB = ("a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n"
              + "".join(f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]\n" for k in range(1, 9))
              + "bomb: {description: *a8}\n")
# The same through merge keys: each level merges the one below ten times (the keys collapse
# in the result, but the merge lists grow tenfold per level while constructing).
MERGE_BOMB = ("a0: &a0 {" + ", ".join(f"k{j}: x" for j in range(10)) + "}\n"
              + "".join(f"a{k}: &a{k} {{<<: [{', '.join([f'*a{k - 1}'] * 10)}]}}\n"
                        for k in range(1, 9))
              + "bomb: {description: *a8}\n")

# Safety bounds of the bomb test, with their tolerance: refused here in about 15 ms and 20 KB
# of Python allocations; 1 s and 10 MB leave a margin of 50 times or more for a loaded machine,
# while the unbounded expansion ran for minutes and past 1 GB.
BOMB_SECONDS = 1.0
BOMB_BYTES = 10_000_000
# The longest a refusal's message may be [characters]: a line, with the file's path.
SHORT_MESSAGE = 300


@pytest.mark.parametrize("document", [ALIAS_BOMB, MERGE_BOMB], ids=["aliases", "merge_keys"])
def test_a_yaml_bomb_is_refused_quickly_with_bounded_memory_and_a_short_message(
        tmp_path, document):
    """A 500-byte file of nested aliases (or merge keys) that would expand to 10^9 nodes is
    refused with ScenarioError, in under BOMB_SECONDS wall time and BOMB_BYTES of Python
    allocations (tracemalloc peak), with a message of at most SHORT_MESSAGE characters that
    names the bound and quotes none of the expanded value."""
    path = tmp_path / "bomb.yaml"
    path.write_text(document)
    assert len(document) < 700
    # A watchdog: should the bound regress, end the run in 60 s instead of filling the memory.
    faulthandler.dump_traceback_later(60, exit=True)
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(ScenarioError) as error:
            load_scenario(path, "bomb")
        seconds = time.perf_counter() - start
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
        faulthandler.cancel_dump_traceback_later()
    message = str(error.value)
    assert seconds < BOMB_SECONDS, seconds
    assert peak_bytes < BOMB_BYTES, peak_bytes
    assert len(message) <= SHORT_MESSAGE, message
    assert message.startswith(f"{path}: aliases would expand the document by more than "
                              f"{yaml_safety.MAX_ALIAS_NODES} nodes"), message
    assert "'x'" not in message and "x, x" not in message


def test_a_yaml_bomb_in_the_override_text_is_refused():
    """The same bound applies to --scenario_text (one line, flow style)."""
    text = "{" + ALIAS_BOMB.replace("\n", ", ").rstrip(", ") + "}"
    with pytest.raises(ScenarioError, match="aliases would expand the document") as error:
        load_scenario(SCENARIOS, "momentum_balance", text)
    assert "x, x" not in str(error.value).replace(repr(text)[:200], "")


@pytest.mark.parametrize("document, message", [
    ("a: &a [1, *a]\n", "the alias *a at line 1, column 11 is inside the collection it names"),
    ("a: " + "[" * 100 + "]" * 100 + "\n", "collections are nested deeper than 64 levels"),
])
def test_recursive_and_deeply_nested_documents_are_refused(tmp_path, document, message):
    """An alias inside the collection it names (which the typed loader would follow forever) and
    nesting beyond MAX_DEPTH are refused with a line-long message."""
    path = tmp_path / "odd.yaml"
    path.write_text(document)
    with pytest.raises(ScenarioError, match=re.escape(message)) as error:
        scenario_names(path)
    assert len(str(error.value)) <= SHORT_MESSAGE


def test_an_oversize_file_is_refused_naming_the_bound(tmp_path):
    """A file longer than MAX_SCENARIO_BYTES is refused before it is parsed, by `load_scenario`,
    `scenario_names` and `drake-hid list`, naming the path and the bound; an override text
    likewise, with the text quoted clipped so that the message stays short."""
    path = tmp_path / "huge.yaml"
    scenario = "{duration_s: 1.0, description: padding}"
    with open(path, "w") as file:
        k = 0
        while file.tell() <= MAX_SCENARIO_BYTES:
            file.write(f"s{k}: {scenario}\n")
            k += 1
    expected = (f"{path}: the file has {path.stat().st_size} bytes, beyond the limit of "
                f"{MAX_SCENARIO_BYTES} bytes")
    with pytest.raises(ScenarioError, match=re.escape(expected)):
        load_scenario(path, "s0")
    with pytest.raises(ScenarioError, match=re.escape(expected)):
        scenario_names(path)
    assert cli.main(["list", str(path)]) == 2
    text = "{description: '" + "x" * MAX_SCENARIO_BYTES + "'}"
    with pytest.raises(ScenarioError, match=f"the document has {len(text)} bytes, beyond the "
                                            f"limit of {MAX_SCENARIO_BYTES} bytes") as error:
        load_scenario(SCENARIOS, "momentum_balance", text)
    assert len(str(error.value)) <= SHORT_MESSAGE + 100


TASKS = "      - name: a\n        tasks: [!NewtonEuler {}, !Posture {weight: 0.1}]\n"


@pytest.mark.parametrize("document, key, line, first_line", [
    # Top level: the second `only` silently replaced the first.
    ("only:\n  duration_s: 1.0\nonly:\n  duration_s: 2.0\n", "'only'", 3, 1),
    # Nested in a scenario: the second `levels` (empty) won, and the message said "levels is
    # empty".
    ("only:\n  controller: !Hierarchical\n    levels:\n" + TASKS + "    levels: []\n",
     "'levels' in only.controller", 6, 3),
    # Inside a task.
    ("only:\n  controller: !Hierarchical\n    levels:\n      - name: a\n        tasks:\n"
     "          - !NewtonEuler {}\n          - !Friction\n              coefficient: 0.8\n"
     "              coefficient: 0.5\n",
     "'coefficient' in only.controller.levels[0].tasks[1]", 9, 8),
])
def test_a_duplicate_key_in_a_file_is_refused_naming_it_and_both_lines(
        tmp_path, document, key, line, first_line):
    """A key given twice in one mapping of a file, at any depth, raises ScenarioError naming the
    file, the key (with its path) and the lines of both copies (1-based, from the YAML marks)."""
    path = tmp_path / "twice.yaml"
    path.write_text(document)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path, "only")
    message = str(error.value)
    assert message.startswith(f"{path}: duplicate key {key} at line {line}, column "), message
    assert f"(first at line {first_line}, column " in message, message


def test_a_duplicate_key_in_the_override_text_is_refused_naming_it_and_both_places():
    """In --scenario_text (one line: the columns tell the copies apart) a key given twice, e.g.
    force_W (the second copy, zeros, left the push at zero), is refused naming the key, its
    path and where both copies are."""
    text = "{pushes: [{body: pelvis, force_W: [50, 0, 0], duration_s: 0.1, force_W: [0, 0, 0]}]}"
    with pytest.raises(ScenarioError) as error:
        load_scenario(SCENARIOS, "push_recovery", text)
    message = str(error.value)
    first, second = text.index("force_W") + 1, text.rindex("force_W") + 1
    assert message == (f"scenario_text {text!r}: duplicate key 'force_W' in pushes[0] at "
                       f"line 1, column {second} (first at line 1, column {first})"), message


def test_a_key_that_a_merge_key_also_brings_is_not_a_duplicate(tmp_path):
    """`<<: *base` then a key of the base overrides it, as YAML's merge keys specify: that is
    not a duplicate (only keys written twice in one mapping are)."""
    path = tmp_path / "merged.yaml"
    path.write_text("_base: &base\n  duration_s: 1.5\n  description: base\n"
                    "  controller: !Hierarchical {levels: [{tasks: [!NewtonEuler {}]}]}\n"
                    "derived:\n  <<: *base\n  duration_s: 2.5\n")
    scenario = load_scenario(path, "derived")
    assert (scenario.duration_s, scenario.description) == (2.5, "base")


def _scenario_file_text(count: int) -> str:
    """`count` scenarios shaped like diagrams/scenarios.yaml's, each with its own duration."""
    return "".join(
        f"s{k}:\n  description: scenario {k}\n  duration_s: {1.0 + 0.01 * k}\n"
        f"  pushes: [{{body: pelvis, start_s: 0.5, force_W: [{k}.0, 0.0, 0.0]}}]\n"
        f"  controller: !Hierarchical\n    levels:\n"
        f"      - name: constraints\n        tasks: [!NewtonEuler {{}}, !Contact {{}},"
        f" !Friction {{coefficient: 0.8}}]\n"
        f"      - name: motion\n        tasks: [!Momentum {{}}, !Posture {{weight: 0.1}}]\n"
        for k in range(count))


def test_a_file_of_200_scenarios_is_parsed_once_to_load_and_to_list_them_all(
        tmp_path, monkeypatch, capsys):
    """ScenarioFile parses the file once and builds every one of its 200 scenarios from that
    parse (each as load_scenario reads it); `drake-hid list` parses it once and lists all 200
    (it parsed the file three times per scenario)."""
    path = tmp_path / "many.yaml"
    path.write_text(_scenario_file_text(200))
    parses = []
    parse = yaml_safety.parse_yaml

    def counting_parse(*args, **kwargs):
        parses.append(kwargs.get("name"))
        return parse(*args, **kwargs)

    monkeypatch.setattr(yaml_safety, "parse_yaml", counting_parse)
    scenarios = ScenarioFile(path)
    loaded = [scenarios.load(name) for name in scenarios.names]
    assert parses == [str(path)]
    assert [s.duration_s for s in loaded] == pytest.approx([1.0 + 0.01 * k for k in range(200)],
                                                           abs=1e-12)
    assert [s.pushes[0].force_W for s in loaded] == [[float(k), 0.0, 0.0] for k in range(200)]
    for k in (0, 199):
        assert loaded[k] == load_scenario(path, f"s{k}")
    parses.clear()
    capsys.readouterr()
    assert cli.main(["list", str(path)]) == 0
    out = capsys.readouterr().out
    assert parses == [str(path)]
    heads = [line for line in out.splitlines() if not line.startswith(" ")]
    assert [line.split(":")[0] for line in heads] == [f"s{k}" for k in range(200)]
    assert heads[199] == "s199: 2.99 s, ideal actuators, hierarchical, levels constraints | motion"


def test_a_file_and_its_override_text_are_each_parsed_once(monkeypatch):
    """load_scenario with a file and an override text parses each exactly once."""
    parses = []
    parse = yaml_safety.parse_yaml
    monkeypatch.setattr(yaml_safety, "parse_yaml",
                        lambda *args, **kwargs: parses.append(kwargs["name"]) or
                        parse(*args, **kwargs))
    load_scenario(SCENARIOS, "momentum_balance", "{duration_s: 2.0}")
    assert parses == [str(SCENARIOS), "scenario_text"]


ALL_SCENARIOS = [(path.name, name) for path in sorted(DIAGRAMS.glob("*.yaml"))
                 for name in scenario_names(path)]


@pytest.mark.parametrize("filename, name", ALL_SCENARIOS)
def test_the_bounded_loader_reads_what_pydrakes_typed_loader_reads(filename, name):
    """Each scenario of diagrams/*.yaml, read by the bounded parse and merged by
    yaml_safety.load_typed, equals pydrake's own yaml_load_typed of the file (compared as
    pydrake's YAML dump of both): tags, anchors, merge keys and defaults as pydrake reads them."""
    path = DIAGRAMS / filename
    ours = ScenarioFile(path).load(name)
    pydrakes = yaml_load_typed(schema=Scenario, filename=str(path), child_name=name,
                               defaults=Scenario())
    assert yaml_dump_typed(ours) == yaml_dump_typed(pydrakes)


def test_a_large_value_in_an_error_is_quoted_clipped():
    """A long value where a number belongs (aliases can make one long) is quoted to 200
    characters, with its length, not whole."""
    text = "{duration_s: [" + ", ".join(["1.0"] * 5000) + "]}"
    with pytest.raises(ScenarioError, match=r"duration_s must be a number, got \[1\.0, 1\.0"
                                            r".*\.\.\. \(25000 characters\)") as error:
        load_scenario(None, None, text)
    assert len(str(error.value)) < 700
