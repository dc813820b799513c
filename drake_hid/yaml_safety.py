"""YAML read within bounds: one parse, aliases that cannot blow up, no duplicate keys.

`parse_yaml` returns what pydrake's `yaml_load` returns (plain data, a tag kept as a `_tag`
entry of its mapping, top-level keys starting with `_` dropped) but refuses, with a
`RefusedYaml` one line long, a document

- longer than `max_bytes`;
- whose aliases (`*name`, also through `<<: *name`) would expand it by more than
  `MAX_ALIAS_NODES` nodes: the expanded size is counted per node while composing, from its
  children's, each node once (a 500-byte "billion laughs" document that expands to 10^9 nodes
  is refused after composing a few dozen);
- with an alias to a collection that contains it (a recursive structure) or nested deeper
  than `MAX_DEPTH`;
- with a key given twice in one mapping, at any depth (the key, where, both lines).

`load_typed` then merges such data into a schema instance as pydrake's `yaml_load_typed`
does, without parsing again; `schema_fields` lists a schema's fields, for a Python dataclass and
for a Drake config struct (`MultibodyPlantConfig`, `SimulatorConfig`) alike.
"""

import collections.abc
import copy
import dataclasses
import io
import os
import typing

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.resolver import Resolver

try:  # libyaml's scanner and parser, in C: about 20 times faster than PyYAML's
    from yaml._yaml import CParser as _EventParser
except ImportError:  # PyYAML built without libyaml
    from yaml.parser import Parser
    from yaml.reader import Reader
    from yaml.scanner import Scanner

    class _EventParser(Reader, Scanner, Parser):
        def __init__(self, stream):
            Reader.__init__(self, stream)
            Scanner.__init__(self)
            Parser.__init__(self)

# How many nodes aliases may add to a document when expanded. The project's scenario files add
# a few hundred; a file of 200 scenarios that each merge a 100-node base adds 20,000.
MAX_ALIAS_NODES = 100_000
# Nesting depth of collections: a scenario nests about 8 deep; the composer and the typed
# loader recurse per level.
MAX_DEPTH = 64


class RefusedYaml(yaml.YAMLError):
    """A YAML document refused for its size, its aliases, its nesting or a duplicate key.

    The message is one line and quotes no value of the document.
    """


def _where(mark) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}"


def _short(text: str) -> str:
    """A key as a message quotes it: a key can be long too."""
    return text if len(text) <= 60 else f"{text[:60]}..."


class _BoundedComposer(Composer):
    """PyYAML's composer, counting each node's expanded size as it is composed (children before
    parents, so from the sizes of its children) and checking each mapping's keys."""

    def __init__(self):
        super().__init__()
        # Expanded size [nodes] of every node composed so far, by id (the nodes live as long as
        # the loader, so ids are not reused).
        self._sizes = {}
        self._composed = 0
        # The `index` of each node being composed, root first (None for the root and for a
        # mapping's key, the key's node for a mapping's value, the position in a sequence): the
        # key path in messages.
        self._path = []

    def compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            event = self.peek_event()
            node = super().compose_node(parent, index)  # raises on an undefined alias
            if id(node) not in self._sizes:  # still being composed: it contains the alias
                raise RefusedYaml(f"the alias *{event.anchor} at {_where(event.start_mark)} "
                                  f"is inside the collection it names (a recursive structure)")
            return node
        if len(self._path) >= MAX_DEPTH:
            raise RefusedYaml(f"collections are nested deeper than {MAX_DEPTH} levels at "
                              f"{_where(self.peek_event().start_mark)}")
        self._path.append(index)
        try:
            node = super().compose_node(parent, index)
            if isinstance(node, MappingNode):
                self._check_keys(node)
        finally:
            self._path.pop()
        if isinstance(node, MappingNode):
            children = [child for pair in node.value for child in pair]
        elif isinstance(node, SequenceNode):
            children = node.value
        else:
            children = ()
        size = 1 + sum(self._sizes[id(child)] for child in children)
        self._sizes[id(node)] = size
        self._composed += 1
        # The whole document expands to at least this node's size plus one per node composed
        # later, so once this is over the bound the document is too.
        if size - self._composed > MAX_ALIAS_NODES:
            raise RefusedYaml(
                f"aliases would expand the document by more than {MAX_ALIAS_NODES} nodes "
                f"(the collection at {_where(node.start_mark)} alone expands to {size}); "
                f"refused as a YAML bomb")
        return node

    def _check_keys(self, node):
        first = {}
        for key, _ in node.value:
            if not isinstance(key, ScalarNode):
                continue  # a collection as a key: the constructor refuses it (unhashable)
            # Resolved tag and text: `1` and `'1'` are different keys, `a` and `'a'` the same.
            seen = first.setdefault((key.tag, key.value), key)
            if seen is not key:
                where = self._path_text()
                raise RefusedYaml(
                    f"duplicate key {_short(key.value)!r}{f' in {where}' if where else ''} at "
                    f"{_where(key.start_mark)} (first at {_where(seen.start_mark)})")

    def _path_text(self) -> str:
        """The key path of the mapping being checked, e.g. `only.pushes[0]`."""
        text = ""
        for index in self._path:
            if isinstance(index, ScalarNode):
                text += f".{_short(index.value)}" if text else _short(index.value)
            elif isinstance(index, int):
                text += f"[{index}]"
        return text


