"""The package's layout is its architecture: layers that import downwards only, no import cycle (imports
inside functions and under TYPE_CHECKING count), no module over 400 lines, a short top level.

The layers, from the ground up, are those of docs/architecture.md.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "nnac"
#: The subpackages from the ground up; "" is the top level's shared modules (errors, checks, kernels).
LAYERS = ["", "trajectories", "model", "tasks", "control", "sim", "output", "viewer", "setup",
          "sweep", "app"]  # fmt: skip
MAX_LINES = 400
MAX_TOP_LEVEL_MODULES = 12


def _modules() -> dict[str, Path]:
    modules = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = path
    return modules


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Every nnac module that ``name`` imports, wherever the import statement stands."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            for alias in node.names:
                submodule = f"{module}.{alias.name}"
                found.add(submodule if submodule in modules else module)
    return {target for target in found if target in modules and target != name}


def import_graph() -> dict[str, set[str]]:
    """Module name -> the nnac modules it imports (the package's face, ``nnac``, left out)."""
    modules = _modules()
    return {
        name: _imports(name, path, modules) - {"nnac"}
        for name, path in modules.items()
        if name != "nnac"
    }


def layer_of(module: str) -> str:
    """The subpackage a module belongs to, or "" for a module at the top level."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else ""


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules (first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return [*stack[stack.index(target) :], target]
            if target not in state:
                cycle = visit(target)
                if cycle:
                    return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import from a lower layer into a higher one, as 'module -> module'."""
    rank = {layer: index for index, layer in enumerate(LAYERS)}
    return [
        f"{module} -> {target}"
        for module, targets in sorted(graph.items())
        for target in sorted(targets)
        if rank[layer_of(target)] > rank[layer_of(module)]
    ]


def test_every_subpackage_has_a_layer():
    packages = {path.parent.name for path in PACKAGE.glob("*/__init__.py")}
    assert packages - {"_robots"} <= set(LAYERS)


def test_no_import_cycle():
    assert find_cycle(import_graph()) is None


def test_layers_import_downwards_only():
    assert upward_imports(import_graph()) == []


def test_the_checks_see_a_cycle_and_an_upward_import():
    graph = {
        "nnac.model.robot": {"nnac.tasks.cartesian"},
        "nnac.tasks.cartesian": {"nnac.model.robot"},
    }
    assert find_cycle(graph) == ["nnac.model.robot", "nnac.tasks.cartesian", "nnac.model.robot"]
    assert upward_imports(graph) == ["nnac.model.robot -> nnac.tasks.cartesian"]


def test_an_import_inside_a_function_counts(tmp_path):
    source = tmp_path / "nnac" / "model" / "thing.py"
    source.parent.mkdir(parents=True)
    source.write_text("def f():\n    from nnac.app import cli\n")
    modules = {"nnac.model.thing": source, "nnac.app.cli": source, "nnac.app": source}
    assert _imports("nnac.model.thing", source, modules) == {"nnac.app.cli"}


@pytest.mark.parametrize("name", sorted(_modules()))
def test_no_module_over_400_lines(name):
    lines = len(_modules()[name].read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{name}: {lines} lines"


def test_a_short_top_level():
    top = [path.name for path in PACKAGE.glob("*.py") if path.name != "__init__.py"]
    assert len(top) <= MAX_TOP_LEVEL_MODULES, top
