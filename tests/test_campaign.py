"""Tests of the Monte Carlo campaign runner (aocs.montecarlo.campaign)."""

from __future__ import annotations

import concurrent.futures as cf
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest

import aocs
from aocs import _cache
from aocs.fdi.calibration import calibration_fingerprint, default_calibration
from aocs.fdi.isolation import RESIDUAL_NAMES
from aocs.montecarlo import campaign, study

pytest.importorskip("aocs.montecarlo.sampling")

SEED = 2019
NAME = campaign.campaign_name(SEED, False)


def _comparable(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=["wall_s"]).reset_index(drop=True)


def assert_same_rows(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(_comparable(a), _comparable(b))


def _file(out_dir: Path, kind: str) -> pd.DataFrame:
    return pd.read_parquet(out_dir / NAME / f"{kind}.parquet")


@pytest.fixture(scope="module")
def ref_all(tmp_path_factory) -> pd.DataFrame:
    """One run of each of the seven cases, in the calling process."""
    out = tmp_path_factory.mktemp("ref_all")
    return campaign.run("all", n_runs=1, workers=1, out_dir=out, progress=False)


@pytest.fixture(scope="module")
def ref_leak(tmp_path_factory) -> tuple[pd.DataFrame, Path]:
    """Four leakage runs straight through, in the calling process."""
    out = tmp_path_factory.mktemp("ref_leak")
    df = campaign.run("leakage", n_runs=4, workers=1, out_dir=out, progress=False)
    return df, out


class Counter:
    """Wrap a callable and count its calls; optionally raise on one of them."""

    def __init__(self, fn, raise_on: int | None = None, exc: BaseException | None = None):
        self.fn, self.calls, self.raise_on, self.exc = fn, 0, raise_on, exc

    def __call__(self, *args, **kwargs):
        self.calls += 1
        if self.raise_on is not None and self.calls == self.raise_on:
            raise self.exc
        return self.fn(*args, **kwargs)


# ----------------------------------------------------------------------------- names, input


def test_campaign_name():
    assert campaign.campaign_name(2019, False) == "seed2019_nominal"
    assert campaign.campaign_name(7, True) == "seed7_uncertain"
    with pytest.raises(ValueError, match=r"seed must be an int >= 0, got -1"):
        campaign.campaign_name(-1, False)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kind": "bogus"}, "allowed: none, leakage, loe, .*rw_tachometer, all"),
        ({"kind": None}, "allowed:"),
        ({"n_runs": 0}, "n_runs must be an int >= 1"),
        ({"n_runs": 2.5}, "n_runs must be an int >= 1"),
        ({"seed": -3}, "seed must be an int >= 0"),
        ({"seed": True}, "seed must be an int >= 0"),
        ({"uncertain": "yes"}, "uncertain must be True or False"),
        ({"scheduler": 8786}, "scheduler must be a dask scheduler address"),
        ({"scheduler": "  "}, "scheduler must be a dask scheduler address"),
        ({"workers": 0}, "workers must be an int >= 1"),
        ({"workers": True}, "workers must be an int >= 1"),
        ({"workers": np.float64(2.0)}, "workers must be an int >= 1"),
        ({"n_runs": True}, "n_runs must be an int >= 1"),
        ({"n_runs": np.True_}, "n_runs must be an int >= 1"),
        ({"seed": np.float64(3.0)}, "seed must be an int >= 0"),
        ({"n_runs": np.int64(0)}, r"n_runs must be an int >= 1, got 0$"),
        ({"progress": 1}, "progress must be True or False"),
        ({"executor": "pool"}, "executor must be a concurrent.futures.Executor"),
        (
            {"executor": cf.ThreadPoolExecutor(1), "scheduler": "tcp://127.0.0.1:1"},
            "either executor or scheduler",
        ),
        ({"calibration": object()}, "calibration must be"),
        ({"case": "case.toml"}, "case must be"),
        ({"extra_calibrations": [object()]}, r"extra_calibrations must hold \(out_dir"),
        ({"extra_calibrations": [("b", object())]}, "extra_calibrations must hold"),
    ],
)
def test_bad_input_raises_before_running(tmp_path, monkeypatch, kwargs, match):
    def fail(*args, **kwargs):  # pragma: no cover - must not be reached
        raise AssertionError("simulate was called")

    monkeypatch.setattr(campaign, "simulate", fail)
    with pytest.raises(ValueError, match=match):
        campaign.run(**{"n_runs": 1, "workers": 1, "out_dir": tmp_path, **kwargs})
    assert not any(tmp_path.iterdir())


