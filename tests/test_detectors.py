"""The detectors beside the windowed GLR (issue 15): the two-sided CUSUM and the group GLR.

Each against an independent truth: the CUSUM's unwound closed form and Siegmund's
average-run-length approximation, the group GLR against a direct solve and the χ²
distribution (scipy), the scale crossings against a brute-force search, and both as the
closed-loop kernel runs them against numpy on a recorded run's residuals.
"""

import numpy as np
import pytest
from numba import njit
from scipy import stats

from aocs.core.cusum import cusum_update
from aocs.core.dimensions import N_RESIDUALS, RESIDUAL_GROUP_STARTS
from aocs.core.glr import glr_statistic, group_glr_update, record_scale_crossings
from aocs.fdi.calibration import Calibration, default_calibration, group_information
from aocs.fdi.isolation import RESIDUAL_GROUPS


@njit(cache=True)
def _cusum_trace(r, mu, sigma, drift):
    n_steps, n = r.shape
    upper = np.zeros(n)
    lower = np.zeros(n)
    c = np.empty(n)
    out = np.empty((n_steps, n))
    for k in range(n_steps):
        cusum_update(upper, lower, r[k], mu, sigma, drift, c)
        out[k] = c
    return out


def cusum_closed_form(r, mu, sigma, drift):
    """S⁺(k) = Σ_{j<=k}(z_j - ν) - min(0, min_{m<=k} Σ_{j<=m}(z_j - ν)), and S⁻ likewise."""
    z = (r - mu) / sigma
    sides = []
    for y in (z - drift, -z - drift):
        s = np.cumsum(y, axis=0)
        sides.append(s - np.minimum(np.minimum.accumulate(s, axis=0), 0.0))
    return np.maximum(*sides)


def test_cusum_equals_its_unwound_closed_form():
    rng = np.random.default_rng(15)
    n = 5
    mu = rng.normal(size=n)
    sigma = rng.uniform(0.5, 2.0, n)
    r = mu + sigma * rng.normal(size=(4000, n))
    r[2000:, 1] += 1.5 * sigma[1]  # a mean change upwards ...
    r[1000:, 3] -= 0.8 * sigma[3]  # ... and downwards
    got = _cusum_trace(r, mu, sigma, 0.5)
    np.testing.assert_allclose(got, cusum_closed_form(r, mu, sigma, 0.5), rtol=1e-9, atol=1e-9)
    # a change in either direction drives the statistic up
    assert got[2100:, 1].min() > 50.0 and got[1100:, 3].min() > 20.0


@njit(cache=True)
def _run_lengths(z, drift, h):
    n_seq, n_max = z.shape
    out = np.full(n_seq, -1)
    upper = np.zeros(1)
    lower = np.zeros(1)
    c = np.zeros(1)
    zero = np.zeros(1)
    one = np.ones(1)
    r = np.empty(1)
    for s in range(n_seq):
        upper[0] = 0.0
        lower[0] = 0.0
        for k in range(n_max):
            r[0] = z[s, k]
            cusum_update(upper, lower, r, zero, one, drift, c)
            if c[0] >= h:
                out[s] = k + 1
                break
    return out


def siegmund_arl(shift, drift, h):
    """Siegmund's one-sided CUSUM average run length for N(shift, 1) samples."""
    delta = shift - drift
    b = h + 1.166
    if abs(delta) < 1e-12:
        return b * b
    return (np.exp(-2.0 * delta * b) + 2.0 * delta * b - 1.0) / (2.0 * delta * delta)


@pytest.mark.parametrize("shift", [0.0, 1.0])
def test_cusum_average_run_length_matches_siegmund(shift):
    # k = 0.5, h = 4: in control the two-sided ARL is half the one-sided (168 in
    # Montgomery's table), one σ out of control the upper side alone (8.4)
    drift, h = 0.5, 4.0
    n_seq = 4000
    z = np.random.default_rng(1954).normal(shift, 1.0, size=(n_seq, 3000))
    lengths = _run_lengths(z, drift, h)
    assert np.all(lengths > 0)
    if shift == 0.0:
        expected = 1.0 / (2.0 / siegmund_arl(0.0, drift, h))
    else:
        expected = 1.0 / (
            1.0 / siegmund_arl(shift, drift, h) + 1.0 / siegmund_arl(-shift, drift, h)
        )
    mean = lengths.mean()
    se = lengths.std(ddof=1) / np.sqrt(n_seq)
    # Siegmund's approximation is good to about 1 % here; 3 standard errors of the mean
    assert abs(mean - expected) < 3.0 * se + 0.01 * expected, (mean, expected, se)