class _BoundedLoader(_BoundedComposer, _EventParser, SafeConstructor, Resolver):
    """SafeLoader's constructor and resolver, with pydrake's handling of tags, on the bounded
    composer; the composer's methods come before the C parser's own composer in the MRO."""

    def __init__(self, stream):
        _EventParser.__init__(self, stream)
        _BoundedComposer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)

    def _construct_tagged(self, tag, node):
        """As pydrake's loader: a tagged mapping with its tag as an extra `_tag` entry."""
        result = self.construct_mapping(node)
        result.update({"_tag": tag})
        return result


_BoundedLoader.add_multi_constructor("", _BoundedLoader._construct_tagged)


def parse_yaml(source, *, name: str, max_bytes: int):
    """Parses one YAML document within the bounds above.

    Args:
        source: The document, as text or bytes.
        name: What the parser's own error messages call it (a file name).
        max_bytes: The longest document accepted [bytes, UTF-8].

    Returns:
        The data as pydrake's `yaml_load(data=source)` returns it.

    Raises:
        RefusedYaml: see the module's docstring.
        yaml.YAMLError: the text is not YAML.
    """
    raw = source.encode("utf-8") if isinstance(source, str) else source
    if len(raw) > max_bytes:
        raise RefusedYaml(f"the document has {len(raw)} bytes, beyond the limit of {max_bytes} "
                          f"bytes")
    stream = io.BytesIO(raw)
    stream.name = name
    loader = _BoundedLoader(stream)
    try:
        data = loader.get_single_data()
    finally:
        loader.dispose()
    if isinstance(data, dict):
        for key in list(data):
            # pydrake's yaml_load drops these (templates for anchors); it calls str methods on
            # the keys, so a key that is not text fails there too.
            if not isinstance(key, str):
                raise RefusedYaml(f"every top-level key must be a name (text), got {key!r}")
            if key.startswith("_"):
                del data[key]
    return data


def read_yaml_file(path, *, max_bytes: int):
    """`parse_yaml` of a file's contents; the file is read no further than `max_bytes` + 1."""
    with open(path, "rb") as file:
        raw = file.read(max_bytes + 1)
        if len(raw) > max_bytes:
            size = os.fstat(file.fileno()).st_size
            raise RefusedYaml(f"the file has {size or 'more than ' + str(max_bytes)} bytes, "
                              f"beyond the limit of {max_bytes} bytes")
    return parse_yaml(raw, name=str(path), max_bytes=max_bytes)


def load_typed(data, defaults):
    """pydrake's `yaml_load_typed(schema=type(defaults), defaults=defaults)` on `data` already
    parsed (by `parse_yaml`): the rest of that function's body, with its default options, so
    that its merging rules and error messages stay pydrake's. (pydrake 1.51 parses in the same
    call; `tests/test_scenario_loading.py` checks the two agree on the project's files.)"""
    from pydrake.common import yaml as drake_yaml

    if not isinstance(data, collections.abc.Mapping):
        raise RuntimeError(f"YAML root was a {type(data)} but should have been a dict")
    options = drake_yaml._LoadYamlOptions(allow_yaml_with_no_schema=False,
                                          allow_schema_with_no_yaml=True,
                                          retain_map_defaults=True)
    result = copy.deepcopy(defaults)
    drake_yaml._merge_yaml_dict_into_target(options=options, yaml_dict=data, target=result,
                                            target_schema=type(defaults))
    return result


def schema_fields(kind):
    """{field name: type} of a schema type that `load_typed` merges into field by field: a Python
    dataclass, or one of Drake's config structs, which pydrake binds with a `__fields__` list of
    (name, type); None for any other type."""
    if dataclasses.is_dataclass(kind) and isinstance(kind, type):
        return typing.get_type_hints(kind)
    fields = getattr(kind, "__fields__", None) if isinstance(kind, type) else None
    if isinstance(fields, tuple) and all(hasattr(f, "name") and hasattr(f, "type")
                                         for f in fields):
        return {f.name: f.type for f in fields}
    return None
