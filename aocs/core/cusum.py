"""Two-sided CUSUM test of a change in the mean of each residual (issue 15).

Beside the thesis' windowed GLR (4.36), the cumulative-sum test of Page (1954) for a
mean change in either direction, on the same residuals, normalised by the same
fault-free mean ``μ_i`` and deviation ``σ_i`` (Table 5.2). With ``z = (r_i - μ_i)/σ_i``
and the drift ``ν`` (half the smallest mean change to detect, in σ):

``S⁺(k) = max(0, S⁺(k-1) + z(k) - ν)``,  ``S⁻(k) = max(0, S⁻(k-1) - z(k) - ν)``,

and the statistic ``c_i(k) = max(S⁺, S⁻)`` alarms at ``c_i(k) >= h_i`` (Basseville &
Nikiforov 1993, 2.2.2). Unwound, ``S⁺(k) = Σ_{j<=k} (z_j - ν) - min_{m<=k} Σ_{j<=m}
(z_j - ν)`` (the sum since its lowest point), which the tests check against.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["cusum_update"]


@njit(cache=True, error_model="numpy")
def cusum_update(
    upper: np.ndarray,
    lower: np.ndarray,
    r: np.ndarray,
    mu: np.ndarray,
    sigma: np.ndarray,
    drift: float,
    c_out: np.ndarray,
) -> None:
    """Advance the two-sided CUSUM of every residual by one sample.

    Parameters
    ----------
    upper, lower : ndarray, shape (n,)
        ``S⁺`` and ``S⁻`` of the previous step (zeros at the start), updated in place.
    r : ndarray, shape (n,)
        Residuals of the step (4.35).
    mu, sigma : ndarray, shape (n,)
        Fault-free means and standard deviations (Table 5.2).
    drift : float
        ``ν >= 0``, in units of σ.
    c_out : ndarray, shape (n,)
        Receives ``c_i = max(S⁺_i, S⁻_i)``.
    """
    for i in range(r.shape[0]):
        z = (r[i] - mu[i]) / sigma[i]
        upper[i] = max(0.0, upper[i] + z - drift)
        lower[i] = max(0.0, lower[i] - z - drift)
        c_out[i] = max(upper[i], lower[i])