def _random_covariance(rng, d):
    a = rng.normal(size=(d, d))
    return a @ a.T + d * np.eye(d)


def test_group_glr_equals_the_direct_solve_and_sums_the_glrs_for_diagonal_c():
    rng = np.random.default_rng(7)
    cov = np.zeros((N_RESIDUALS, N_RESIDUALS))
    for idx in RESIDUAL_GROUPS.values():
        sl = slice(idx[0], idx[-1] + 1)
        cov[sl, sl] = _random_covariance(rng, len(idx))
    info = group_information(cov)
    sums = rng.normal(size=N_RESIDUALS) * 10.0
    length = 100
    included = np.ones(N_RESIDUALS, dtype=bool)
    included[14] = False  # a held friction test counts with S = 0
    out = np.empty(len(RESIDUAL_GROUPS))
    group_glr_update(sums, info, np.array(RESIDUAL_GROUP_STARTS), included, length, out)
    for j, idx in enumerate(RESIDUAL_GROUPS.values()):
        s = np.where(included[list(idx)], sums[list(idx)], 0.0)
        c = cov[np.ix_(idx, idx)]
        assert out[j] == pytest.approx(s @ np.linalg.solve(c, s) / (2 * length), rel=1e-10)
    # a diagonal covariance: the group GLR is the sum of the group's GLRs (4.36)
    sigma = rng.uniform(0.5, 2.0, N_RESIDUALS)
    group_glr_update(
        sums,
        group_information(np.diag(sigma**2)),
        np.array(RESIDUAL_GROUP_STARTS),
        np.ones(N_RESIDUALS, dtype=bool),
        length,
        out,
    )
    for j, idx in enumerate(RESIDUAL_GROUPS.values()):
        expected = sum(glr_statistic(sums[i], sigma[i], length) for i in idx)
        assert out[j] == pytest.approx(expected, rel=1e-12)


def test_group_glr_of_white_gaussian_windows_is_half_chi_square():
    # full windows of N(0, C) vectors: 2 g_G ~ χ²(d) for each group's dimension d
    rng = np.random.default_rng(2019)
    length, n_windows = 50, 3000
    cov = np.zeros((N_RESIDUALS, N_RESIDUALS))
    for idx in RESIDUAL_GROUPS.values():
        sl = slice(idx[0], idx[-1] + 1)
        cov[sl, sl] = _random_covariance(rng, len(idx))
    info = group_information(cov)
    chol = np.linalg.cholesky(cov + 1e-300 * np.eye(N_RESIDUALS))
    samples = rng.normal(size=(n_windows, length, N_RESIDUALS)) @ chol.T
    sums = samples.sum(axis=1)
    out = np.empty(len(RESIDUAL_GROUPS))
    g = np.empty((n_windows, len(RESIDUAL_GROUPS)))
    starts = np.array(RESIDUAL_GROUP_STARTS)
    every = np.ones(N_RESIDUALS, dtype=bool)
    for w in range(n_windows):
        group_glr_update(sums[w], info, starts, every, length, out)
        g[w] = out
    for j, idx in enumerate(RESIDUAL_GROUPS.values()):
        p = stats.kstest(2.0 * g[:, j], stats.chi2(len(idx)).cdf).pvalue
        assert p > 1e-3, (j, p)


def test_group_information_inverts_each_block_and_refuses_an_indefinite_one():
    rng = np.random.default_rng(3)
    cov = np.zeros((N_RESIDUALS, N_RESIDUALS))
    for idx in RESIDUAL_GROUPS.values():
        sl = slice(idx[0], idx[-1] + 1)
        cov[sl, sl] = _random_covariance(rng, len(idx))
    cov[0, 10] = cov[10, 0] = 5.0  # across groups: never read
    info = group_information(cov)
    for idx in RESIDUAL_GROUPS.values():
        sl = slice(idx[0], idx[-1] + 1)
        np.testing.assert_allclose(info[sl, sl] @ cov[sl, sl], np.eye(len(idx)), atol=1e-10)
    assert info[0, 10] == 0.0
    bad = cov.copy()
    bad[6, 6] = -1.0
    with pytest.raises(ValueError, match="group 1 is not positive definite"):
        group_information(bad)


