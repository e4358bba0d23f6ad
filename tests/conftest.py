"""Shared pytest configuration: markers, and hand-made campaign rows."""

import pandas as pd
import pytest


def pytest_configure(config):
    # registered here, not in pyproject.toml, so `-m "not browser"` deselects without warnings
    config.addinivalue_line(
        "markers",
        "browser: drives JupyterLab in headless Chromium (tests/test_browser.py); "
        'deselect with -m "not browser"',
    )


@pytest.fixture
def isolation_rows():
    """Twelve runs counted by hand: which are counted, and where."""
    spec = [  # kind, component, status, detected, isolated_as
        ("leakage", 3, "ok", True, "thrusters"),
        ("loe", 7, "ok", True, "thrusters"),
        ("stuck_open", 1, "ok", True, "rw2_friction"),
        ("stuck_closed", 2, "ok", False, ""),  # missed: not counted
        ("leakage", 5, "failed", True, "thrusters"),  # failed: not counted
        ("rw_friction", 2, "ok", True, "thrusters"),
        ("rw_friction", 2, "ok", True, "rw2_friction"),
        ("rw_friction", 2, "ok", True, "rw2_friction"),
        ("rw_friction", 4, "ok", True, "unknown"),
        ("rw_tachometer", 1, "ok", True, "rw1_tachometer"),
        ("rw_tachometer", 1, "ok", True, "rw1_friction"),
        ("none", pd.NA, "ok", False, ""),  # fault free: not counted
    ]
    return pd.DataFrame(spec, columns=["kind", "component", "status", "detected", "isolated_as"])
