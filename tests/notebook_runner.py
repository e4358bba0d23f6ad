"""Running a notebook under papermill in the tests, as a user's `papermill` call would.

:func:`run_validation_cell` runs only a notebook's first two code cells (the parameters
cell and the validation cell after it), in this process, for the checks of its
parameters without a kernel.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import nbformat
import papermill as pm


def images_shown_twice(nb) -> list[int]:
    """Indices of the code cells that show the same image more than once."""
    twice = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        images = Counter(
            o["data"]["image/png"]
            for o in cell.get("outputs", [])
            if "image/png" in o.get("data", {})
        )
        if any(n > 1 for n in images.values()):
            twice.append(i)
    return twice


def execute(path: Path, tmp_path: Path, out_name: str | None = None, **parameters):
    """Execute ``path`` with ``parameters`` in ``tmp_path``; no figure may show twice."""
    out = tmp_path / (out_name or f"out_{Path(path).name}")
    nb = pm.execute_notebook(
        str(path),
        str(out),
        parameters=parameters,
        cwd=str(tmp_path),
        kernel_name="python3",
        progress_bar=False,
    )
    twice = images_shown_twice(nb)
    assert not twice, f"{Path(path).name}: cells {twice} show a figure twice"
    return nb


def code_sources(path: Path) -> list[str]:
    """The sources of the notebook's code cells, in order."""
    nb = nbformat.read(path, as_version=4)
    return [c.source for c in nb.cells if c.cell_type == "code"]


def parameter_names(path: Path) -> list[str]:
    """The names the notebook's parameters cell (its first code cell) assigns."""
    namespace: dict[str, Any] = {}
    exec(code_sources(path)[0], namespace)
    return [name for name in namespace if name != "__builtins__"]


def run_validation_cell(path: Path, **parameters: Any) -> dict[str, Any]:
    """Run the parameters cell, then ``parameters`` (as papermill injects them), then the
    validation cell (the second code cell), in a fresh namespace; return the namespace.

    Outside a kernel ``refuse_unknown_parameters`` checks nothing, so an unknown name is
    refused here instead.
    """
    params, validation = code_sources(path)[:2]
    namespace: dict[str, Any] = {}
    exec(params, namespace)
    unknown = set(parameters) - set(namespace)
    assert not unknown, f"{Path(path).name} has no parameter(s) {sorted(unknown)}"
    namespace.update(parameters)
    exec(validation, namespace)
    return namespace
