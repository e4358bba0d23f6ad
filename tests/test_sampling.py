import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from aocs import FAULT_KINDS, Fault, load_case
from aocs.montecarlo.sampling import (
    CASE_INDEX,
    COLUMNS,
    row_fault,
    run_seed,
    sample_runs,
    wald_runs,
)
from aocs.simulation import run_seeds

CASE = load_case()
N_LARGE = 20_000
SEED = 20190611
ALPHA = 1e-3  # a correct sampler fails one of these tests with probability ~ 1e-3 each

# Table 5.3, written out here as the independent truth (not read from the case)
T_F = (0.0, 7000.0)
RANGES = {
    ("leakage", "magnitude"): (0.0, 0.5),
    ("loe", "magnitude"): (0.0, 0.5),
    ("rw_tachometer", "magnitude"): (1.0, 3.0),
    ("rw_friction", "coulomb_magnitude"): (1.0, 9.0),
    ("rw_friction", "viscous_magnitude"): (1.0, 20.0),
}
COMPONENTS = {
    "leakage": 12,
    "stuck_closed": 12,
    "stuck_open": 12,
    "rw_friction": 4,
    "rw_tachometer": 4,
}
FAULTS = [k for k in FAULT_KINDS if k != "none"]


@pytest.fixture(scope="module")
def large():
    return {kind: sample_runs(kind, N_LARGE, SEED, CASE) for kind in FAULTS}


def test_case_index_is_stable():
    assert CASE_INDEX == {
        "none": 0,
        "leakage": 1,
        "loe": 2,
        "stuck_closed": 3,
        "stuck_open": 4,
        "rw_friction": 5,
        "rw_tachometer": 6,
    }


def test_run_seed_and_children_are_distinct():
    s = run_seed(7, "loe", 12)
    assert s.entropy == 7 and tuple(s.spawn_key) == (2, 12)
    noise, unc = run_seeds(s)
    assert tuple(noise.spawn_key) == (2, 12, 0) and tuple(unc.spawn_key) == (2, 12, 1)
    # the fault parameters use child 2: its stream differs from both simulator children
    fault_ss = np.random.SeedSequence(7, spawn_key=(2, 12, 2))
    states = [ss.generate_state(4).tolist() for ss in (noise, unc, fault_ss)]
    assert len({tuple(x) for x in states}) == 3
    # same arguments, same seed; independent of anything else
    assert run_seed(7, "loe", 12).generate_state(4).tolist() == s.generate_state(4).tolist()
    assert run_seed(7, "loe", 13).generate_state(4).tolist() != s.generate_state(4).tolist()


def test_rows_come_from_spawn_child_2():
    row = sample_runs("rw_friction", 1, 5, CASE, start=3).iloc[0]
    rng = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(5, 3, 2)))
    t_f = 0.0 + 7000.0 * (1.0 - rng.random())
    wheel = int(rng.integers(1, 5))
    m_c = 1.0 + 8.0 * (1.0 - rng.random())
    m_v = 1.0 + 19.0 * (1.0 - rng.random())
    assert row["t_f_s"] == pytest.approx(t_f, rel=1e-15)
    assert row["component"] == wheel
    assert row["coulomb_magnitude"] == pytest.approx(m_c, rel=1e-15)
    assert row["viscous_magnitude"] == pytest.approx(m_v, rel=1e-15)


def test_columns_and_dtypes():
    df = sample_runs("leakage", 5, 1, CASE, start=98)
    assert tuple(df.columns) == COLUMNS
    assert list(df["run_id"]) == [f"leakage-{i:05d}" for i in range(98, 103)]
    assert list(df["run_index"]) == list(range(98, 103))
    assert (df["kind"] == "leakage").all() and (df["campaign_seed"] == 1).all()
    assert str(df["component"].dtype) == "Int64"
    for c in ("magnitude", "coulomb_magnitude", "viscous_magnitude", "t_f_s"):
        assert df[c].dtype == np.float64


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_unused_fields_are_missing(kind):
    df = sample_runs(kind, 50, 3, CASE)
    uses_component = kind in COMPONENTS
    assert df["component"].notna().all() == uses_component
    assert df["component"].isna().all() == (not uses_component)
    for column in ("magnitude", "coulomb_magnitude", "viscous_magnitude"):
        used = (kind, column) in RANGES
        assert df[column].notna().all() if used else df[column].isna().all()
    assert df["t_f_s"].isna().all() == (kind == "none")


