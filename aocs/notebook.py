"""Checks shared by the notebooks' parameter cells (papermill and JupyterLab).

papermill only warns about a ``-p name value`` the notebook's parameters cell does not
define, and then runs the notebook with it (a misspelt ``-p n_run 10`` silently runs the
default 150 runs). :func:`refuse_unknown_parameters` makes such a run stop in the
notebook's first cell, naming the parameters it has. :func:`check_figures_folder` keeps
ad-hoc runs from writing over the committed report figures.

Examples
--------
The first lines of a notebook's validation cell::

    from aocs.notebook import check_figures_folder, refuse_unknown_parameters

    refuse_unknown_parameters()
    check_figures_folder(figures_folder)
"""

from __future__ import annotations

import ast
import os
from collections.abc import Iterable
from pathlib import Path

__all__ = ["check_figures_folder", "refuse_unknown_parameters", "REPORT_FIGURES"]

#: The repository's folder of committed report figures (``python -m aocs.figures``).
REPORT_FIGURES = Path(__file__).resolve().parents[1] / "figures"

#: The comment papermill puts first in the cell it injects (papermill.translators).
_INJECTED_HEADER = "# Parameters"


def _assigned_names(source: str) -> list[str]:
    names = []
    for node in ast.parse(source).body:
        targets = node.targets if isinstance(node, ast.Assign) else []
        if isinstance(node, ast.AnnAssign):
            targets = [node.target]
        names += [t.id for t in targets if isinstance(t, ast.Name)]
    return names


def refuse_unknown_parameters(
    known: Iterable[str] | None = None, history: list[str] | None = None
) -> None:
    """Raise if papermill injected a parameter the notebook does not define.

    papermill injects its ``-p`` values as a cell starting with ``# Parameters`` right
    after the notebook's parameters cell. The names assigned there must be among the
    names the parameters cell assigns (or ``known``). Outside papermill (no such cell
    executed) nothing is checked.

    Parameters
    ----------
    known : iterable of str, optional
        The allowed names; by default those assigned in the cell executed just before
        the injected one (the notebook's parameters cell).
    history : list of str, optional
        The sources of the executed cells in order; by default IPython's ``In``.

    Raises
    ------
    ValueError
        Naming the unknown parameter(s) and the notebook's parameters.
    """
    if history is None:
        try:
            from IPython import get_ipython
        except ImportError:  # pragma: no cover - the notebooks always have IPython
            return
        shell = get_ipython()
        if shell is None:
            return
        history = list(shell.user_ns.get("In", []))
    injected = [i for i, src in enumerate(history) if src.lstrip().startswith(_INJECTED_HEADER)]
    if not injected:
        return
    last = injected[-1]
    if known is None:
        if last == 0:
            return
        known = _assigned_names(history[last - 1])
    known = list(known)
    unknown = sorted(set(_assigned_names(history[last])) - set(known))
    if unknown:
        raise ValueError(
            f"unknown parameter{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
            f"this notebook's parameters: {', '.join(known)}"
        )


def check_figures_folder(figures_folder: str | os.PathLike | None) -> None:
    """Refuse a figures folder that is the repository's committed report figures.

    Only ``python -m aocs.figures`` writes there, from the shipped reference study; a
    notebook run saves its figures elsewhere (next to its output notebook, or where
    asked).

    Parameters
    ----------
    figures_folder : str, path or None
        The notebook's ``figures_folder`` parameter (None: figures are not saved).

    Raises
    ------
    ValueError
        For a value that is not None or a path, or that names the report figures folder.
    """
    if figures_folder is None:
        return
    if not isinstance(figures_folder, str | os.PathLike) or not str(figures_folder).strip():
        raise ValueError(f"figures_folder must be None or a folder path, got {figures_folder!r}")
    if Path(figures_folder).expanduser().resolve() == REPORT_FIGURES:
        raise ValueError(
            f"figures_folder {str(figures_folder)!r} is the repository's committed report "
            "figures, which only `python -m aocs.figures` writes (from the shipped reference "
            "study); choose another folder"
        )
