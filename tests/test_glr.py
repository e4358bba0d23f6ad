import math

import numpy as np
import pytest
from numba import njit
from scipy import stats

from aocs.core.glr import (
    decisions,
    glr_state,
    glr_statistic,
    glr_update,
    record_first_crossings,
    window_length,
)


@njit(cache=True)
def _drive(buffer, sums, r, mu, sigma):
    # called from jitted code, as the closed-loop kernel does
    n_steps, n = r.shape
    g = np.empty((n_steps, n))
    out = np.empty(n)
    for k in range(n_steps):
        glr_update(buffer, sums, k, r[k], mu, sigma, out)
        g[k] = out
    return g


def run_glr(r, mu, sigma, length):
    """Drive glr_update over r (n_steps, n); return g (n_steps, n)."""
    buffer, sums = glr_state(r.shape[1], length)
    buffer[:] = np.nan  # never read before written
    sums[:] = 123.0  # reset at k == 0
    return _drive(buffer, sums, np.ascontiguousarray(r), mu, sigma)


def closed_form(r, mu, sigma, length):
    """(4.36) with correctly rounded direct window sums (math.fsum), numpy elsewhere."""
    c = r - mu
    n_steps, n = c.shape
    s = np.empty((n_steps, n))
    for k in range(n_steps):
        lo = max(0, k - length + 1)
        for i in range(n):
            s[k, i] = math.fsum(c[lo : k + 1, i])
    # magnitude of the window, to measure round-off against its natural scale
    a = np.abs(c).cumsum(axis=0)
    a_lag = np.zeros_like(a)
    a_lag[length:] = a[:-length]
    mass = a - a_lag
    return s**2 / (2 * sigma**2 * length), mass**2 / (2 * sigma**2 * length), s


def test_window_length():
    assert window_length(10.0, 0.1) == 100
    assert window_length(0.05, 0.1) == 1
    with pytest.raises(ValueError):
        window_length(0.0, 0.1)


def test_statistic_formula():
    assert glr_statistic(3.0, 2.0, 10) == pytest.approx(9.0 / 80.0, rel=1e-15)


def test_matches_closed_form_with_mean_step():
    rng = np.random.default_rng(20190501)
    length, n_steps, k_step = 100, 6000, 2500
    mu = np.array([0.5, -2.0, 1e-3])
    sigma = np.array([1.0, 0.3, 2e-5])
    r = mu + sigma * rng.standard_normal((n_steps, 3))
    r[k_step:] += np.array([0.8, -0.5, 3e-5])  # mean step (fault) at a known sample
    g = run_glr(r, mu, sigma, length)
    g_ref, g_mass, s_ref = closed_form(r, mu, sigma, length)
    # every step, warm-up included: round-off measured against the window's own scale
    assert np.all(np.abs(g - g_ref) <= 1e-12 * np.maximum(g_ref, g_mass))
    # plain relative error where the window sum is not a near-cancellation
    big = np.abs(s_ref) > 1e-3 * np.sqrt(g_mass * 2 * sigma**2 * length)
    assert big.mean() > 0.99
    np.testing.assert_allclose(g[big], g_ref[big], rtol=1e-12, atol=0)
    # warm-up: partial sums normalised by L
    for k in (0, 1, 50, 98, 99):
        expected = (r[: k + 1] - mu).sum(axis=0) ** 2 / (2 * sigma**2 * length)
        np.testing.assert_allclose(g[k], expected, rtol=1e-12)
    # first alarm for a threshold: same as the closed form (cumsum form here)
    thresholds = np.array([25.0, 25.0, 25.0])
    c = np.vstack([np.zeros((1, 3)), np.cumsum(r - mu, axis=0)])
    lagged = np.vstack([np.zeros((length, 3)), c[:-length]])
    s_cum = (c - lagged)[1:]
    g_cum = s_cum**2 / (2 * sigma**2 * length)
    lam = np.empty(3, dtype=bool)
    first = np.full(3, -1, dtype=np.int64)
    for k in range(n_steps):
        decisions(g[k], thresholds, lam)
        record_first_crossings(lam, k, first)
    expected_first = np.array([np.flatnonzero(g_cum[:, i] >= thresholds[i])[0] for i in range(3)])
    np.testing.assert_array_equal(first, expected_first)
    assert np.all(first >= k_step)


def test_round_off_bounded_over_many_steps():
    # a large offset burst poisons a running sum; the periodic exact re-sum must clean it
    rng = np.random.default_rng(7)
    length, n_steps = 50, 200_000
    mu = np.zeros(2)
    sigma = np.ones(2)
    r = rng.standard_normal((n_steps, 2))
    r[1000:1040] += 1e8
    g = run_glr(r, mu, sigma, length)
    # after the burst has left the window and the next re-sum happened (k % L == L - 1)
    clean_from = (1040 + length) // length * length + length - 1
    for start in (clean_from, n_steps - 3000):
        stop = start + 2000
        # closed form on a slice starting one window early: its windows at >= start are full
        g_ref, g_mass, _ = closed_form(r[start - length : stop], mu, sigma, length)
        err = np.abs(g[start:stop] - g_ref[length:])
        assert np.all(err <= 1e-12 * np.maximum(g_ref[length:], g_mass[length:]))


def test_h0_half_chi_square():
    rng = np.random.default_rng(12345)
    n, length, n_windows = 17, 40, 800
    mu = rng.normal(0.0, 3.0, n)
    sigma = rng.uniform(0.1, 5.0, n)
    n_steps = length * n_windows
    r = mu + sigma * rng.standard_normal((n_steps, n))
    g = run_glr(r, mu, sigma, length)
    # non-overlapping full windows are independent samples of (1/2) chi2(1)
    samples = g[length - 1 :: length].ravel()
    assert samples.size == n * n_windows
    se = np.sqrt(0.5) / np.sqrt(samples.size)
    assert abs(samples.mean() - 0.5) < 4 * se
    assert abs(g[length - 1 :].mean() - 0.5) < 0.03
    ks = stats.kstest(samples, stats.chi2(1, scale=0.5).cdf)
    assert ks.pvalue > 0.01


def test_decisions_threshold_inclusive_and_dtypes():
    g = np.array([1.0, 2.0, 3.0])
    thr = np.array([1.0, 2.5, 2.0])
    out_b = np.zeros(3, dtype=bool)
    decisions(g, thr, out_b)
    np.testing.assert_array_equal(out_b, [True, False, True])
    out_i = np.zeros(3, dtype=np.int64)
    decisions(g, thr, out_i)
    np.testing.assert_array_equal(out_i, [1, 0, 1])


def test_record_first_crossings_keeps_first():
    first = np.full(3, -1, dtype=np.int64)
    record_first_crossings(np.array([False, True, False]), 5, first)
    record_first_crossings(np.array([True, True, False]), 9, first)
    np.testing.assert_array_equal(first, [9, 5, -1])