def test_t_f_uniform(large):
    for kind, df in large.items():
        t = df["t_f_s"].to_numpy()
        assert np.all((t > T_F[0]) & (t <= T_F[1])), kind
        res = stats.kstest(t, stats.uniform(loc=T_F[0], scale=T_F[1] - T_F[0]).cdf)
        assert res.pvalue > ALPHA, (kind, res)


@pytest.mark.parametrize(("kind", "column"), list(RANGES))
def test_magnitudes_uniform(large, kind, column):
    low, high = RANGES[(kind, column)]
    m = large[kind][column].to_numpy()
    assert np.all(m > low) and np.all(m <= high)
    res = stats.kstest(m, stats.uniform(loc=low, scale=high - low).cdf)
    assert res.pvalue > ALPHA, res


def test_friction_factors_independent(large):
    df = large["rw_friction"]
    r, p = stats.pearsonr(df["coulomb_magnitude"], df["viscous_magnitude"])
    assert p > ALPHA, r


@pytest.mark.parametrize("kind", list(COMPONENTS))
def test_components_uniform(large, kind):
    count = COMPONENTS[kind]
    comp = large[kind]["component"].to_numpy(dtype=int)
    assert comp.min() >= 1 and comp.max() <= count
    observed = np.bincount(comp, minlength=count + 1)[1:]
    assert observed.sum() == N_LARGE and np.all(observed > 0)
    res = stats.chisquare(observed)  # expected: N / count each
    assert res.pvalue > ALPHA, (observed, res)


def test_low_end_excluded_high_end_allowed():
    class FakeRng:
        """A generator whose random() returns the two extremes of [0, 1)."""

        def __init__(self, values):
            self.values = list(values)

        def random(self):
            return self.values.pop(0)

    from aocs.montecarlo.sampling import _uniform_open_low

    top = FakeRng([0.0])  # u = 1 - 0 = 1: the high end itself
    assert _uniform_open_low(top, 1.0, 20.0) == 20.0
    bottom = FakeRng([1.0 - 2.0**-53])  # the largest random(): u = 2^-53, above the low end
    assert _uniform_open_low(bottom, 0.0, 0.5) > 0.0
    assert _uniform_open_low(FakeRng([1.0 - 2.0**-53]), 1.0, 3.0) > 1.0


def test_rows_validate_as_faults():
    for kind in FAULT_KINDS:
        df = sample_runs(kind, 30, 11, CASE)
        for _, row in df.iterrows():
            fault = row_fault(row, case=CASE)
            assert fault.kind == kind
    none = row_fault({"kind": "none"}, case=CASE)
    assert none == Fault()
    row = sample_runs("loe", 1, 2, CASE).iloc[0]
    f = row_fault(row)
    assert f.component is None and f.magnitude == row["magnitude"] and f.t_f_s == row["t_f_s"]
    w = row_fault(sample_runs("rw_tachometer", 1, 2, CASE).iloc[0].to_dict())
    assert isinstance(w.component, int) and 1 <= w.component <= 4


def test_row_fault_rejects_bad_rows():
    with pytest.raises(ValueError, match="allowed"):
        row_fault({"kind": "explosion"})
    with pytest.raises(ValueError):
        row_fault({"kind": "leakage", "component": 13, "magnitude": 0.1, "t_f_s": 5.0}, CASE)
    with pytest.raises(ValueError):
        row_fault({"kind": "loe", "magnitude": 0.0, "t_f_s": 5.0}, CASE)  # low end excluded


def test_same_seed_same_rows():
    for kind in FAULT_KINDS:
        a = sample_runs(kind, 40, 99, CASE)
        b = sample_runs(kind, 40, 99, CASE)
        pd.testing.assert_frame_equal(a, b)


def test_rows_independent_of_n_runs_and_start():
    for kind in FAULT_KINDS:
        first = sample_runs(kind, 100, 4, CASE)
        more = sample_runs(kind, 200, 4, CASE)
        pd.testing.assert_frame_equal(first, more.iloc[:100])
        later = sample_runs(kind, 150, 4, CASE, start=50)
        pd.testing.assert_frame_equal(
            later.reset_index(drop=True), more.iloc[50:].reset_index(drop=True)
        )