def test_numpy_scalars_are_accepted(ref_leak):
    leak, out = ref_leak
    # the stored runs are returned, nothing is computed: the checks and conversions pass
    df = campaign.run(
        "leakage",
        n_runs=np.int64(2),
        uncertain=np.bool_(False),
        seed=np.int64(SEED),
        workers=np.int32(1),
        out_dir=out,
        progress=np.bool_(False),
    )
    assert_same_rows(df, leak.iloc[:2])
    assert campaign.campaign_name(np.uint16(SEED), np.False_) == NAME


def test_load_missing_and_bad_kind(tmp_path):
    with pytest.raises(FileNotFoundError):
        campaign.load(tmp_path)
    with pytest.raises(ValueError, match="allowed: none, leakage"):
        campaign.load(tmp_path, kind="leak")


# ----------------------------------------------------------------------------- rows, files


def test_rows_and_layout(ref_all, ref_leak):
    df = ref_all
    assert list(df["kind"]) == list(aocs.FAULT_KINDS)
    assert (df["status"] == "ok").all() and (df["error"] == "").all()
    assert not df["uncertain"].any()
    for name in RESIDUAL_NAMES:
        for prefix in ("glr_max_before", "glr_max_after", "first_cross_s"):
            assert f"{prefix}_{name}" in df.columns
    for col in (
        "detected",
        "false_alarm",
        "missed",
        "isolated_as",
        "inertia_x_rel_error",
        "pointing_rms_x_arcsec",
        "t_f_s",
        "component",
        "seed_spawn_key",
    ):
        assert col in df.columns
    assert df["fault_type_isolated"].dtype == "boolean"
    assert df["component"].dtype == "Int64"
    # the row is the run of the campaign seed sequence
    run = aocs.simulate(
        aocs.Fault("leakage", **_fault_kwargs(df.iloc[1])),
        seed=np.random.SeedSequence(SEED, spawn_key=(1, 0)),
        record_every=0,
    )
    assert df.iloc[1]["first_alarm_s"] == run.outcome()["first_alarm_s"] or (
        np.isnan(df.iloc[1]["first_alarm_s"]) and np.isnan(run.outcome()["first_alarm_s"])
    )
    np.testing.assert_array_equal(
        df.iloc[1][[f"glr_max_after_{n}" for n in RESIDUAL_NAMES]].to_numpy(float),
        run.fdi.glr_max_after,
    )
    leak, out = ref_leak
    assert list(leak["run_id"]) == [f"leakage-{i:05d}" for i in range(4)]
    assert (out / NAME / "leakage.parquet").is_file()
    assert not (out / NAME / "leakage.parts").exists()
    assert_same_rows(_file(out, "leakage").astype(object), leak.astype(object))
    assert_same_rows(campaign.load(out, kind="leakage"), leak)
    assert_same_rows(campaign.load(out), leak)


def _fault_kwargs(row: pd.Series) -> dict:
    return {
        "component": int(row["component"]),
        "magnitude": row["magnitude"],
        "t_f_s": row["t_f_s"],
    }


