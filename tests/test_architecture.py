"""The package's folders are its layers: every module imports only from its own layer or below,
the module import graph has no cycle, and no import hides inside a function except the named
deferrals (docs/architecture.md). Read from the source by `ast`, not by importing it."""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "drake_hid"

# Bottom to top; the modules at the package's root below every folder.
LAYERS = ["errors", "compiled", "yaml_safety", "validation", "geometry", "hqp", "robot", "tasks", "control",
          "actuators", "sensors", "viz", "sim", "sweep", "cli"]

# Imports deferred on purpose (import cost, not a cycle): module -> modules it may defer.
DEFERRED = {
    # `drake-hid --help` and the argument errors answer before pydrake is imported.
    "drake_hid.cli": None,
}


def _modules():
    modules = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = ast.parse(path.read_text(), filename=str(path))
    return modules


MODULES = _modules()


def _imports(tree):
    """(module imported, is it inside a function) for each drake_hid import of the tree."""
    found = []
    functions = [node for node in ast.walk(tree)
                 if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]
    nested = {id(inner) for function in functions for inner in ast.walk(function)
              if inner is not function}
    for node in ast.walk(tree):
        inside = id(node) in nested
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("drake_hid"):
            for alias in node.names:
                candidate = f"{node.module}.{alias.name}"
                found.append((candidate if candidate in MODULES else node.module, inside))
        elif isinstance(node, ast.Import):
            found.extend((alias.name, inside) for alias in node.names
                         if alias.name.startswith("drake_hid"))
    return found


def _layer(module):
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 else None


def test_every_module_sits_in_a_known_layer():
    unknown = [m for m in MODULES if m != "drake_hid" and m.split(".")[1] not in LAYERS
               and m.split(".")[1] != "models"]
    assert unknown == [], f"modules outside the layers of docs/architecture.md: {unknown}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "drake_hid"))
def test_imports_only_from_its_layer_or_below(module):
    upward = [target for target, _ in _imports(MODULES[module])
              if target != "drake_hid" and _layer(target) > _layer(module)]
    assert upward == [], f"{module} imports from a higher layer: {upward}"


def test_no_import_cycle():
    graph = {m: {t for t, _ in _imports(tree) if t in MODULES and t != m and t != "drake_hid"}
             for m, tree in MODULES.items()}
    # A package's __init__ re-exports its modules; a module importing its own package's
    # __init__ is a cycle through it, so those edges stay in the graph.
    state, cycles = {}, []

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(path[path.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert cycles == [], f"import cycles: {cycles}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_inside_a_function_but_the_named_deferrals(module):
    allowed = DEFERRED.get(module, set())
    inside = [target for target, deferred in _imports(MODULES[module]) if deferred
              and allowed is not None and not any(target == a or target.startswith(a + ".")
                                                  for a in allowed)]
    assert inside == [], f"{module} imports inside a function: {inside}"
