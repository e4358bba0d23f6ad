"""The campaign notebooks run headless under papermill and stop early on bad parameters."""

from pathlib import Path

import papermill as pm
import pytest
from notebook_runner import execute

ROOT = Path(__file__).resolve().parents[1]


def run_notebook(name, tmp_path, **parameters):
    return execute(ROOT / "campaigns" / name, tmp_path, **parameters)


def test_mc_notebook_runs_a_small_leakage_campaign(tmp_path):
    nb = run_notebook(
        "mc.ipynb",
        tmp_path,
        fault="leakage",
        n_runs=2,
        workers=1,
        output_folder=str(tmp_path / "results"),
    )
    assert (tmp_path / "results" / "seed2019_nominal" / "leakage.parquet").exists()
    # the default figures folder is relative to the working directory, not figures/
    saved = sorted(p.name for p in (tmp_path / "mc_figures").glob("*.png"))
    assert saved == ["fig5_20_leakage_parameters.png", "fig5_21_leakage_detection.png"]
    images = [
        o["data"]["image/png"]
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if "image/png" in o.get("data", {})
    ]
    assert len(images) == 2  # each figure shown once (run_notebook checks for repeats)


def test_mc_notebook_stops_in_its_first_cell_on_an_unknown_fault(tmp_path):
    with pytest.raises(pm.PapermillExecutionError, match="valid values: none, leakage"):
        run_notebook(
            "mc.ipynb", tmp_path, fault="leak", n_runs=2, output_folder=str(tmp_path / "results")
        )
    assert not (tmp_path / "results").exists()


def test_calibrate_notebook_writes_a_calibration(tmp_path):
    out = tmp_path / "cal.json"
    run_notebook("calibrate.ipynb", tmp_path, n_runs=2, workers=1, output=str(out))
    from aocs.fdi.calibration import load_calibration

    cal = load_calibration(out)
    assert cal.provenance["n_runs"] == 2


NOTEBOOKS = sorted([*ROOT.glob("notebooks/*.ipynb"), *ROOT.glob("campaigns/*.ipynb")])


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_notebook_is_committed_stripped_with_a_parameters_cell(path):
    import nbformat

    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "outputs not stripped"
    assert "parameters" in code[0].metadata.get("tags", []), "first code cell is not tagged"
    # stripped as nbstripout strips (the git filter of the README): it changes nothing
    import subprocess
    import sys

    nbstripout = Path(sys.executable).with_name("nbstripout")
    stripped = subprocess.run(
        [str(nbstripout), "-t", str(path)], check=True, capture_output=True, text=True
    ).stdout
    assert stripped.strip() == path.read_text().strip(), "not as nbstripout strips it"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_notebook_is_executed_by_some_papermill_test(path):
    """Each notebook's name appears in a test module that runs papermill."""
    runners = [
        p.read_text()
        for p in Path(__file__).parent.glob("test_*.py")
        if "execute_notebook" in p.read_text() or "from notebook_runner import" in p.read_text()
    ]
    assert any(path.name in text for text in runners), f"no papermill test runs {path.name}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_notebook_refuses_an_unknown_parameter_in_its_first_cell(path, tmp_path):
    import nbformat

    nb = nbformat.read(path, as_version=4)
    params = [c for c in nb.cells if c.cell_type == "code"][0].source
    first = params.split("=")[0].strip()
    with pytest.raises(pm.PapermillExecutionError) as err:
        pm.execute_notebook(
            str(path),
            str(tmp_path / "out.ipynb"),
            parameters={"not_a_parameter": 1},
            cwd=str(tmp_path),
            kernel_name="python3",
            progress_bar=False,
        )
    message = str(err.value)
    assert "unknown parameter not_a_parameter" in message
    assert f"this notebook's parameters: {first}" in message
    # it stopped in the validation cell: nothing after it ran
    out = nbformat.read(tmp_path / "out.ipynb", as_version=4)
    ran = [c for c in out.cells if c.cell_type == "code" and c.execution_count]
    assert len(ran) == 3  # parameters, injected parameters, validation


def test_unknown_parameter_check_reads_the_injected_cell():
    from aocs.notebook import refuse_unknown_parameters

    params = 'fault = "leakage"  # kind\nn_runs = 150\nx: int = 1\n'
    refuse_unknown_parameters(history=["", params, "# Parameters\nn_runs = 2\n"])
    refuse_unknown_parameters(history=["", params, "n_run = 2\n"])  # not papermill's cell
    refuse_unknown_parameters(history=["", params])  # JupyterLab: nothing injected
    with pytest.raises(ValueError, match="unknown parameter n_run; .* fault, n_runs, x"):
        refuse_unknown_parameters(history=["", params, "# Parameters\nn_run = 2\n"])
    with pytest.raises(ValueError, match="unknown parameters a, b"):
        refuse_unknown_parameters(["fault"], ["# Parameters\nb = 1\na = 2\nfault = 3\n"])


def test_figures_folder_is_never_the_committed_report_figures(tmp_path):
    from aocs.notebook import REPORT_FIGURES, check_figures_folder

    assert REPORT_FIGURES == ROOT / "figures" and (REPORT_FIGURES / "README.md").is_file()
    check_figures_folder(None)
    check_figures_folder(tmp_path / "figs")
    for bad in (str(ROOT / "figures"), str(ROOT / "notebooks" / ".." / "figures")):
        with pytest.raises(ValueError, match="committed report figures"):
            check_figures_folder(bad)
    with pytest.raises(ValueError, match="None or a folder path"):
        check_figures_folder(3)


def test_running_a_notebook_in_place_leaves_git_clean_with_nbstripout(tmp_path):
    # README: `nbstripout --install` once; outputs written into a tracked notebook are
    # then stripped by git's clean filter, so the notebook does not show as modified
    import shutil
    import subprocess
    import sys

    import nbformat

    def git(*args):
        return subprocess.run(
            ["git", *args], cwd=tmp_path, check=True, capture_output=True, text=True
        ).stdout

    git("init", "-q")
    git("config", "user.email", "ci@example.invalid")
    git("config", "user.name", "ci")
    shutil.copy(ROOT / "campaigns" / "calibrate.ipynb", tmp_path / "nb.ipynb")
    git("add", "nb.ipynb")
    git("commit", "-qm", "stripped notebook")
    nbstripout = Path(sys.executable).with_name("nbstripout")
    subprocess.run([str(nbstripout), "--install"], cwd=tmp_path, check=True)
    nb = nbformat.read(tmp_path / "nb.ipynb", as_version=4)
    cell = [c for c in nb.cells if c.cell_type == "code"][0]
    cell.execution_count = 1
    cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text="ran\n")]
    nbformat.write(nb, tmp_path / "nb.ipynb")
    assert (
        "outputs" in (tmp_path / "nb.ipynb").read_text()
        and "ran" in (tmp_path / "nb.ipynb").read_text()
    )
    # nothing to see and nothing to commit (git status may list the file until it is
    # added, since its size changed: git add then stages nothing)
    assert git("diff") == ""
    git("add", "nb.ipynb")
    assert git("status", "--porcelain") == ""