def test_different_seeds_and_kinds_differ():
    a = sample_runs("leakage", 50, 1, CASE)
    b = sample_runs("leakage", 50, 2, CASE)
    assert not np.any(a["t_f_s"].to_numpy() == b["t_f_s"].to_numpy())
    assert not np.any(a["magnitude"].to_numpy() == b["magnitude"].to_numpy())
    # the same run index of two cases gets its own stream too
    c = sample_runs("loe", 50, 1, CASE)
    assert not np.any(a["t_f_s"].to_numpy() == c["t_f_s"].to_numpy())


def test_wald_runs():
    assert wald_runs(0.95, 0.005) == 38416  # 3.2.1
    assert wald_runs(0.95, 0.05) == 385  # 3.2.1
    assert wald_runs() == 385
    # closed form with an explicit quantile
    z = stats.norm.ppf(0.995)
    assert wald_runs(0.99, 0.01, z=z) == math.ceil(z * z * 0.25 / 0.01**2)
    assert wald_runs(0.95, 0.05, p=0.1) == math.ceil(1.96**2 * 0.09 / 0.0025)
    # p = 0.5 maximises N
    assert all(wald_runs(0.95, 0.02, p=p) <= wald_runs(0.95, 0.02) for p in (0.1, 0.3, 0.7))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"confidence": 1.0},
        {"confidence": 0.0},
        {"half_width": 0.0},
        {"half_width": -0.1},
        {"p": 0.0},
        {"p": 1.0},
        {"z": -1.0},
    ],
)
def test_wald_runs_bad_input(kwargs):
    with pytest.raises(ValueError):
        wald_runs(**kwargs)


def test_bad_input_errors():
    with pytest.raises(ValueError, match="allowed: none, leakage, loe"):
        sample_runs("explosion", 10, 1, CASE)
    with pytest.raises(ValueError, match="n_runs"):
        sample_runs("loe", 0, 1, CASE)
    with pytest.raises(ValueError, match="n_runs"):
        sample_runs("loe", -3, 1, CASE)
    with pytest.raises(ValueError, match="n_runs"):
        sample_runs("loe", 2.5, 1, CASE)
    with pytest.raises(ValueError, match="campaign_seed"):
        sample_runs("loe", 10, -1, CASE)
    with pytest.raises(ValueError, match="start"):
        sample_runs("loe", 10, 1, CASE, start=-1)
    with pytest.raises(ValueError, match="allowed"):
        run_seed(1, "explosion", 0)
    with pytest.raises(ValueError, match="run_index"):
        run_seed(1, "loe", -1)


# ------------------------------------------------- the study sized by Wald (issue 15)


@pytest.mark.parametrize(
    "confidence, half_width",
    [(0.95, 0.05), (0.99, 0.05), (0.9, 0.02), (0.95, 0.01)],
)
def test_runs_wald_is_the_closed_form_of_3_24(confidence, half_width):
    """``--runs wald`` = ceil(z² p (1 - p) / Δ²) at p = 0.5, z the two-decimal quantile."""
    from scipy import stats

    from aocs.montecarlo.study import runs_per_case

    z = round(float(stats.norm.ppf(0.5 + confidence / 2.0)), 2)
    expected = math.ceil(round(z * z * 0.25 / half_width**2, 6))
    assert runs_per_case("wald", confidence, half_width) == expected
    assert runs_per_case(7) == 7


def test_runs_wald_for_5_percent_at_95_percent_is_385():
    from aocs.montecarlo.study import runs_per_case

    assert runs_per_case("wald") == 385  # 1.96² · 0.25 / 0.05² = 384.16


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--runs", "wold"], "positive run count or 'wald'"),
        (["--runs", "0"], "positive run count or 'wald'"),
        (["--runs", "wald", "--confidence", "1.5"], "confidence"),
        (["--runs", "wald", "--half-width", "0"], "half_width"),
        (["--runs", "10", "--confidence", "0.9"], "only with --runs wald"),
    ],
)
def test_bad_runs_options_are_refused_before_anything_runs(argv, message, capsys, tmp_path):
    from aocs.montecarlo.study import main

    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out", str(tmp_path / "r")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