def test_fewer_runs_than_stored_returns_requested(ref_leak, monkeypatch):
    leak, out = ref_leak
    monkeypatch.setattr(
        campaign, "simulate", Counter(aocs.simulate, raise_on=1, exc=AssertionError())
    )
    df = campaign.run("leakage", n_runs=2, workers=1, out_dir=out, progress=False)
    assert_same_rows(df, leak.iloc[:2])
    assert len(campaign.load(out, kind="leakage")) == 4


# ----------------------------------------------------------------------------- executors


def test_two_workers_same_rows(ref_all, tmp_path):
    df = campaign.run("all", n_runs=1, workers=2, out_dir=tmp_path, progress=True)
    assert_same_rows(df, ref_all)


def test_dask_cluster_same_rows(ref_all, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        # an executor as given, for two kinds ...
        df = campaign.run(
            "leakage", n_runs=1, executor=client.get_executor(), out_dir=tmp_path, progress=False
        )
        assert_same_rows(df, ref_all[ref_all["kind"] == "leakage"])
        # ... and a scheduler address for all of them (the stored leakage run is kept)
        df = campaign.run(
            "all", n_runs=1, scheduler=cluster.scheduler_address, out_dir=tmp_path, progress=False
        )
    assert_same_rows(df, ref_all)


# ----------------------------------------------------------------------------- resume


def test_resume_grows_to_same_file(ref_leak, tmp_path, monkeypatch):
    leak, out = ref_leak
    counter = Counter(aocs.simulate)
    monkeypatch.setattr(campaign, "simulate", counter)
    campaign.run("leakage", n_runs=2, workers=1, out_dir=tmp_path, progress=False)
    assert counter.calls == 2
    df = campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert counter.calls == 4  # only the two missing runs
    assert_same_rows(df, leak)
    assert_same_rows(_file(tmp_path, "leakage"), _file(out, "leakage"))
    campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert counter.calls == 4  # nothing left to do


def test_interrupt_in_process_keeps_parts(ref_leak, tmp_path, monkeypatch):
    leak, out = ref_leak
    monkeypatch.setattr(
        campaign, "run_one", Counter(campaign.run_one, raise_on=3, exc=KeyboardInterrupt())
    )
    with pytest.raises(KeyboardInterrupt):
        campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    parts = sorted(p.name for p in (tmp_path / NAME / "leakage.parts").iterdir())
    assert parts == ["leakage-00000.json", "leakage-00001.json"]
    assert not (tmp_path / NAME / "leakage.parquet").exists()
    partial = campaign.load(tmp_path, kind="leakage")
    assert_same_rows(partial, leak.iloc[:2])

    monkeypatch.setattr(campaign, "run_one", Counter(campaign.run_one.fn))
    df = campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert campaign.run_one.calls == 2
    assert_same_rows(df, leak)
    assert_same_rows(_file(tmp_path, "leakage"), _file(out, "leakage"))
    assert not (tmp_path / NAME / "leakage.parts").exists()


def test_parts_next_to_consolidated_file_are_merged(ref_leak, tmp_path):
    leak, out = ref_leak
    root = tmp_path / NAME
    # a consolidated file of runs 0-1 and the parts of runs 2-3 (e.g. a crash before the end)
    campaign.run("leakage", n_runs=2, workers=1, out_dir=tmp_path, progress=False)
    (root / "leakage.parts").mkdir()
    for i in (2, 3):
        leak.iloc[[i]].to_parquet(root / "leakage.parts" / f"leakage-{i:05d}.parquet")
    df = campaign.load(tmp_path, kind="leakage")
    assert_same_rows(df, leak)
    df = campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert_same_rows(df, leak)
    assert not (root / "leakage.parts").exists()


def test_interrupt_with_pool_loses_no_finished_run(ref_leak, tmp_path, monkeypatch):
    leak, out = ref_leak
    writer = Counter(campaign._write_part, raise_on=1, exc=KeyboardInterrupt())
    monkeypatch.setattr(campaign, "_write_part", writer)
    with pytest.raises(KeyboardInterrupt):
        campaign.run("leakage", n_runs=4, workers=2, out_dir=tmp_path, progress=False)
    parts = list((tmp_path / NAME / "leakage.parts").glob("*.json"))
    # the interrupted write is lost with its run; runs that finished meanwhile are kept
    assert len(parts) == writer.calls - 1
    monkeypatch.setattr(campaign, "_write_part", writer.fn)
    df = campaign.run("leakage", n_runs=4, workers=2, out_dir=tmp_path, progress=False)
    assert_same_rows(df, leak)


def _same_value(a, b) -> bool:
    """Equal and of one type, NaN equal to NaN and -0.0 told from 0.0 (bit for bit)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return a == b


def test_a_part_file_reads_back_as_its_row_and_as_pandas_would_have_stored_it(
    tmp_path, monkeypatch
):
    # every finished run's row is stored as a JSON part (campaign._write_part); it must
    # read back as the very same dict, for every kind and a failed run, and the rows of a
    # kind must consolidate into the frame that one-row Parquet files written by pandas
    # (the parts of the code before) give
    rows = []
    real = campaign._write_part

    def keep(root, row):
        rows.append(dict(row))
        real(root, row)

    monkeypatch.setattr(campaign, "_write_part", keep)
    campaign.run("all", n_runs=1, workers=1, out_dir=tmp_path / "ok", progress=False)
    campaign.run("leakage", n_runs=2, seed=3, workers=1, out_dir=tmp_path / "ok", progress=False)
    short = aocs.load_case().with_values({"simulation.t_end_s": 10.0})  # the runs fail
    campaign.run("leakage", n_runs=1, workers=1, case=short, out_dir=tmp_path / "failed",
                 progress=False)  # fmt: skip
    monkeypatch.undo()
    assert [r["status"] for r in rows] == ["ok"] * 9 + ["failed"]
    json_root, parquet_root = tmp_path / "json", tmp_path / "parquet"
    for i, row in enumerate(rows):
        # one kind, ten runs: the failed one among the ok ones
        row = {**row, "kind": "leakage", "run_index": i, "run_id": f"leakage-{i:05d}"}
        campaign._write_part(json_root, row)
        (part,) = (json_root / "leakage.parts").glob(f"{row['run_id']}.*")
        assert part.suffix == ".json"
        back = campaign._read_part_row(part, json_root)
        assert list(back) == list(row)
        assert all(_same_value(back[k], v) for k, v in row.items()), row["run_id"]
        folder = parquet_root / "leakage.parts"
        folder.mkdir(parents=True, exist_ok=True)
        pd.DataFrame([row]).to_parquet(folder / f"{row['run_id']}.parquet", index=False)
    ours = campaign._read_kind(json_root, "leakage")
    theirs = campaign._read_kind(parquet_root, "leakage")
    assert len(ours) == 10 and ours["status"].tolist().count("failed") == 1
    pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
    assert list(ours.dtypes) == list(theirs.dtypes)
    # a value of another type (here a numpy scalar) is stored the pandas way
    odd = {**rows[0], "kind": "leakage", "run_id": "leakage-00099", "run_index": 99}
    odd["wall_s"] = np.float32(1.5)
    campaign._write_part(json_root, odd)
    assert (json_root / "leakage.parts" / "leakage-00099.parquet").is_file()
    assert campaign._read_kind(json_root, "leakage")["wall_s"].iloc[-1] == 1.5


def test_extra_calibrations_give_the_rows_of_their_own_campaigns(tmp_path, monkeypatch):
    # the uncertain runs decided with the uncertain-run thresholds beside the nominal ones
    # (what the study does): each campaign's rows are those of a campaign run with its
    # calibration alone, to the bit but for wall_s, from one simulation a run
    case = aocs.load_case()
    other = default_calibration(case, uncertain=True)
    counter = Counter(aocs.simulate)
    monkeypatch.setattr(campaign, "simulate", counter)
    kinds = ["leakage", "none"]
    both = [
        campaign.run(k, n_runs=2, uncertain=True, workers=1, out_dir=tmp_path / "a",
                     progress=False, extra_calibrations=[(tmp_path / "b", other)])
        for k in kinds
    ]  # fmt: skip
    assert counter.calls == 4
    monkeypatch.undo()
    name = campaign.campaign_name(SEED, True)
    for k, rows in zip(kinds, both, strict=True):
        alone = campaign.run(k, n_runs=2, uncertain=True, workers=1, out_dir=tmp_path / "c",
                             progress=False)  # fmt: skip
        assert_same_rows(rows, alone)
        decided = campaign.load(tmp_path / "b", kind=k, seed=SEED, uncertain=True)
        alone = campaign.run(k, n_runs=2, uncertain=True, workers=1, calibration=other,
                             out_dir=tmp_path / "d", progress=False)  # fmt: skip
        assert_same_rows(decided, alone)
        assert set(decided["calibration_fingerprint"]) == {calibration_fingerprint(other)}
        assert not (tmp_path / "b" / name / f"{k}.parts").exists()
    # the thresholds differ, and so do the decisions somewhere
    first = campaign.load(tmp_path / "a", seed=SEED, uncertain=True)
    second = campaign.load(tmp_path / "b", seed=SEED, uncertain=True)
    assert not first["glr_max_after_rate_x"].equals(second["glr_max_after_rate_x"])


def test_extra_calibrations_resume_what_either_campaign_lacks(tmp_path, monkeypatch):
    other = default_calibration(aocs.load_case(), uncertain=True)
    extra = [(tmp_path / "b", other)]
    campaign.run("leakage", n_runs=1, uncertain=True, workers=1, out_dir=tmp_path / "a",
                 progress=False)  # fmt: skip
    counter = Counter(aocs.simulate)
    monkeypatch.setattr(campaign, "simulate", counter)
    rows = campaign.run("leakage", n_runs=2, uncertain=True, workers=1, out_dir=tmp_path / "a",
                        progress=False, extra_calibrations=extra)  # fmt: skip
    assert counter.calls == 2  # run 0 for the second campaign, run 1 for both
    assert len(rows) == 2
    assert len(campaign.load(tmp_path / "b", kind="leakage", seed=SEED, uncertain=True)) == 2
    campaign.run("leakage", n_runs=2, uncertain=True, workers=1, out_dir=tmp_path / "a",
                 progress=False, extra_calibrations=extra)  # fmt: skip
    assert counter.calls == 2  # nothing left
    with pytest.raises(ValueError, match="an out_dir of its own"):
        campaign.run("leakage", n_runs=2, uncertain=True, workers=1, out_dir=tmp_path / "a",
                     progress=False, extra_calibrations=[(tmp_path / "a", other)])  # fmt: skip


# ----------------------------------------------------------------------------- failures


def test_failed_run_is_a_row_and_not_retried(ref_leak, tmp_path, monkeypatch):
    leak, out = ref_leak
    counter = Counter(aocs.simulate, raise_on=2, exc=RuntimeError("boom in the kernel"))
    monkeypatch.setattr(campaign, "simulate", counter)
    df = campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert list(df["status"]) == ["ok", "failed", "ok", "ok"]
    bad = df.iloc[1]
    assert bad["error"].startswith("RuntimeError: boom in the kernel")
    assert bad["run_id"] == "leakage-00001"
    assert bad["t_f_s"] == leak.iloc[1]["t_f_s"] and bad["component"] == leak.iloc[1]["component"]
    assert bad["seed_spawn_key"] == "1,1"
    assert pd.isna(bad["detected"]) and np.isnan(bad["glr_max_after_rate_x"])
    assert_same_rows(df.drop(index=1), leak.drop(index=1))
    assert len(_file(tmp_path, "leakage")) == 4

    # a rerun keeps the failed row ...
    counter.raise_on = None
    campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert counter.calls == 4
    assert list(campaign.load(tmp_path)["status"]) == ["ok", "failed", "ok", "ok"]
    # ... unless asked to retry it
    df = campaign.run(
        "leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False, retry_failed=True
    )
    assert counter.calls == 5
    assert_same_rows(df, leak)
    assert_same_rows(_file(tmp_path, "leakage"), _file(out, "leakage"))


def test_failed_run_in_pool(tmp_path):
    # a case whose fault ranges put t_f after the end: simulate rejects the fault in the
    # worker; every run fails, each is a row with its error
    case = aocs.load_case()
    short = case.with_values({"simulation.t_end_s": 10.0})
    df = campaign.run("leakage", n_runs=2, workers=2, case=short, out_dir=tmp_path, progress=False)
    assert list(df["status"]) == ["failed", "failed"]
    assert all(e.startswith("ValueError") for e in df["error"])
    assert df["t_f_s"].notna().all()


def test_other_case_in_same_dir_is_refused(ref_leak, tmp_path):
    campaign.run("none", n_runs=1, workers=1, out_dir=tmp_path, progress=False)
    other = aocs.load_case().with_values({"wheels.torque_noise_Nm": 0.0})
    with pytest.raises(ValueError, match="another study case"):
        campaign.run("none", n_runs=1, workers=1, case=other, out_dir=tmp_path, progress=False)


def _copy_campaign(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_rows_carry_the_code_fingerprint(ref_leak):
    df, _ = ref_leak
    assert set(df["code_fingerprint"]) == {_cache.code_fingerprint()}
    assert len(_cache.code_fingerprint()) == 16


def test_resuming_after_a_code_change_refuses_to_mix_rows(ref_leak, tmp_path, monkeypatch):
    _, out = ref_leak
    out = _copy_campaign(out, tmp_path / "results")
    before = {p: p.read_bytes() for p in out.rglob("*.parquet")}
    calls = Counter(campaign.simulate)
    monkeypatch.setattr(campaign, "simulate", calls)
    # the installed code is now another one: growing the campaign must not add its rows
    monkeypatch.setattr(campaign, "code_fingerprint", lambda: "0123456789abcdef")
    with pytest.raises(ValueError, match="another code") as refused:
        campaign.run("leakage", n_runs=6, workers=1, out_dir=out, progress=False)
    message = str(refused.value)
    assert _cache.code_fingerprint() in message and "0123456789abcdef" in message
    assert "start afresh with another out_dir" in message
    assert calls.calls == 0
    assert {p: p.read_bytes() for p in out.rglob("*.parquet")} == before


def test_rows_without_a_code_fingerprint_are_not_resumed(ref_leak, tmp_path):
    df, _ = ref_leak
    root = tmp_path / "results" / campaign.campaign_name(2019, False)
    root.mkdir(parents=True)
    # rows as the code before fingerprinting wrote them
    df.drop(columns="code_fingerprint").to_parquet(root / "leakage.parquet")
    with pytest.raises(ValueError, match="made before rows carried a code fingerprint"):
        campaign.run("leakage", n_runs=6, workers=1, out_dir=tmp_path / "results")


# ----------------------------------------------------------------------------- corrupt files


def _truncate(path: Path) -> bytes:
    """Cut a file to half its size (a writer killed mid-write); return what is left."""
    data = path.read_bytes()[: path.stat().st_size // 2]
    path.write_bytes(data)
    return data


def test_corrupt_part_is_quarantined_and_recomputed(ref_leak, tmp_path, monkeypatch):
    leak, out = ref_leak
    root = tmp_path / NAME
    # a campaign killed before its consolidation: the parts of both runs are on disk
    monkeypatch.setattr(campaign, "_consolidate", lambda root, kind: None)
    campaign.run("leakage", n_runs=2, workers=1, out_dir=tmp_path, progress=False)
    monkeypatch.undo()
    part = root / "leakage.parts" / "leakage-00001.json"
    left = _truncate(part)

    counter = Counter(aocs.simulate)
    monkeypatch.setattr(campaign, "simulate", counter)
    with pytest.warns(RuntimeWarning, match="unreadable campaign file") as record:
        df = campaign.run("leakage", n_runs=2, workers=1, out_dir=tmp_path, progress=False)
    assert counter.calls == 1  # only the run of the corrupt part
    assert_same_rows(df, leak.iloc[:2])
    message = str(record[0].message)
    assert str(part) in message and "computed again" in message
    kept = list((root / "quarantine").iterdir())
    assert [p.name.split(".corrupt-")[0] for p in kept] == ["leakage-00001.json"]
    assert kept[0].read_bytes() == left
    assert str(kept[0]) in message
    assert not (root / "leakage.parts").exists()
    assert_same_rows(_file(tmp_path, "leakage").astype(object), leak.iloc[:2].astype(object))


def test_corrupt_consolidated_file_keeps_the_runs_of_parts(ref_leak, tmp_path, monkeypatch):
    leak, out = ref_leak
    root = tmp_path / NAME
    root.mkdir()
    consolidated = root / "leakage.parquet"
    consolidated.write_bytes((out / NAME / "leakage.parquet").read_bytes())  # runs 0-3
    left = _truncate(consolidated)
    (root / "leakage.parts").mkdir()
    leak.iloc[[2]].to_parquet(root / "leakage.parts" / "leakage-00002.parquet")

    # load: the unreadable file is moved aside, the part's run is still there
    with pytest.warns(RuntimeWarning, match="leakage.parquet"):
        partial = campaign.load(tmp_path, kind="leakage")
    assert_same_rows(partial, leak.iloc[[2]])
    (kept,) = (root / "quarantine").iterdir()
    assert kept.name.startswith("leakage.parquet.corrupt-") and kept.read_bytes() == left

    counter = Counter(aocs.simulate)
    monkeypatch.setattr(campaign, "simulate", counter)
    df = campaign.run("leakage", n_runs=4, workers=1, out_dir=tmp_path, progress=False)
    assert counter.calls == 3  # runs 0, 1, 3; run 2 comes from its part
    assert_same_rows(df, leak)
    assert_same_rows(_file(tmp_path, "leakage"), _file(out, "leakage"))


def test_damaged_footer_is_quarantined(ref_leak, tmp_path):
    # a damaged footer is an OSError from pyarrow (no errno), not ArrowInvalid
    leak, out = ref_leak
    parts = tmp_path / NAME / "leakage.parts"
    parts.mkdir(parents=True)
    for i in (0, 1):
        leak.iloc[[i]].to_parquet(parts / f"leakage-{i:05d}.parquet")
    bad = parts / "leakage-00001.parquet"
    data = bytearray(bad.read_bytes())
    data[-30:-10] = b"x" * 20
    bad.write_bytes(bytes(data))
    with pytest.warns(RuntimeWarning, match="leakage-00001.parquet"):
        df = campaign.load(tmp_path, kind="leakage")
    assert_same_rows(df, leak.iloc[[0]])
    assert [p.name for p in parts.iterdir()] == ["leakage-00000.parquet"]
    (kept,) = (tmp_path / NAME / "quarantine").iterdir()
    assert kept.read_bytes() == bytes(data)


def test_unreadable_for_the_system_is_not_quarantined(tmp_path, monkeypatch):
    # a missing file or a permission error is not the file's fault: raised, nothing moved
    root = tmp_path / NAME
    (root / "leakage.parts").mkdir(parents=True)
    part = root / "leakage.parts" / "leakage-00000.parquet"
    part.write_bytes(b"whatever")

    def denied(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(pd, "read_parquet", denied)
    with pytest.raises(PermissionError):
        campaign.load(tmp_path, kind="leakage")
    assert part.read_bytes() == b"whatever" and not (root / "quarantine").exists()


def test_unreadable_json_part_for_the_system_is_not_quarantined(tmp_path, monkeypatch):
    root = tmp_path / NAME
    (root / "leakage.parts").mkdir(parents=True)
    part = root / "leakage.parts" / "leakage-00000.json"
    part.write_text("{}")
    real = Path.read_bytes

    def denied(path):
        if path == part:
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(PermissionError):
        campaign.load(tmp_path, kind="leakage")
    monkeypatch.undo()
    assert part.read_text() == "{}" and not (root / "quarantine").exists()


@pytest.mark.parametrize("text", ['{"run_id": "leakage-00000", "x": 1', "[1, 2]", '{"x": 1}'])
def test_a_json_part_that_is_no_row_is_quarantined(tmp_path, text):
    root = tmp_path / NAME
    (root / "leakage.parts").mkdir(parents=True)
    (root / "leakage.parts" / "leakage-00000.json").write_text(text)
    with pytest.warns(RuntimeWarning, match="leakage-00000.json"):
        with pytest.raises(FileNotFoundError, match="no campaign rows"):
            campaign.load(tmp_path, kind="leakage")
    (kept,) = (root / "quarantine").iterdir()
    assert kept.read_text() == text


# ----------------------------------------------------------------------------- pool workers

# the campaign's pool (campaign._local_pool) with one busy and one idle worker
_POOL_SCRIPT = """
import os, time
from aocs.montecarlo import campaign
pool = campaign._local_pool(2)
busy = pool.submit(time.sleep, 600)
pool.submit(os.getpid).result()  # runs on a second worker, idle afterwards
print("ready", flush=True)
time.sleep(600)
"""


def _running(proc: psutil.Process) -> bool:
    try:
        return proc.status() != psutil.STATUS_ZOMBIE  # a zombie has exited
    except psutil.NoSuchProcess:
        return False


def test_pool_workers_exit_when_the_parent_is_killed():
    parent = subprocess.Popen(
        [sys.executable, "-c", _POOL_SCRIPT], stdout=subprocess.PIPE, text=True
    )
    workers: list[psutil.Process] = []
    try:
        assert parent.stdout.readline().strip() == "ready"
        workers = psutil.Process(parent.pid).children(recursive=True)
        assert len(workers) >= 2
        parent.kill()  # SIGKILL: no cleanup of any kind in the parent
        parent.wait()
        deadline = time.monotonic() + 20  # a bound for a busy machine, not a timing check
        while any(_running(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [w.pid for w in workers if _running(w)]
    finally:
        parent.kill()
        for w in workers:  # only if the test failed: the orphans of this test
            if _running(w):
                w.kill()


def test_worker_init_exits_once_reparented(monkeypatch):
    # the portable fallback: the watcher thread exits when getppid() changes
    exits = []
    ppids = iter([100, 100, 1])
    monkeypatch.setattr(campaign, "_PARENT_POLL_S", 0.0)
    monkeypatch.setattr(campaign.os, "getppid", lambda: next(ppids))

    def fake_exit(code):
        exits.append(code)
        raise SystemExit  # ends the loop

    monkeypatch.setattr(campaign.os, "_exit", fake_exit)
    with pytest.raises(SystemExit):
        campaign._watch_parent(100)
    assert exits == [1]


# ----------------------------------------------------------------------------- command line


def test_help_is_readable(capsys):
    with pytest.raises(SystemExit) as stop:
        study.main(["--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    for option in ("--kind", "--runs", "--uncertain", "--seed", "--workers", "--out"):
        assert option in text
    assert "--study" in text and "--summary-dir" in text
    for markup in (":func:", ":class:", ":data:", "``", ">>>", "doctest"):
        assert markup not in text
    # the examples are kept as written, one command a line
    assert "\n  python -m aocs campaign --kind leakage --runs 150 --out results\n" in text
    assert max(len(line) for line in text.splitlines() if not line.startswith(" ")) <= 80
