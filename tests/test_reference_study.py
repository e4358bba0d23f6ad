"""The shipped reference study (aocs.montecarlo.reference_study) and its use by load_or_run."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_wheel_limits import one_step_margin

import aocs
from aocs import _cache
from aocs.fdi.calibration import calibration_fingerprint, default_calibration
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo import campaign, reference_study, study
from aocs.montecarlo.metrics import case_summary
from aocs.montecarlo.sampling import row_fault, run_seed

REPO = Path(__file__).resolve().parents[1]
SHIPPED = reference_study.manifest()
needs_shipped = pytest.mark.skipif(SHIPPED is None, reason="no shipped reference study")

# ------------------------------------------------------------------ the code fingerprint

SOURCE = '''"""Module docstring."""

def f(x, y=2):
    """Docstring."""
    # a comment
    return x * y + len(f"{x} and {y}")
'''


def test_code_tokens_ignore_comments_docstrings_and_layout():
    same = (
        '"""Another module docstring,\n\non two paragraphs."""\n\n\n'
        "def f(x,\n      y=2):\n    '''Other docstring.'''\n"
        '    return x * y \\\n        + len(f"{x} and {y}")  # why\n'
    )
    assert _cache._code_tokens(SOURCE) == _cache._code_tokens(same)


@pytest.mark.parametrize(
    "changed",
    [
        SOURCE.replace("y=2", "y=3"),
        SOURCE.replace("x * y", "x * x"),
        SOURCE.replace("and", "or"),  # inside the f-string: a printed value changes
        SOURCE + "\nZ = 1\n",
    ],
)
def test_code_tokens_see_every_code_change(changed):
    assert _cache._code_tokens(SOURCE) != _cache._code_tokens(changed)


def test_code_fingerprint_covers_the_kernels_and_the_row_maker(monkeypatch, tmp_path):
    package = Path(aocs.__file__).resolve().parent
    covered = {
        p.relative_to(package).as_posix()
        for entry in _cache.RESULT_MODULES
        for p in package.glob(entry.partition(":")[0])
    }
    # every module a run's numbers come from
    for module in (
        "core/closed_loop.py",
        "core/wheels.py",
        "simulation.py",
        "fdi/outcome.py",
        "compiled_kernel.py",
    ):
        assert module in covered
    # and a change to the row-making function changes it
    _cache.code_fingerprint.cache_clear()
    before = _cache.code_fingerprint()
    real = _cache._function_source

    def patched(path, name):
        text = real(path, name)
        return text + "\n    x = 1\n" if name == "run_one" else text

    monkeypatch.setattr(_cache, "_function_source", patched)
    _cache.code_fingerprint.cache_clear()
    try:
        assert _cache.code_fingerprint() != before
    finally:
        monkeypatch.undo()
        _cache.code_fingerprint.cache_clear()
    assert _cache.code_fingerprint() == before


# ------------------------------------------------------------------ the shipped rows


@needs_shipped
def test_shipped_rows_were_made_by_the_installed_code():
    state = reference_study.status()
    assert state.matches, (
        f"{state.reason}: run `python -m aocs campaign --study` to refresh the shipped rows "
        "(aocs/data/reference_study), the summaries and the report figures"
    )


def _shipped(uncertain: bool, other_thresholds: bool = False) -> pd.DataFrame:
    root = reference_study.campaign_folder(other_thresholds)
    return campaign.load(root, seed=SHIPPED["seed"], uncertain=uncertain)


@needs_shipped
@pytest.mark.parametrize(
    ("uncertain", "csv"),
    [(False, "summary_no_uncertainty.csv"), (True, "summary_uncertainty.csv")],
)
def test_shipped_rows_summarise_to_the_committed_summary(uncertain, csv):
    rows = _shipped(uncertain)
    assert (rows["status"] == "ok").all()
    counts = rows.groupby("kind")["run_id"].nunique()
    assert all(counts[k] == SHIPPED["n_runs"] for k in FAULT_KINDS)
    # the committed CSV is the summary written with 4 significant digits: write ours so
    ours = pd.read_csv(io.StringIO(case_summary(rows).to_csv(float_format="%.4g")), index_col=0)
    committed = pd.read_csv(REPO / "campaigns" / csv, index_col=0)
    pd.testing.assert_frame_equal(ours, committed, check_dtype=False)


@needs_shipped
def test_shipped_uncertain_threshold_campaign_is_complete():
    rows = _shipped(True, other_thresholds=True)
    counts = rows.groupby("kind")["run_id"].nunique()
    assert all(counts[k] == SHIPPED["n_runs"] for k in FAULT_KINDS)
    cal = default_calibration(aocs.load_case(), uncertain=True)
    assert set(rows["calibration_fingerprint"]) == {calibration_fingerprint(cal)}


OUTCOME = [
    "detectable",
    "false_alarm",
    "detected",
    "missed",
    "detection_time_s",
    "isolated_as",
    "fired",
    "max_wheel_speed_rad_s",
]


@needs_shipped
@pytest.mark.parametrize("uncertain", [False, True])
def test_shipped_rows_are_what_a_fresh_simulation_gives(uncertain):
    # an independent check of the fingerprint: re-simulate one drawn run of every case
    rows = _shipped(uncertain)
    pick = np.random.default_rng(20261214 + uncertain)
    for kind in FAULT_KINDS:
        of_kind = rows[rows["kind"] == kind].reset_index(drop=True)
        row = of_kind.iloc[int(pick.integers(len(of_kind)))]
        seed = run_seed(int(row["campaign_seed"]), kind, int(row["run_index"]))
        result = aocs.simulate(row_fault(row.to_dict(), None), seed=seed, uncertain=uncertain)
        again = {**result.outcome(), "max_wheel_speed_rad_s": result.max_wheel_speed_rad_s}
        for col in OUTCOME:
            stored, fresh = row[col], again[col]
            if isinstance(fresh, float) and np.isnan(fresh):
                assert pd.isna(stored), (kind, col)
            elif isinstance(fresh, float):
                assert stored == pytest.approx(fresh, rel=1e-12), (kind, col)
            else:
                assert (None if pd.isna(stored) else stored) == fresh, (kind, col)


@needs_shipped
def test_shipped_rows_hold_the_wheel_speed_limit():
    # issue 9: the largest wheel speed of every run is recorded and within the limit
    w = aocs.load_case().wheels
    for uncertain in (False, True):
        speeds = _shipped(uncertain)["max_wheel_speed_rad_s"]
        assert speeds.notna().all()
        assert speeds.max() <= w.speed_limit_rad_s + one_step_margin()


# ------------------------------------------------------------------ load_or_run


@needs_shipped
def test_load_or_run_uses_the_shipped_rows_and_says_so(tmp_path, capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("must not run")

    monkeypatch.setattr(campaign, "run", refuse)
    rows = study.load_or_run(tmp_path / "empty", seed=SHIPPED["seed"], n_runs=10)
    line = capsys.readouterr().out.strip()
    assert len(line.splitlines()) == 1 and "shipped reference study" in line
    assert len(rows) == 10 * len(FAULT_KINDS)
    assert set(rows["run_index"]) == set(range(10))


def test_load_or_run_says_what_it_runs_when_the_reference_does_not_match(
    tmp_path, capsys, monkeypatch
):
    calls = []

    def fake_run(kind, **kwargs):
        calls.append((kind, kwargs))
        return pd.DataFrame()

    monkeypatch.setattr(campaign, "run", fake_run)
    monkeypatch.setattr(
        reference_study,
        "status",
        lambda folder=None: reference_study.ReferenceStatus(False, "made with another code", {}),
    )
    study.load_or_run(tmp_path / "empty", seed=7, n_runs=3, workers=1)
    out = capsys.readouterr().out
    assert "computing 21 runs" in out and "made with another code" in out
    assert "min on two cores" in out
    (kind, kwargs) = calls[0]
    assert kind == "all" and kwargs["n_runs"] == 3 and kwargs["progress"] is True


def test_load_or_run_refuses_a_bad_switch(tmp_path):
    with pytest.raises(ValueError, match="reference"):
        study.load_or_run(tmp_path, reference="yes")


def test_write_keeps_rows_with_the_fingerprints_they_were_made_with(tmp_path):
    results = tmp_path / "results"
    (results / "seed5_nominal").mkdir(parents=True)
    pd.DataFrame({"run_id": ["none-00000"], "run_index": [0]}).to_parquet(
        results / "seed5_nominal" / "none.parquet"
    )
    target = tmp_path / "reference"
    taken = reference_study.current_fingerprints()
    reference_study.write(
        results, 5, 1, {"seed5_nominal": 1.0}, command="test", fingerprints=taken, folder=target
    )
    written = reference_study.manifest(target)
    assert written["fingerprints"] == taken and written["seed"] == 5
    assert (target / "seed5_nominal" / "none.parquet").is_file()
    assert reference_study.status(target).matches
    assert reference_study.seconds_per_run_two_cores(target) == pytest.approx(1.0)
    # the code changed while the study ran: the old reference stays
    stale = {**taken, "code": "0" * 16}
    with pytest.raises(RuntimeError, match="code changed while the study ran"):
        reference_study.write(
            results, 5, 1, {"seed5_nominal": 9.0}, command="t", fingerprints=stale, folder=target
        )
    assert reference_study.manifest(target)["campaigns"]["seed5_nominal"]["wall_s"] == 1.0
    # a campaign still in part files is not finished
    (results / "seed5_nominal" / "loe.parts").mkdir()
    for part in ("loe-00001.json", "loe-00002.parquet"):  # a row of any type
        (results / "seed5_nominal" / "loe.parts" / part).write_bytes(b"")
        with pytest.raises(FileNotFoundError, match="no finished, consolidated campaign"):
            reference_study.write(
                results, 5, 1, {"seed5_nominal": 1.0}, command="t", folder=target
            )
        (results / "seed5_nominal" / "loe.parts" / part).unlink()


def test_write_adds_another_designs_campaigns_beside_the_shipped_ones(tmp_path):
    """replace=False (issue 12): the robust design's folders join the thesis' ones."""
    results = tmp_path / "results"
    for name in ("seed5_nominal", "seed5_nominal_robust"):
        (results / name).mkdir(parents=True)
        pd.DataFrame({"run_id": ["none-00000"], "run_index": [0]}).to_parquet(
            results / name / "none.parquet"
        )
    target = tmp_path / "reference"
    taken = reference_study.current_fingerprints()
    reference_study.write(results, 5, 1, {"seed5_nominal": 2.0}, command="a", folder=target)
    reference_study.write(
        results, 5, 1, {"seed5_nominal_robust": 3.0}, command="b", folder=target, replace=False
    )
    written = reference_study.manifest(target)
    assert set(written["campaigns"]) == {"seed5_nominal", "seed5_nominal_robust"}
    assert written["command"] == "a; b" and written["fingerprints"] == taken
    assert (target / "seed5_nominal" / "none.parquet").is_file()
    assert (target / "seed5_nominal_robust" / "none.parquet").is_file()
    # another seed (or code) cannot be added: the whole study must be made again
    with pytest.raises(RuntimeError, match="run the whole study again"):
        reference_study.write(
            results,
            6,
            1,
            {"seed5_nominal_robust": 3.0},
            command="c",
            folder=target,
            replace=False,
        )
    assert reference_study.manifest(target)["command"] == "a; b"


@needs_shipped
@pytest.mark.parametrize(
    ("uncertain", "csv"),
    [(False, "summary_no_uncertainty_robust.csv"), (True, "summary_uncertainty_robust.csv")],
)
def test_shipped_robust_rows_summarise_to_the_committed_summary(uncertain, csv):
    """The robust design's study (issue 12) ships beside the thesis' and its summaries."""
    rows = campaign.load(
        reference_study.REFERENCE_DIR, seed=SHIPPED["seed"], uncertain=uncertain, fdi="robust"
    )
    assert set(rows["fdi_design"]) == {"robust"}
    # a run that raised is a row with its error, counted in the summary's n_failed
    failed = rows[rows["status"] != "ok"]
    assert set(failed["status"]) <= {"failed"} and failed["error"].str.len().gt(0).all()
    print(f"\n[robust, uncertain={uncertain}] failed runs: {failed['run_id'].tolist()}")
    counts = rows.groupby("kind")["run_id"].nunique()
    assert all(counts[k] == SHIPPED["n_runs"] for k in FAULT_KINDS)
    cal = default_calibration(aocs.load_case(), fdi="robust")
    assert set(rows["calibration_fingerprint"]) == {calibration_fingerprint(cal)}
    ours = pd.read_csv(io.StringIO(case_summary(rows).to_csv(float_format="%.4g")), index_col=0)
    committed = pd.read_csv(REPO / "campaigns" / csv, index_col=0)
    pd.testing.assert_frame_equal(ours, committed, check_dtype=False)


@needs_shipped
def test_the_designs_table_is_the_shipped_rows_beside_the_thesis():
    ours = study.designs_summary()
    ours = pd.read_csv(io.StringIO(ours.to_csv(index=False, float_format="%.4g")))
    committed = pd.read_csv(REPO / "campaigns" / "summary_designs.csv")
    pd.testing.assert_frame_equal(ours, committed, check_dtype=False)
    assert set(committed["source"]) == {"thesis", *study.DESIGN_SOURCES}


@needs_shipped
@pytest.mark.parametrize("design", ["thesis", "robust"])
def test_the_committed_detector_and_diagnosis_tables_are_the_shipped_rows(tmp_path, design):
    """summary_detectors*, summary_thruster_diagnosis*, summary_thruster_confusion*,
    summary_wheel_diagnosis* (issues 15, 14)."""
    written = study.write_study_extras(
        reference_study.REFERENCE_DIR, SHIPPED["seed"], design, tmp_path
    )
    assert len(written) == 4
    for path in written:
        ours = pd.read_csv(path)
        committed = pd.read_csv(REPO / "campaigns" / path.name)
        pd.testing.assert_frame_equal(ours, committed, check_dtype=False)


@pytest.mark.parametrize("campaign_label", ["no_uncertainty", "uncertainty"])
def test_the_committed_wald_study_is_sized_by_wald(campaign_label):
    """Issue 15's sized study: 385 runs a case, every rate's 95 % interval within ±5 %."""
    from aocs.montecarlo.sampling import wald_runs

    table = pd.read_csv(REPO / "campaigns" / f"summary_{campaign_label}_wald.csv", index_col=0)
    cases = table.drop(index="average")
    assert (cases["n_runs"] == wald_runs(0.95, 0.05)).all()
    assert (cases["n_failed"] == 0).all()
    for lo in [c for c in table.columns if c.endswith("_pct_lo")]:
        rate, hi = lo[: -len("_lo")], lo[: -len("_lo")] + "_hi"
        rows = cases[cases[rate].notna()]
        assert ((rows[lo] <= rows[rate]) & (rows[rate] <= rows[hi])).all(), rate
        # the Wilson interval of n = 385 is at most ±4.95 % (p = 1/2); fewer runs count for
        # the isolation rates (the detected ones), hence the small allowance
        assert (rows[hi] - rows[lo]).max() <= 2 * 5.5, rate
