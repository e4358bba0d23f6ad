"""AOCS FDI workbench: the thesis' agile spacecraft, its closed loop and its FDI system.

>>> import aocs
>>> run = aocs.simulate(seed=1)                                      # doctest: +SKIP
>>> run.to_frame()                                                   # doctest: +SKIP
"""

from aocs._version import __version__
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import FAULT_KINDS, Fault
from aocs.simulation import COLUMNS, RunResult, simulate

__all__ = [
    "COLUMNS",
    "FAULT_KINDS",
    "Fault",
    "RunResult",
    "StudyCase",
    "load_case",
    "simulate",
    "__version__",
]
