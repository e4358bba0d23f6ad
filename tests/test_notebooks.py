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
