"""Grain outlines as closed polygons: validation, area, centroid, rasterisation.

An outline is an ``(n, 2)`` array of vertices (x, y), the polygon closed implicitly
(the last vertex joins the first; a repeated first vertex at the end is accepted and
dropped). Units are whatever the caller uses (mm for ``labkit shape`` outlines); every
function here is scale-free.
"""

from __future__ import annotations

import numpy as np

from labkit.errors import InputError

__all__ = [
    "validate_outline",
    "polygon_area",
    "polygon_centroid",
    "self_intersections",
    "rasterise_polygon",
    "resample_closed",
    "MIN_VERTICES",
    "CLOSURE_GAP_FACTOR",
]

#: Fewest vertices an outline may have to be taken as a measured grain.
MIN_VERTICES = 8
#: An outline whose last-to-first gap exceeds this many median edge lengths is "not closed"
#: (a traced contour that stopped part-way, rather than a polygon closed implicitly).
CLOSURE_GAP_FACTOR = 5.0


def polygon_area(points) -> float:
    """Signed area of a closed polygon (shoelace formula), positive when counter-clockwise.

    Examples
    --------
    >>> polygon_area([[0, 0], [2, 0], [2, 1], [0, 1]])
    2.0
    """
    p = np.asarray(points, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def polygon_centroid(points) -> np.ndarray:
    """Area centroid of a closed simple polygon.

    Notes
    -----
    ``c = 1/(6A) * sum((p_i + p_{i+1}) * (x_i y_{i+1} - x_{i+1} y_i))``.

    Examples
    --------
    >>> polygon_centroid([[0, 0], [2, 0], [2, 1], [0, 1]]).tolist()
    [1.0, 0.5]
    """
    p = np.asarray(points, dtype=float)
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    a = 0.5 * cross.sum()
    return ((p + q) * cross[:, None]).sum(axis=0) / (6.0 * a)


def self_intersections(points, max_report: int = 5) -> list[tuple[int, int]]:
    """Pairs of non-adjacent edges of a closed polygon that cross or touch.

    Edge ``i`` joins vertex ``i`` to ``i+1`` (mod n). Returns at most ``max_report`` pairs;
    an empty list means the polygon is simple.

    Examples
    --------
    >>> self_intersections([[0, 0], [1, 0], [1, 1], [0, 1]])
    []
    >>> self_intersections([[0, 0], [1, 1], [1, 0], [0, 1]])  # a bow tie
    [(0, 2)]
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    a = p
    b = np.roll(p, -1, axis=0)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    found: list[tuple[int, int]] = []
    # Row by row keeps memory O(n) while the arithmetic stays vectorised.
    for i in range(n - 2):
        j = np.arange(i + 2, n)
        if i == 0:
            j = j[j != n - 1]  # edge n-1 shares vertex 0 with edge 0
        if j.size == 0:
            continue
        box = ((lo[j, 0] <= hi[i, 0]) & (hi[j, 0] >= lo[i, 0])
               & (lo[j, 1] <= hi[i, 1]) & (hi[j, 1] >= lo[i, 1]))
        j = j[box]
        if j.size == 0:
            continue
        d1 = _orient(a[i], b[i], a[j])
        d2 = _orient(a[i], b[i], b[j])
        d3 = _orient(a[j], b[j], a[i][None, :])
        d4 = _orient(a[j], b[j], b[i][None, :])
        hit = (d1 * d2 <= 0) & (d3 * d4 <= 0)
        for k in j[hit]:
            found.append((i, int(k)))
            if len(found) >= max_report:
                return found
    return found


def _orient(a, b, c):
    """Twice the signed area of triangles (a, b, c); ``c`` may be an array of points."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def validate_outline(points, *, where: str | None = None) -> np.ndarray:
    """Check a grain outline and return it as a counter-clockwise ``(n, 2)`` float array.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Vertices of the closed outline. A last vertex equal to the first is dropped.
    where : str, optional
        Names the outline in error messages (file, sample and grain).

    Returns
    -------
    numpy.ndarray
        The vertices, counter-clockwise, without a repeated closing vertex.

    Raises
    ------
    InputError
        Fewer than :data:`MIN_VERTICES` vertices, non-finite values, a last-to-first gap
        longer than :data:`CLOSURE_GAP_FACTOR` median edges ("not closed"), zero area, or
        crossing edges ("self-intersecting").

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    >>> validate_outline(np.c_[np.cos(t), -np.sin(t)]).shape   # clockwise is reversed
    (16, 2)
    """
    label = where or "outline"
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{label}: expected a list of [x, y] vertices ({exc})") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"{label}: expected vertices of shape (n, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{label}: vertices must be finite numbers")
    if len(p) >= 2 and np.allclose(p[0], p[-1], rtol=0, atol=1e-12 * (np.ptp(p) + 1e-300)):
        p = p[:-1]
    if len(p) < MIN_VERTICES:
        raise InputError(f"{label}: {len(p)} vertices, need at least {MIN_VERTICES} to "
                         "describe a grain")
    edges = np.linalg.norm(np.diff(p, axis=0), axis=1)
    gap = float(np.linalg.norm(p[0] - p[-1]))
    med = float(np.median(edges))
    if med <= 0 or gap > CLOSURE_GAP_FACTOR * med:
        raise InputError(f"{label}: not closed (gap of {gap:.4g} between last and first vertex, "
                         f"{gap / max(med, 1e-300):.1f} times the median edge; expected a closed "
                         "contour)")
    crossings = self_intersections(p, max_report=1)
    if crossings:
        i, j = crossings[0]
        raise InputError(f"{label}: self-intersecting (edge {i} crosses edge {j}); expected a "
                         "simple closed outline")
    area = polygon_area(p)
    if abs(area) <= 1e-12 * np.ptp(p) ** 2:
        raise InputError(f"{label}: zero area")
    if area < 0:
        p = p[::-1].copy()
    return p


def resample_closed(points, n: int) -> np.ndarray:
    """``n`` points equally spaced along the perimeter of a closed polygon.

    Examples
    --------
    >>> resample_closed([[0, 0], [1, 0], [1, 1], [0, 1]], 8)[:3].tolist()
    [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]
    """
    p = np.asarray(points, dtype=float)
    q = np.vstack([p, p[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    t = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.c_[np.interp(t, s, q[:, 0]), np.interp(t, s, q[:, 1])]


def rasterise_polygon(points, px_per_unit: float, origin, shape) -> np.ndarray:
    """Boolean mask of the pixels whose centres lie inside the polygon.

    Pixel ``(row, col)`` has its centre at ``x = origin[0] + (col + 0.5) / px_per_unit``,
    ``y = origin[1] + (row + 0.5) / px_per_unit`` (y grows with the row index; the mask is a
    picture of the polygon in its own coordinates, not flipped).

    Notes
    -----
    OpenCV fills the polygon with sub-pixel vertices (fast, but it also takes pixels the
    edge merely touches); the pixels within one pixel of the outline are then decided by an
    exact point-in-polygon test on their centres.

    Examples
    --------
    >>> m = rasterise_polygon([[0, 0], [4, 0], [4, 2], [0, 2]], 1.0, (0, 0), (3, 5))
    >>> m.astype(int).tolist()
    [[1, 1, 1, 1, 0], [1, 1, 1, 1, 0], [0, 0, 0, 0, 0]]
    """
    import cv2
    from matplotlib.path import Path as MplPath
    from scipy import ndimage

    p = np.asarray(points, dtype=float)
    shift = 8
    pix = np.c_[(p[:, 0] - origin[0]) * px_per_unit - 0.5,
                (p[:, 1] - origin[1]) * px_per_unit - 0.5]
    fill = np.zeros(shape, dtype=np.uint8)
    cv2.fillPoly(fill, [np.round(pix * (1 << shift)).astype(np.int32)], 1,
                 lineType=cv2.LINE_8, shift=shift)
    mask = fill.astype(bool)
    band = ndimage.binary_dilation(mask, iterations=2) & ~ndimage.binary_erosion(
        mask, iterations=2, border_value=0)
    rr, cc = np.nonzero(band)
    if rr.size:
        inside = MplPath(pix).contains_points(np.c_[cc, rr].astype(float))
        mask[rr, cc] = inside
    return mask
