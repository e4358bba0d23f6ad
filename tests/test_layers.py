"""The package's layers: imports run one way, and none hides inside a function.

``core → model → fdi → simulation → montecarlo → plotting → explore/figures/cli``, with the
small utilities (`_version`, `_validate`, `_cache`) under everything. A module may import
from its own layer and the layers below, never from a layer above; no ``aocs`` import is
function-local (optional heavy dependencies such as ipywidgets or dask may be). The graph
is read from the source with :mod:`ast`, so a violation is found without importing.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

import aocs

PACKAGE = Path(aocs.__file__).resolve().parent

#: The layers, lowest first: (name, module prefixes). A module belongs to the layer of
#: its longest matching prefix.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("utilities", ("aocs._version", "aocs._validate", "aocs._cache", "aocs.notebook")),
    ("core", ("aocs.core", "aocs.compiled_kernel")),
    ("model", ("aocs.model", "aocs.thesis")),
    ("fdi", ("aocs.fdi",)),
    ("simulation", ("aocs.simulation", "aocs.recovery")),
    ("montecarlo", ("aocs.montecarlo",)),
    ("plotting", ("aocs.plotting",)),
    (
        "applications",
        (
            "aocs",
            "aocs.__main__",
            "aocs.explore",
            "aocs.figures",
            "aocs.bench",
            "aocs.basilisk_reference",
            "aocs.stage_profile",
            "aocs.cli",
        ),
    ),
)


def module_names(package: Path) -> dict[str, Path]:
    """Every module of the package tree under ``package``: dotted name -> file."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def layer_of(module: str) -> int:
    """Index in :data:`LAYERS` of the layer a module belongs to (KeyError if none)."""
    best, index = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            hit = module == prefix or module.startswith(prefix + ".")
            if hit and len(prefix) > best and (prefix != "aocs" or module == "aocs"):
                best, index = len(prefix), i
    if index is None:
        raise KeyError(f"{module} is in no layer: add it to LAYERS")
    return index


def _imports(tree: ast.Module, module: str, is_package: bool, known: set[str]):
    """(imported aocs module, line, inside a function) for each import of the tree."""
    package = module if is_package else module.rpartition(".")[0]
    local_nodes = {
        id(sub)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        for sub in ast.walk(node)
    }
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            # ``from aocs.x import y`` imports the module aocs.x.y when there is one
            targets = [
                f"{source}.{a.name}" if f"{source}.{a.name}" in known else source
                for a in node.names
            ]
        for target in targets:
            if target == "aocs" or target.startswith("aocs."):
                yield target, node.lineno, id(node) in local_nodes


def layer_violations(package: Path) -> list[str]:
    """Every import against the layers, every function-local aocs import, every cycle."""
    modules = module_names(package)
    known = set(modules)
    problems, graph = [], {}
    for module, path in modules.items():
        try:
            mine = layer_of(module)
        except KeyError as exc:
            problems.append(str(exc.args[0]))
            continue
        tree = ast.parse(path.read_text())
        graph[module] = set()
        for target, line, local in _imports(tree, module, path.name == "__init__.py", known):
            where = f"{path.relative_to(package.parent)}:{line}"
            if local:
                problems.append(f"{where}: function-local import of {target}")
            if target not in known:
                problems.append(f"{where}: {target} is not a module of the package")
                continue
            graph[module].add(target)
            theirs = layer_of(target)
            if theirs > mine:
                problems.append(
                    f"{where}: {module} ({LAYERS[mine][0]}) imports {target} "
                    f"({LAYERS[theirs][0]}), a layer above"
                )
    problems += [f"import cycle: {' -> '.join(c)}" for c in _cycles(graph)]
    return problems


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle through each strongly connected group of modules (depth-first search)."""
    found, state = [], {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt == node:
                continue
            if state.get(nxt) == "open":
                found.append([*stack[stack.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    return found


def test_the_package_keeps_its_layers():
    assert layer_violations(PACKAGE) == []


def test_every_layer_is_populated():
    layers = {layer_of(m) for m in module_names(PACKAGE)}
    assert layers == set(range(len(LAYERS)))


@pytest.fixture()
def package_copy(tmp_path: Path) -> Path:
    copy = tmp_path / "aocs"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__", "data"))
    assert layer_violations(copy) == []
    return copy


def test_a_reversed_import_is_found(package_copy: Path):
    # the kernels reaching up to the simulation: the import the layers forbid
    target = package_copy / "core" / "quaternion.py"
    target.write_text(target.read_text() + "\nfrom aocs.simulation import simulate\n")
    problems = layer_violations(package_copy)
    assert len(problems) >= 1
    assert any(
        "aocs.core.quaternion (core) imports aocs.simulation (simulation), a layer above" in p
        for p in problems
    )


def test_a_reversed_import_between_neighbours_is_found(package_copy: Path):
    # the FDI layer importing the Monte Carlo layer, as redecide once did for case_summary
    target = package_copy / "fdi" / "redecide.py"
    target.write_text(target.read_text() + "\nfrom aocs.montecarlo import metrics\n")
    assert any(
        "aocs.fdi.redecide (fdi) imports aocs.montecarlo.metrics (montecarlo), a layer above" in p
        for p in layer_violations(package_copy)
    )


def test_a_function_local_import_is_found(package_copy: Path):
    target = package_copy / "montecarlo" / "metrics.py"
    target.write_text(
        target.read_text() + "\n\ndef _late():\n    from aocs.model import case\n    return case\n"
    )
    problems = layer_violations(package_copy)
    assert any("function-local import of aocs.model.case" in p for p in problems)


def test_an_import_cycle_within_a_layer_is_found(package_copy: Path):
    target = package_copy / "model" / "case.py"
    target.write_text(target.read_text() + "\nfrom aocs.model import scenario\n")
    problems = layer_violations(package_copy)
    assert any(p.startswith("import cycle:") and "aocs.model.case" in p for p in problems)


def test_a_module_outside_every_layer_is_found(package_copy: Path):
    (package_copy / "extras.py").write_text('"""Nowhere."""\n')
    assert "aocs.extras is in no layer: add it to LAYERS" in layer_violations(package_copy)