def test_scale_crossings_equal_a_brute_force_search():
    rng = np.random.default_rng(11)
    scales = np.array([0.5, 1.0, 2.0, 4.0])
    thresholds = rng.uniform(1.0, 3.0, 6)
    stat = np.abs(np.cumsum(rng.normal(size=(500, 6)), axis=0))
    crossings = np.full((4, 6), -1)
    next_scale = np.zeros(6, dtype=np.int64)
    for k in range(500):
        record_scale_crossings(stat[k], thresholds, scales, k, next_scale, crossings)
    for j, s in enumerate(scales):
        for i in range(6):
            hit = np.nonzero(stat[:, i] >= s * thresholds[i])[0]
            assert crossings[j, i] == (hit[0] if hit.size else -1)


def test_calibration_refuses_bad_detector_values():
    cal = default_calibration(__import__("aocs").load_case())
    base = (cal.mu, cal.sigma, cal.thresholds, {})
    with pytest.raises(ValueError, match="cusum_drift must be a finite number >= 0"):
        Calibration(*base, cusum_drift=-0.1)
    with pytest.raises(ValueError, match="come together"):
        Calibration(*base, cusum_thresholds=np.ones(N_RESIDUALS))
    with pytest.raises(ValueError, match="cusum_thresholds must be finite numbers of shape"):
        Calibration(
            *base,
            cusum_thresholds=np.ones(3),
            residual_covariance=np.eye(N_RESIDUALS),
            group_thresholds=np.ones(4),
        )
    with pytest.raises(ValueError, match="must be positive"):
        Calibration(
            *base,
            cusum_thresholds=np.ones(N_RESIDUALS),
            residual_covariance=np.eye(N_RESIDUALS),
            group_thresholds=-np.ones(4),
        )
    uncal = Calibration(*base)
    assert not uncal.detectors_calibrated
    np.testing.assert_array_equal(np.diag(uncal.residual_covariance), cal.sigma**2)


def test_the_kernel_runs_the_detectors_as_numpy_does_on_its_residuals():
    import aocs

    run = aocs.simulate(seed=404, record_every=1)
    cal = run.calibration
    tr = run.traces
    r = tr.residual
    length = 100  # 10 s at 0.1 s (Table 5.1)
    arm = int(round(run.case.fdi.arm_after_s / run.case.simulation.dt_s))
    start = arm - length
    expected = np.zeros_like(r)
    expected[start:] = cusum_closed_form(r[start:], cal.mu, cal.sigma, cal.cusum_drift)
    np.testing.assert_allclose(tr.cusum, expected, rtol=1e-8, atol=1e-8)
    # the group GLR from the residuals' window sums and the calibrated group covariance
    c = np.cumsum(np.vstack([np.zeros(N_RESIDUALS), r - cal.mu]), axis=0)
    k = np.arange(r.shape[0])
    sums = c[k + 1] - c[np.maximum(k + 1 - length, 0)]
    for j, idx in enumerate(RESIDUAL_GROUPS.values()):
        cg = cal.residual_covariance[np.ix_(idx, idx)]
        s = sums[:, list(idx)]
        g = np.einsum("ki,ki->k", s, np.linalg.solve(cg, s.T).T) / (2 * length)
        np.testing.assert_allclose(tr.group_glr[:, j], g, rtol=1e-6, atol=1e-9)
    # the run's maxima are those of the traces once armed
    np.testing.assert_allclose(run.fdi.cusum_max_before, expected[arm:].max(axis=0), rtol=1e-8)


# --------------------------------------------------------------------------- from the rows

from aocs.fdi.isolation import RESIDUAL_NAMES  # noqa: E402
from aocs.fdi.outcome import CROSSING_SCALES, crossing_column, detector_crossing_column  # noqa: E402


def _calibrated():
    base = default_calibration(__import__("aocs").load_case())
    return Calibration(
        base.mu,
        base.sigma,
        base.thresholds,
        {},
        cusum_thresholds=np.full(N_RESIDUALS, 10.0),
        residual_covariance=np.diag(base.sigma**2),
        group_thresholds=np.full(4, 5.0),
    )


