"""AOCS FDI workbench: the thesis' agile spacecraft, its closed loop and its FDI system."""

from aocs.case import StudyCase, load_case

__version__ = "0.1.0"

__all__ = ["StudyCase", "load_case", "__version__"]
