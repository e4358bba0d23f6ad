"""Running a notebook under papermill in the tests, as a user's `papermill` call would."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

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
