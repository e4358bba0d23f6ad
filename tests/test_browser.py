"""The sample-runs notebook in a real browser, as a user would use it.

JupyterLab runs on localhost from a temporary copy of ``notebooks/``; Debian's Chromium,
headless, driven by the ``playwright`` pip package (its own driver, Chromium from
``/usr/bin/chromium``: no browser download), opens ``sample_runs.ipynb``, runs every cell
from the menu (Run > Run All Cells), moves one threshold slider of the explorer with the
keyboard and waits for the plot to be redrawn. No cell may show an error. The screenshot
is kept at ``test-artifacts/browser/sample_runs.png`` (pass or fail), with the server log
beside it.

Skipped when Chromium or playwright is missing, unless ``AOCS_REQUIRE_BROWSER=1`` (CI's
``.ci/run`` sets it), then it fails. Deselect with ``-m "not browser"``.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import nbformat
import pytest

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
NOTEBOOK = "sample_runs.ipynb"
ARTIFACTS = ROOT / "test-artifacts" / "browser"
CHROMIUM = Path("/usr/bin/chromium")
# Without the background-networking flags Chromium stalls on the closed network.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

# Selectors, JupyterLab 4.6 and ipywidgets 8.1.
# The status bar's kernel item reads "Python 3 (ipykernel) | Idle" once the notebook's
# kernel is connected and idle (the toolbar's execution indicator says "idle" earlier,
# before the kernel exists, so it is not usable as a ready signal).
KERNEL_STATUS = '#jp-main-statusbar span[title^="Change kernel"]'
IDLE = re.compile(r"\| Idle$")
MENU_BAR = "#jp-MainMenu"
OPEN_MENU_ITEM = ".lm-Menu:visible .lm-Menu-item"
LEFT_SIDEBAR_TAB = ".jp-SideBar.jp-mod-left .lm-TabBar-tab.lm-mod-current"
CODE_PROMPT = ".jp-CodeCell .jp-InputPrompt"
EXPLORER = ".aocs-explorer"
PLOT_IMG = ".aocs-explorer .aocs-plot img"  # the figure, a PNG data URL
THRESHOLD_HANDLE = ".aocs-explorer .aocs-threshold .noUi-handle"  # noUiSlider's handle
STATUS = ".aocs-explorer .aocs-status"
# JupyterLab renders an error output as a text output of this mime type, inside cells and
# inside ipywidgets Output widgets alike; stderr stream text (warnings) gets the same
# element, so an error is told apart by IPython's traceback header.
STDERR_OUTPUT = '.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"]'
TRACEBACK = "Traceback (most recent call last)"

# the ipykernel of the Python running the server, i.e. of this environment
KERNELSPEC = {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"}
# Generous: the first numba compile from a cold cache alone takes about 35 s.
KERNEL_TIMEOUT_MS = 120_000
RUN_ALL_TIMEOUT_MS = 240_000
REDRAW_TIMEOUT_MS = 60_000


def _browser_unavailable(reason: str) -> None:
    if os.environ.get("AOCS_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{reason} (AOCS_REQUIRE_BROWSER=1: the browser test must run)")
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Lab:
    """A running JupyterLab: its address, token and the folder it serves."""

    url: str
    token: str
    root: Path

    def api(self, path: str, method: str = "GET"):
        req = urllib.request.Request(
            f"{self.url}/api/{path}",
            method=method,
            headers={"Authorization": f"token {self.token}"},
        )
        with urllib.request.urlopen(req, timeout=5) as resp:
            body = resp.read()
        return json.loads(body) if body else {}


@pytest.fixture(scope="module")
def chromium():
    """Playwright's Chromium browser type, or skip (fail under AOCS_REQUIRE_BROWSER=1)."""
    if not os.access(CHROMIUM, os.X_OK):
        _browser_unavailable(f"{CHROMIUM} is missing (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _browser_unavailable("the playwright package is missing (pip install playwright)")
    with sync_playwright() as p:
        yield p.chromium


@pytest.fixture(scope="module")
def lab(chromium, tmp_path_factory):
    """JupyterLab on a free localhost port serving a copy of notebooks/, shut down after."""
    if not (NOTEBOOKS / NOTEBOOK).exists():
        pytest.fail(f"{NOTEBOOKS / NOTEBOOK} is missing")
    base = tmp_path_factory.mktemp("jupyterlab")
    root = base / "root"
    # a copy, so running the notebook (autosave, figures) never writes into the repo
    shutil.copytree(NOTEBOOKS, root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    # open it with this environment's own kernel, whatever kernel name it was saved with
    nb = nbformat.read(root / NOTEBOOK, as_version=4)
    nb.metadata["kernelspec"] = dict(KERNELSPEC)
    nbformat.write(nb, root / NOTEBOOK)
    # Fresh config, settings, workspace and runtime folders: the user's JupyterLab state
    # must not leak in. No news or update-check notifications (network, toasts).
    settings = base / "settings"
    (settings / "@jupyterlab" / "apputils-extension").mkdir(parents=True)
    (
        settings / "@jupyterlab" / "apputils-extension" / "notification.jupyterlab-settings"
    ).write_text(json.dumps({"fetchNews": "false", "checkForUpdates": False}))
    env = dict(
        os.environ,
        JUPYTER_CONFIG_DIR=str(base / "config"),
        JUPYTERLAB_SETTINGS_DIR=str(settings),
        JUPYTERLAB_WORKSPACES_DIR=str(base / "workspaces"),
        JUPYTER_RUNTIME_DIR=str(base / "runtime"),
    )
    port, token = _free_port(), secrets.token_hex(16)
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    log_path = ARTIFACTS / "jupyterlab.log"
    cmd = [
        sys.executable,
        "-m",
        "jupyter",
        "lab",
        "--no-browser",
        "--allow-root",  # CI runs as root
        f"--port={port}",
        "--ServerApp.ip=127.0.0.1",
        "--ServerApp.port_retries=0",
        f"--IdentityProvider.token={token}",  # ServerApp.token is deprecated
        f"--ServerApp.root_dir={root}",
        "--ServerApp.open_browser=False",
        "--LabApp.news_url=None",
        "--LabApp.check_for_updates_class=jupyterlab.handlers.announcements.NeverCheckForUpdate",
    ]
    with open(log_path, "w") as log:
        # own process group: the kernels it starts can be reaped with it if need be
        proc = subprocess.Popen(
            cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    server = Lab(f"http://127.0.0.1:{port}", token, root)
    try:
        deadline = time.monotonic() + 60
        while True:
            if proc.poll() is not None:
                pytest.fail(f"JupyterLab exited ({proc.returncode}):\n{log_path.read_text()}")
            try:
                server.api("status")
                break
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                if time.monotonic() > deadline:
                    pytest.fail(f"JupyterLab did not answer in 60 s:\n{log_path.read_text()}")
                time.sleep(0.25)
        yield server
    finally:
        try:
            server.api("shutdown", method="POST")  # also shuts its kernels down
            proc.wait(timeout=30)
        except Exception:
            pass
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


@pytest.fixture
def page(chromium, lab, tmp_path):
    """A page of a fresh headless Chromium (new profile); its kernels are shut down after."""
    context = chromium.launch_persistent_context(
        str(tmp_path / "chromium-profile"),
        executable_path=str(CHROMIUM),
        headless=True,
        args=CHROMIUM_ARGS,
        viewport={"width": 1400, "height": 1000},
    )
    context.set_default_timeout(60_000)
    try:
        yield context.pages[0] if context.pages else context.new_page()
    finally:
        context.close()
        for session in lab.api("sessions"):
            lab.api(f"sessions/{session['id']}", method="DELETE")


def _open_and_run_all(page, lab: Lab, name: str) -> None:
    """Open a notebook, wait for its kernel, then Run > Run All Cells from the menu bar."""
    from playwright.sync_api import expect

    # ?reset: start from the default workspace, not from what an earlier test left open
    page.goto(f"{lab.url}/lab/tree/{name}?reset&token={lab.token}")
    expect(page.locator(KERNEL_STATUS)).to_have_text(IDLE, timeout=KERNEL_TIMEOUT_MS)
    page.locator(MENU_BAR).get_by_text("Run", exact=True).click()
    page.locator(OPEN_MENU_ITEM).filter(has=page.get_by_text("Run All Cells", exact=True)).click()


def _error_outputs(page) -> list[str]:
    """Texts of the error tracebacks anywhere in the page, scrolled into view or not."""
    # textContent, not innerText: JupyterLab skips rendering off-screen cells
    # (content-visibility), whose innerText is then empty
    return page.locator(STDERR_OUTPUT).filter(has_text=TRACEBACK).all_text_contents()


def _wait_until_executed(page) -> None:
    """Wait until no code cell is queued or running ("[*]:")."""
    from playwright.sync_api import expect

    expect(page.locator(CODE_PROMPT, has_text="[*]")).to_have_count(0, timeout=RUN_ALL_TIMEOUT_MS)
    expect(page.locator(KERNEL_STATUS)).to_have_text(IDLE, timeout=RUN_ALL_TIMEOUT_MS)


def _save_and_read(page, lab: Lab, name: str) -> nbformat.NotebookNode:
    """File > Save Notebook, then read what JupyterLab wrote."""
    from playwright.sync_api import expect

    before = lab.api(f"contents/{name}?content=0")["last_modified"]
    page.locator(MENU_BAR).get_by_text("File", exact=True).click()
    page.locator(OPEN_MENU_ITEM).filter(has=page.get_by_text("Save Notebook", exact=True)).click()
    expect(page.locator(".lm-TabBar-tab.jp-mod-current.jp-mod-dirty")).to_have_count(0)
    deadline = time.monotonic() + 30
    while lab.api(f"contents/{name}?content=0")["last_modified"] == before:
        assert time.monotonic() < deadline, "the notebook was not saved"
        time.sleep(0.25)
    return nbformat.read(lab.root / name, as_version=4)


def _saved_errors(nb: nbformat.NotebookNode) -> list[str]:
    return [
        f"{out.ename}: {out.evalue}"
        for cell in nb.cells
        for out in cell.get("outputs", [])
        if out.output_type == "error"
    ]


def _screenshot(page, path: Path) -> None:
    """Save a screenshot showing the explorer if there is one; never raises."""
    try:
        if page.locator(EXPLORER).count():
            # more room for the explorer: fold the left sidebar, as a user would
            page.locator(LEFT_SIDEBAR_TAB).click(timeout=5_000)
            page.locator(EXPLORER).scroll_into_view_if_needed(timeout=5_000)
    except Exception as exc:
        print(f"could not bring the explorer into view: {exc}")
    try:
        page.screenshot(path=str(path))
    except Exception as exc:  # keep the test's own failure, not the screenshot's
        print(f"screenshot failed: {exc}")


def test_the_error_check_catches_a_cell_that_raises(lab, page):
    from playwright.sync_api import expect

    # The check must not pass vacuously: a harmless warning (stderr, not an error), a
    # raising cell, and a long cell below so that the error can be scrolled off-screen.
    nb = nbformat.v4.new_notebook(metadata={"kernelspec": dict(KERNELSPEC)})
    nb.cells = [
        nbformat.v4.new_code_cell("import warnings\nwarnings.warn('harmless')"),
        nbformat.v4.new_code_cell("raise RuntimeError('deliberate failure')"),
        nbformat.v4.new_code_cell("\n".join(f"x{i} = {i}" for i in range(300))),
    ]
    nbformat.write(nb, lab.root / "raises.ipynb")
    _open_and_run_all(page, lab, "raises.ipynb")
    error = page.locator(STDERR_OUTPUT).filter(has_text=TRACEBACK)
    error.first.wait_for()
    _wait_until_executed(page)
    page.locator(".jp-Notebook .jp-WindowedPanel-outer").evaluate("e => e.scrollTo(0, 1e6)")
    expect(error).not_to_be_in_viewport()
    errors = _error_outputs(page)
    assert len(errors) == 1 and "RuntimeError: deliberate failure" in errors[0]
    # the warning is stderr text too, but not an error
    assert page.locator(STDERR_OUTPUT).filter(has_text="UserWarning: harmless").count() == 1
    assert _saved_errors(_save_and_read(page, lab, "raises.ipynb")) == [
        "RuntimeError: deliberate failure"
    ]
    (lab.root / "raises.ipynb").unlink()


def test_sample_runs_explorer_redraws_when_a_threshold_slider_moves(lab, page):
    from playwright.sync_api import expect

    try:
        _open_and_run_all(page, lab, NOTEBOOK)
        # the explorer's plot, or the first error if a cell raises before it
        errors = page.locator(STDERR_OUTPUT).filter(has_text=TRACEBACK)
        page.locator(PLOT_IMG).or_(errors).first.wait_for(timeout=RUN_ALL_TIMEOUT_MS)
        _wait_until_executed(page)
        assert _error_outputs(page) == []
        prompts = page.locator(CODE_PROMPT).all_text_contents()
        assert prompts and all(re.fullmatch(r"\[\d+\]:", p) for p in prompts), prompts

        img = page.locator(PLOT_IMG)
        expect(img).to_have_count(1)
        src = img.get_attribute("src")
        assert src.startswith("data:image/png;base64,")
        handle = page.locator(THRESHOLD_HANDLE).first
        value = handle.get_attribute("aria-valuenow")
        handle.scroll_into_view_if_needed()
        handle.focus()
        for _ in range(3):
            handle.press("ArrowRight")
        # the slider moved, the figure was redrawn from the kept run
        expect(handle).not_to_have_attribute("aria-valuenow", value)
        assert float(handle.get_attribute("aria-valuenow")) > float(value)
        page.wait_for_function(
            "([sel, old]) => { const i = document.querySelector(sel); return i && i.src != old; }",
            arg=[PLOT_IMG, src],
            timeout=REDRAW_TIMEOUT_MS,
        )
        _wait_until_executed(page)
        expect(page.locator(PLOT_IMG)).to_have_count(1)
        assert page.locator(PLOT_IMG).get_attribute("src").startswith("data:image/png;base64,")
        assert page.locator(STATUS).text_content().strip()
        assert _error_outputs(page) == []
        assert _saved_errors(_save_and_read(page, lab, NOTEBOOK)) == []
    finally:
        _screenshot(page, ARTIFACTS / "sample_runs.png")


# ---------------------------------------------------------------- the Monte Carlo notebook

CAMPAIGN_EXPLORER = ".aocs-campaign-explorer"
CAMPAIGN_HANDLE = ".aocs-campaign-explorer .aocs-threshold .noUi-handle"
RATES_TABLE = ".aocs-campaign-explorer .aocs-rates table"
OUTPUT_TEXT = ".jp-OutputArea-output"
# tqdm's notebook bar: an ipywidgets HBox holding a progress bar and its text
PROGRESS_BAR = ".jp-OutputArea-output .widget-hprogress"


def _with_parameters(path: Path, **values) -> None:
    """Set values in a notebook's parameters cell, as a user editing it would."""
    nb = nbformat.read(path, as_version=4)
    cell = next(c for c in nb.cells if "parameters" in c.metadata.get("tags", []))
    for name, value in values.items():
        cell.source, n = re.subn(rf"(?m)^{name} = .*$", f"{name} = {value!r}", cell.source)
        assert n == 1, name
    nb.metadata["kernelspec"] = dict(KERNELSPEC)
    nbformat.write(nb, path)


def test_monte_carlo_notebook_on_a_fresh_checkout_reads_the_shipped_study(lab, page, tmp_path):
    """A new user opens the chapter notebook: tables at once, a slider changes the table."""
    from playwright.sync_api import expect

    from aocs.montecarlo import reference_study

    state = reference_study.status()
    if not state.matches:  # it would start the 2100 runs; test_reference_study says why
        pytest.fail(f"the shipped reference study cannot be used: {state.reason}")
    name = "monte_carlo.ipynb"
    # a fresh checkout has no results folder: point the notebook at an empty one
    _with_parameters(lab.root / name, results_folder=str(tmp_path / "no_results"))
    try:
        _open_and_run_all(page, lab, name)
        errors = page.locator(STDERR_OUTPUT).filter(has_text=TRACEBACK)
        page.locator(RATES_TABLE).or_(errors).first.wait_for(timeout=RUN_ALL_TIMEOUT_MS)
        _wait_until_executed(page)
        assert _error_outputs(page) == []
        said = " ".join(page.locator(OUTPUT_TEXT).all_text_contents())
        # both campaigns of the thesis design, and of the robust one for the detectors
        assert said.count("from the shipped reference study") == 4, said[:2000]
        assert "computing" not in said
        assert not (tmp_path / "no_results").exists()  # nothing was run

        table = page.locator(RATES_TABLE)
        before = table.text_content()
        handle = page.locator(CAMPAIGN_HANDLE).nth(1)  # the rate residuals' scale
        value = handle.get_attribute("aria-valuenow")
        handle.scroll_into_view_if_needed()
        handle.focus()
        for _ in range(10):  # a keyboard user: ten presses, one redraw of the last value
            handle.press("ArrowLeft")
        expect(handle).not_to_have_attribute("aria-valuenow", value)
        page.wait_for_function(
            "([sel, old]) => { const t = document.querySelector(sel);"
            " return t && t.textContent != old; }",
            arg=[RATES_TABLE, before],
            timeout=REDRAW_TIMEOUT_MS,
        )
        _wait_until_executed(page)
        assert _error_outputs(page) == []
        assert _saved_errors(_save_and_read(page, lab, name)) == []
    finally:
        _screenshot(page, ARTIFACTS / "monte_carlo.png")


def test_a_campaign_run_from_a_notebook_shows_a_live_progress_bar(lab, page, tmp_path):
    """When runs must be computed, the notebook shows tqdm's bar moving, then complete."""
    name = "progress.ipynb"
    nb = nbformat.v4.new_notebook(metadata={"kernelspec": dict(KERNELSPEC)})
    nb.cells = [
        nbformat.v4.new_code_cell(
            "from aocs.montecarlo import study\n"
            f"rows = study.load_or_run({str(tmp_path / 'results')!r}, seed=7, n_runs=2,"
            " workers=1)\n"
            "len(rows)"
        )
    ]
    nbformat.write(nb, lab.root / name)
    try:
        _open_and_run_all(page, lab, name)
        bar = page.locator(PROGRESS_BAR)
        bar.first.wait_for(timeout=RUN_ALL_TIMEOUT_MS)
        # live: a count between the first and the last run shows while the cell runs
        page.wait_for_function(
            "() => [...document.querySelectorAll('.jp-OutputArea-output')].some("
            "e => /\\b([1-9]|1[0-3])\\/14\\b/.test(e.textContent))",
            timeout=RUN_ALL_TIMEOUT_MS,
        )
        assert page.locator(CODE_PROMPT, has_text="[*]").count() == 1  # still running
        _wait_until_executed(page)
        said = " ".join(page.locator(OUTPUT_TEXT).all_text_contents())
        assert "14/14" in said and "computing 14 runs" in said
        assert _error_outputs(page) == []
    finally:
        _screenshot(page, ARTIFACTS / "progress.png")
        (lab.root / name).unlink(missing_ok=True)
