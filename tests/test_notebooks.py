"""The campaign notebooks run headless under papermill and stop early on bad parameters."""

from pathlib import Path

import papermill as pm
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_notebook(name, tmp_path, **parameters):
    return pm.execute_notebook(
        str(ROOT / "campaigns" / name),
        str(tmp_path / f"out_{name}"),
        parameters=parameters,
        cwd=str(tmp_path),
        kernel_name="python3",
        progress_bar=False,
    )


def test_mc_notebook_runs_a_small_leakage_campaign(tmp_path):
    run_notebook(
        "mc.ipynb",
        tmp_path,
        fault="leakage",
        n_runs=2,
        workers=1,
        output_folder=str(tmp_path / "results"),
        figures_folder=str(tmp_path / "figures"),
    )
    assert (tmp_path / "results" / "seed2019_nominal" / "leakage.parquet").exists()
    saved = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert saved == ["fig5_20_leakage_parameters.png", "fig5_21_leakage_detection.png"]


def test_mc_notebook_stops_in_its_first_cell_on_an_unknown_fault(tmp_path):
    with pytest.raises(pm.PapermillExecutionError, match="valid values: none, leakage"):
        run_notebook(
            "mc.ipynb", tmp_path, fault="leak", n_runs=2, output_folder=str(tmp_path / "results")
        )
    assert not (tmp_path / "results").exists()


def test_calibrate_notebook_writes_a_calibration(tmp_path):
    out = tmp_path / "cal.json"
    run_notebook("calibrate.ipynb", tmp_path, n_runs=2, workers=1, output=str(out))
    from aocs.calibration import load_calibration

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


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_every_notebook_is_executed_by_some_papermill_test(path):
    """Each notebook's name appears in a test module that runs papermill."""
    runners = [
        p.read_text()
        for p in Path(__file__).parent.glob("test_*.py")
        if "execute_notebook" in p.read_text()
    ]
    assert any(path.name in text for text in runners), f"no papermill test runs {path.name}"
