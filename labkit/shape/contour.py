"""Sub-pixel closed contours and their smoothing along arc length.

An outline is handled as a closed curve: it is resampled at equal arc-length steps and
smoothed by a periodic Gaussian (a circular convolution done with the FFT), so there is no
seam at the start point and no assumption that the radius is a function of the polar angle
(which fails on concave grains).

Coordinates: contours are returned in a right-handed frame, ``x`` = image column, ``y`` =
minus the image row (y up), counter-clockwise. :func:`to_image` converts back.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "resample_closed",
    "smooth_closed",
    "curvature_closed",
    "orient_ccw",
    "contour_from_field",
    "to_image",
]


def orient_ccw(xy: np.ndarray) -> np.ndarray:
    """Return the closed polygon counter-clockwise (positive shoelace area) without a
    repeated last point.

    Examples
    --------
    >>> orient_ccw(np.array([[0, 0], [0, 1], [1, 1], [1, 0]], float))[:2].tolist()
    [[1.0, 0.0], [1.0, 1.0]]
    """
    xy = np.asarray(xy, float)
    if len(xy) > 1 and np.allclose(xy[0], xy[-1]):
        xy = xy[:-1]
    x, y = xy[:, 0], xy[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return xy if area > 0 else xy[::-1].copy()


def resample_closed(xy: np.ndarray, step: float) -> np.ndarray:
    """Resample a closed polygon at equal arc-length steps (about ``step`` apart).

    The number of points is ``round(perimeter / step)``; the first point is kept.

    Examples
    --------
    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> resample_closed(sq, 0.5).tolist()[:3]
    [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]
    """
    xy = np.asarray(xy, float)
    closed = np.vstack([xy, xy[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    n = max(int(round(total / step)), 8)
    t = np.arange(n) * (total / n)
    return np.column_stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])])


def _gauss_transfer(n: int, sigma_pts: float) -> np.ndarray:
    f = np.fft.rfftfreq(n)
    return np.exp(-0.5 * (2 * np.pi * f * sigma_pts) ** 2)


def smooth_closed(xy: np.ndarray, sigma_pts: float) -> np.ndarray:
    """Periodic Gaussian smoothing of an equally spaced closed curve.

    Parameters
    ----------
    xy : (N, 2) array
        Equally spaced closed curve (see :func:`resample_closed`).
    sigma_pts : float
        Standard deviation of the Gaussian, in sample points along the curve.

    Notes
    -----
    Circular convolution has no start or end, so the result does not depend on where the
    outline starts. A circle of radius r shrinks by the factor
    :math:`\\exp(-\\sigma^2 / 2r^2)` (σ in length units).

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> c = smooth_closed(np.column_stack([10 * np.cos(t), 10 * np.sin(t)]), 2.0)
    >>> round(float(np.hypot(*c.T).mean()), 4)   # 10 exp(-(2 * 2pi*10/400)^2 / 200)
    9.9951
    """
    if sigma_pts <= 0:
        return np.asarray(xy, float).copy()
    n = len(xy)
    g = _gauss_transfer(n, sigma_pts)
    return np.column_stack([np.fft.irfft(np.fft.rfft(xy[:, k]) * g, n) for k in (0, 1)])


def curvature_closed(xy: np.ndarray, sigma_pts: float, ds: float) -> np.ndarray:
    """Signed curvature (1/length, > 0 where convex) of an equally spaced closed curve,
    with spectral derivatives of its Gaussian-smoothed coordinates.

    Notes
    -----
    :math:`\\kappa = (x' y'' - y' x'') / (x'^2 + y'^2)^{3/2}`.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    >>> k = curvature_closed(np.column_stack([5 * np.cos(t), 5 * np.sin(t)]), 1.0,
    ...                      2 * np.pi * 5 / 256)
    >>> round(float(k.mean()), 3)   # 1 / 5, a little more after smoothing shrinks it
    0.2
    """
    n = len(xy)
    g = _gauss_transfer(n, sigma_pts)
    w = 2j * np.pi * np.fft.rfftfreq(n) / ds
    X = np.fft.rfft(xy[:, 0]) * g
    Y = np.fft.rfft(xy[:, 1]) * g
    x1, y1 = np.fft.irfft(X * w, n), np.fft.irfft(Y * w, n)
    x2, y2 = np.fft.irfft(X * w * w, n), np.fft.irfft(Y * w * w, n)
    return (x1 * y2 - y1 * x2) / np.maximum((x1 * x1 + y1 * y1) ** 1.5, 1e-300)


def contour_from_field(field: np.ndarray, level: float, offset=(0.0, 0.0)) -> np.ndarray | None:
    """Longest closed iso-contour of a 2-D field, in the (x right, y up) frame.

    Parameters
    ----------
    field : 2-D float array
        Values above ``level`` are inside the grain.
    level : float
        Iso-level (for a blurred edge between background b and grain g: (b + g) / 2).
    offset : (row, col)
        Position of ``field[0, 0]`` in the full image.

    Returns
    -------
    (N, 2) array or None
        Counter-clockwise ``(x, y)`` with x = column, y = -row, no repeated last point;
        None when there is no closed contour.
    """
    from skimage.measure import find_contours

    padded = np.pad(field, 1, mode="constant", constant_values=min(level - 1.0, field.min()))
    best = None
    for c in find_contours(padded, level):
        if len(c) < 8 or not np.allclose(c[0], c[-1]):
            continue
        if best is None or len(c) > len(best):
            best = c
    if best is None:
        return None
    rows = best[:, 0] - 1 + offset[0]
    cols = best[:, 1] - 1 + offset[1]
    return orient_ccw(np.column_stack([cols, -rows]))


def to_image(xy: np.ndarray) -> np.ndarray:
    """Convert (x right, y up) coordinates back to image ``(col, row)`` = ``(x, -y)``."""
    xy = np.asarray(xy, float)
    return np.column_stack([xy[:, 0], -xy[:, 1]])