def _hand_rows(alarm):
    """Two fault-free runs and four leaks; ``alarm[j]``: the rate group's CUSUM alarm time
    of row j at scales <= 1 (NaN above), every other detector silent."""
    import pandas as pd

    kinds = ["none", "none", "leakage", "leakage", "leakage", "leakage"]
    t_f = [np.nan, np.nan, 1000.0, 2000.0, 3000.0, 4000.0]
    rows = pd.DataFrame(
        {
            "run_id": [f"r{j}" for j in range(6)],
            "kind": kinds,
            "run_index": range(6),
            "campaign_seed": 2019,
            "component": pd.array([None, None, 1, 2, 3, 4], dtype="Int64"),
            "magnitude": [np.nan, np.nan, 0.2, 0.2, 0.2, 0.2],
            "coulomb_magnitude": np.nan,
            "viscous_magnitude": np.nan,
            "t_f_s": t_f,
            "status": "ok",
            "detectable": [False, False, True, True, True, True],
            "first_effect_s": [np.nan, np.nan, 1000.0, 2000.5, 3000.0, 4000.0],
        }
    )
    columns = {}
    for scale in CROSSING_SCALES:
        for group in RESIDUAL_GROUPS:
            for detector in ("cusum", "group_glr"):
                t = alarm if (detector, group) == ("cusum", "rate") and scale <= 1.0 else np.nan
                columns[detector_crossing_column(detector, group, scale)] = t
        for name in RESIDUAL_NAMES:
            columns[crossing_column(name, scale)] = np.nan
    for which in ("before", "after"):
        for name in RESIDUAL_NAMES:
            columns[f"glr_max_{which}_{name}"] = 1.0
            columns[f"cusum_max_{which}_{name}"] = 1.0
        for group in RESIDUAL_GROUPS:
            columns[f"group_glr_max_{which}_{group}"] = 1.0
    return pd.concat([rows, pd.DataFrame(columns, index=rows.index)], axis=1)


def test_operating_points_count_false_alarms_detections_and_delays_by_hand():
    from aocs.montecarlo.detectors import operating_points

    # run 1 (fault free) alarms; run 2 alarms before its fault (a false alarm of its
    # pre-fault stretch); run 3 alarms 2.5 s after the first effect, run 4 12 s after
    # its fault, run 5 never
    alarm = np.array([np.nan, 50.0, 500.0, 2003.0, 3012.0, np.nan])
    points = operating_points(_hand_rows(alarm), "cusum", "rate", kinds="leakage")
    at1 = points[points["scale"].eq(1.0)].iloc[0]
    assert at1["n_stretches"] == 6 and at1["n_detectable"] == 4
    assert at1["false_alarm_rate"] == pytest.approx(2 / 6)  # runs 1 and 2
    assert at1["detection_rate"] == pytest.approx(2 / 4)  # runs 3 and 4
    # leakage's delay counts from t_f (3.2.2): 3.0 s and 12.0 s
    assert at1["mean_delay_s"] == pytest.approx(7.5)
    above = points[points["scale"] > 1.0]
    assert (above["false_alarm_rate"] == 0.0).all() and (above["detection_rate"] == 0.0).all()


def test_detector_comparison_takes_the_lowest_scale_within_the_false_alarm_rate():
    from aocs.montecarlo.detectors import detector_comparison

    alarm = np.array([np.nan, 50.0, 500.0, 2003.0, 3012.0, np.nan])
    rows = _hand_rows(alarm)
    table = detector_comparison(rows, _calibrated(), false_alarm_rate=0.5, kinds="leakage")
    cusum = table[table["group"].eq("rate") & table["detector"].eq("cusum")].iloc[0]
    # 2/6 false alarms at every scale up to 1: the lowest kept scale, 0.25, is taken
    assert cusum["scale"] == CROSSING_SCALES[0]
    assert cusum["detection_rate"] == pytest.approx(0.5) and bool(cusum["best"])
    assert cusum["detection_margin_vs_glr"] == pytest.approx(0.5)
    strict = detector_comparison(rows, _calibrated(), false_alarm_rate=0.2, kinds="leakage")
    cusum = strict[strict["group"].eq("rate") & strict["detector"].eq("cusum")].iloc[0]
    assert cusum["scale"] > 1.0 and cusum["detection_rate"] == 0.0


def test_detector_comparison_refuses_uncalibrated_detectors_and_bad_rates():
    from aocs.montecarlo.detectors import detector_comparison, detector_thresholds

    rows = _hand_rows(np.full(6, np.nan))
    uncal = default_calibration(__import__("aocs").load_case()).with_thresholds(
        np.ones(N_RESIDUALS)
    )
    if not uncal.detectors_calibrated:
        with pytest.raises(ValueError, match="uncalibrated starting values"):
            detector_thresholds(uncal, "cusum")
    with pytest.raises(ValueError, match="false_alarm_rate must be"):
        detector_comparison(rows, _calibrated(), false_alarm_rate=1.5)
    with pytest.raises(ValueError, match="detector must be one of"):
        detector_thresholds(_calibrated(), "chi2")


