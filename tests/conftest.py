"""Shared pytest configuration: markers."""


def pytest_configure(config):
    # registered here, not in pyproject.toml, so `-m "not browser"` deselects without warnings
    config.addinivalue_line(
        "markers",
        "browser: drives JupyterLab in headless Chromium (tests/test_browser.py); "
        'deselect with -m "not browser"',
    )
