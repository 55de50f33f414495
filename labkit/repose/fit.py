"""Robust straight-line fit of a flank profile, with an uncertainty that allows for the
correlation of neighbouring surface points (grain-scale roughness)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["LineFit", "robust_line_fit", "HUBER_K"]

#: Huber tuning constant (in units of the robust residual scale): 1.345 gives 95 %
#: efficiency for Gaussian residuals (Huber 1981, Robust Statistics, sec. 7.8).
HUBER_K = 1.345


@dataclass(frozen=True)
class LineFit:
    """A fitted line ``y = intercept + slope * x`` over ``x0 <= x <= x1``.

    ``slope_se`` is the standard error of the slope after allowing for the lag-1
    autocorrelation of the residuals; ``n`` the number of points, ``n_eff`` the effective
    number of independent points, ``resid_scale`` the robust residual scale (same unit as y).
    """

    slope: float
    intercept: float
    slope_se: float
    x0: float
    x1: float
    n: int
    n_eff: float
    resid_scale: float

    @property
    def angle_deg(self) -> float:
        """Inclination of the line to the horizontal, degrees (0 to 90)."""
        return math.degrees(math.atan(abs(self.slope)))

    @property
    def angle_se_deg(self) -> float:
        """Standard error of :attr:`angle_deg`: d(atan s)/ds = 1/(1+s^2), in degrees."""
        return math.degrees(self.slope_se / (1.0 + self.slope ** 2))

    def to_dict(self) -> dict:
        """Plain-number dict (for JSON)."""
        return {"slope": self.slope, "intercept": self.intercept, "slope_se": self.slope_se,
                "x0": self.x0, "x1": self.x1, "n": self.n, "n_eff": self.n_eff,
                "resid_scale": self.resid_scale, "angle_deg": self.angle_deg,
                "angle_se_deg": self.angle_se_deg}


def _wls(x, y, w):
    sw = w.sum()
    mx = (w * x).sum() / sw
    my = (w * y).sum() / sw
    sxx = (w * (x - mx) ** 2).sum()
    b = (w * (x - mx) * (y - my)).sum() / sxx
    return my - b * mx, b


def robust_line_fit(x, y, *, max_iter: int = 50) -> LineFit:
    """Fit ``y = a + b x`` by iteratively reweighted least squares with Huber weights.

    Parameters
    ----------
    x, y : array_like
        Points of one flank, any consistent length unit; at least 3 distinct x.
    max_iter : int
        Cap on the reweighting iterations.

    Returns
    -------
    LineFit

    Notes
    -----
    Weights are ``w = min(1, k s / |r|)`` with ``k = HUBER_K`` and ``s = 1.4826 MAD(r)``.
    The slope's standard error is ``s_w / sqrt(Sxx)`` inflated by ``sqrt(n / n_eff)``
    where ``n_eff = n (1 - rho) / (1 + rho)`` and ``rho`` is the lag-1 autocorrelation of
    the residuals in x order (clipped to [0, 0.95]); neighbouring points of a rough surface
    are not independent, so the plain least-squares error would be too small.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.arange(10.0)
    >>> y = 2.0 + 0.5 * x
    >>> y[3] += 40.0          # one wild point
    >>> f = robust_line_fit(x, y)
    >>> round(f.slope, 6), round(f.intercept, 6)
    (0.5, 2.0)
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    n = x.size
    if n < 3 or np.ptp(x) == 0:
        raise ValueError(f"need at least 3 points with distinct x for a line fit, got {n}")
    w = np.ones(n)
    a, b = _wls(x, y, w)
    s = 0.0
    for _ in range(max_iter):
        r = y - a - b * x
        s = 1.4826 * np.median(np.abs(r - np.median(r)))
        if s <= 1e-12 * max(1.0, np.abs(y).max()):
            break
        w_new = np.minimum(1.0, HUBER_K * s / np.maximum(np.abs(r), 1e-300))
        a_new, b_new = _wls(x, y, w_new)
        done = abs(b_new - b) <= 1e-10 * max(1.0, abs(b)) and abs(a_new - a) <= 1e-10 * max(
            1.0, abs(a))
        a, b, w = a_new, b_new, w_new
        if done:
            break
    r = y - a - b * x
    sw = w.sum()
    mx = (w * x).sum() / sw
    sxx = (w * (x - mx) ** 2).sum()
    dof = max(n - 2, 1)
    sigma2 = (w * r ** 2).sum() / dof * n / sw
    rc = r - r.mean()
    den = (rc ** 2).sum()
    rho = float((rc[1:] * rc[:-1]).sum() / den) if den > 0 else 0.0
    rho = min(max(rho, 0.0), 0.95)
    n_eff = n * (1.0 - rho) / (1.0 + rho)
    se = math.sqrt(sigma2 / sxx * n / n_eff) if sxx > 0 else float("nan")
    return LineFit(slope=float(b), intercept=float(a), slope_se=float(se), x0=float(x[0]),
                   x1=float(x[-1]), n=int(n), n_eff=float(n_eff), resid_scale=float(s))