def test_group_glr_roc_area_is_the_mann_whitney_probability():
    import pandas as pd

    from aocs.montecarlo.detectors import detector_roc
    from aocs.montecarlo.thresholds import roc_auc

    rng = np.random.default_rng(5)
    n = 200
    kinds = np.array(["none"] * n + ["leakage"] * n)
    rows = pd.DataFrame({"kind": kinds, "status": "ok", "detectable": kinds != "none"})
    for group in RESIDUAL_GROUPS:
        rows[f"group_glr_max_before_{group}"] = np.exp(rng.normal(size=2 * n))
        shift = np.where(kinds == "none", 0.0, 1.0)
        rows[f"group_glr_max_after_{group}"] = np.exp(rng.normal(shift))
    cal = _calibrated()
    curve = detector_roc(rows, "group_glr", "rate", cal)
    free = kinds == "none"
    neg = np.concatenate(
        [
            np.maximum(
                rows.loc[free, "group_glr_max_before_rate"],
                rows.loc[free, "group_glr_max_after_rate"],
            ),
            rows.loc[~free, "group_glr_max_before_rate"],
        ]
    )
    pos = rows.loc[~free, "group_glr_max_after_rate"].to_numpy()
    u = stats.mannwhitneyu(pos, neg).statistic
    assert roc_auc(curve) == pytest.approx(u / (pos.size * neg.size), abs=1e-12)


def test_calibration_keeps_its_detectors_through_json(tmp_path):
    import hashlib

    from aocs.fdi.calibration import calibration_fingerprint, load_calibration

    cal = _calibrated()
    cal.to_json(tmp_path / "c.json")
    back = load_calibration(tmp_path / "c.json")
    assert back.detectors_calibrated
    for name in ("cusum_thresholds", "residual_covariance", "group_thresholds"):
        np.testing.assert_array_equal(getattr(back, name), getattr(cal, name))
    assert calibration_fingerprint(back) == calibration_fingerprint(cal)
    other = Calibration(
        cal.mu,
        cal.sigma,
        cal.thresholds,
        {},
        cusum_thresholds=cal.cusum_thresholds * 2,
        residual_covariance=cal.residual_covariance,
        group_thresholds=cal.group_thresholds,
    )
    assert calibration_fingerprint(other) != calibration_fingerprint(cal)
    # without detectors: the fingerprint of μ, σ, Υ alone, as before issue 15
    plain = Calibration(cal.mu, cal.sigma, cal.thresholds, {})
    h = hashlib.sha256()
    for a in (cal.mu, cal.sigma, cal.thresholds):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    assert calibration_fingerprint(plain) == h.hexdigest()[:16]


def test_calibrate_refuses_a_negative_cusum_drift_before_any_run():
    from aocs.montecarlo.calibrate import calibrate

    with pytest.raises(ValueError, match="cusum_drift must be"):
        calibrate(n_runs=2, cusum_drift=-0.5)


def test_the_shipped_calibrations_of_the_studies_have_calibrated_detectors():
    import aocs

    case = aocs.load_case()
    for kwargs in ({}, {"uncertain": True}, {"fdi": "robust"}):
        cal = default_calibration(case, **kwargs)
        assert cal.detectors_calibrated, kwargs
        # margin x the largest fault-free value, as the GLR's (aocs calibrate)
        margin = cal.provenance["margin"]
        np.testing.assert_allclose(
            cal.cusum_thresholds, margin * np.array(cal.provenance["max_fault_free_cusum"])
        )


def test_the_detector_figure_draws_every_detector_of_every_group():
    import matplotlib

    matplotlib.use("Agg")
    from aocs.plotting.campaign import detector_roc_figure, thruster_confusion_figure

    rows = _hand_rows(np.array([np.nan, 50.0, 500.0, 2003.0, 3012.0, np.nan]))
    fig = detector_roc_figure({"hand-made": (rows, _calibrated())}, false_alarm_rate=0.5)
    assert len(fig.axes) == len(RESIDUAL_GROUPS)
    for ax, group in zip(fig.axes, RESIDUAL_GROUPS, strict=True):
        gids = {line.get_gid() for line in ax.get_lines()}
        assert {f"roc_{d}_{group}" for d in ("glr", "cusum", "group_glr")} <= gids
    from aocs.plotting.campaign import detector_delay_figure

    fig = detector_delay_figure({"hand-made": rows})
    cusum = [ln for ln in fig.axes[1].get_lines() if ln.get_gid() == "delay_cusum_rate"][0]
    # the rate group's CUSUM alarms 3.0 and 12.0 s after t_f at scales <= 1 (7.5 s mean)
    assert 7.5 in set(np.round(cusum.get_ydata(), 9))
    empty = thruster_confusion_figure({"none diagnosed": __import__("pandas").DataFrame()})
    assert not empty.axes[0].images
