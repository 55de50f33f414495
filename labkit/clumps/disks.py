"""Unions of overlapping disks (the 2D silhouette of a clump): exact area and centroid,
rasterisation, and the transformations a template undergoes.

A set of disks is an ``(n, 3)`` array of rows ``[x, y, r]``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "as_disks",
    "union_area_centroid",
    "rasterise_disks",
    "coverage_disks",
    "normalise_disks",
    "rotate_disks",
    "bounding_radius",
]


def as_disks(disks) -> np.ndarray:
    """Disks as a float ``(n, 3)`` array (no validation beyond the shape)."""
    d = np.asarray(disks, dtype=float).reshape(-1, 3)
    return d


def _uncovered_arcs(d: np.ndarray, i: int) -> list[tuple[float, float]]:
    """Angular intervals of circle ``i`` not inside any other disk (radians, a < b)."""
    xi, yi, ri = d[i]
    blocked: list[tuple[float, float]] = []
    for j in range(len(d)):
        if j == i:
            continue
        xj, yj, rj = d[j]
        dist = np.hypot(xj - xi, yj - yi)
        if dist + ri <= rj:  # circle i entirely inside disk j (ties: the lower index survives)
            if dist + ri < rj or j < i:
                return []
            continue
        if dist >= ri + rj or dist + rj <= ri:
            continue
        phi = np.arctan2(yj - yi, xj - xi)
        half = np.arccos(np.clip((ri * ri + dist * dist - rj * rj) / (2 * ri * dist), -1, 1))
        blocked.append((phi - half, phi + half))
    # Merge the blocked intervals on the circle, then take the complement.
    pieces: list[tuple[float, float]] = []
    for a, b in blocked:
        w = b - a
        a0 = (a + np.pi) % (2 * np.pi) - np.pi
        if a0 + w > np.pi:
            pieces.append((a0, np.pi))
            pieces.append((-np.pi, a0 + w - 2 * np.pi))
        else:
            pieces.append((a0, a0 + w))
    pieces.sort()
    free: list[tuple[float, float]] = []
    cur = -np.pi
    for a, b in pieces:
        if a > cur:
            free.append((cur, a))
        cur = max(cur, b)
    if cur < np.pi:
        free.append((cur, np.pi))
    return free


def union_area_centroid(disks) -> tuple[float, np.ndarray]:
    """Exact area and centroid of the union of disks.

    Notes
    -----
    Green's theorem over the union's boundary, which is made of the arcs of each circle
    not covered by another disk. For the arc of circle (c, r) from angle a to b,
    ``A = 1/2 * integral(x dy - y dx)`` and the first moments
    ``Mx = integral(x^2/2 dy)``, ``My = -integral(y^2/2 dx)`` have closed forms.

    Examples
    --------
    >>> a, c = union_area_centroid([[0, 0, 1], [1, 0, 1]])
    >>> round(a, 6)   # two unit disks at distance 1: 2*pi - (2*pi/3 - sqrt(3)/2)
    5.054816
    >>> (c.round(6) + 0.0).tolist()
    [0.5, 0.0]
    """
    d = as_disks(disks)
    area = 0.0
    mx = 0.0
    my = 0.0
    for i in range(len(d)):
        cx, cy, r = d[i]
        for a, b in _uncovered_arcs(d, i):
            sa, sb, ca, cb = np.sin(a), np.sin(b), np.cos(a), np.cos(b)
            area += 0.5 * (r * r * (b - a) + cx * r * (sb - sa) - cy * r * (cb - ca))
            # integral of x^2/2 dy with x = cx + r cos t, dy = r cos t dt
            ix = (cx * cx * r * (sb - sa)
                  + 2 * cx * r * r * (0.5 * (b - a) + 0.25 * (np.sin(2 * b) - np.sin(2 * a)))
                  + r ** 3 * ((sb - sb ** 3 / 3) - (sa - sa ** 3 / 3))) * 0.5
            # -integral of y^2/2 dx with y = cy + r sin t, dx = -r sin t dt
            iy = (-cy * cy * r * (cb - ca)
                  + 2 * cy * r * r * (0.5 * (b - a) - 0.25 * (np.sin(2 * b) - np.sin(2 * a)))
                  + r ** 3 * ((-cb + cb ** 3 / 3) - (-ca + ca ** 3 / 3))) * 0.5
            mx += ix
            my += iy
    return float(area), np.array([mx / area, my / area])


def rasterise_disks(disks, px_per_unit: float, origin, shape) -> np.ndarray:
    """Boolean mask of the pixels whose centres lie in the union of the disks.

    Uses the same pixel convention as :func:`labkit.clumps.outline.rasterise_polygon`.
    """
    d = as_disks(disks)
    rows, cols = shape
    ys = origin[1] + (np.arange(rows) + 0.5) / px_per_unit
    xs = origin[0] + (np.arange(cols) + 0.5) / px_per_unit
    mask = np.zeros(shape, dtype=bool)
    for x, y, r in d:
        r0 = max(int(np.floor((y - r - origin[1]) * px_per_unit - 0.5)), 0)
        r1 = min(int(np.ceil((y + r - origin[1]) * px_per_unit + 0.5)), rows)
        c0 = max(int(np.floor((x - r - origin[0]) * px_per_unit - 0.5)), 0)
        c1 = min(int(np.ceil((x + r - origin[0]) * px_per_unit + 0.5)), cols)
        if r0 >= r1 or c0 >= c1:
            continue
        dy = ys[r0:r1, None] - y
        dx = xs[None, c0:c1] - x
        mask[r0:r1, c0:c1] |= dx * dx + dy * dy <= r * r
    return mask


def coverage_disks(disks, px_per_unit: float, origin, shape, supersample: int = 8) -> np.ndarray:
    """Anti-aliased raster of the union of disks: each pixel's covered area fraction.

    Same pixel grid as :func:`rasterise_disks`. Pixels farther than one pixel diagonal from
    every circle are 0 or 1 exactly; the others are sampled on a ``supersample`` x
    ``supersample`` sub-grid (coverage steps of ``1/supersample**2``), so the 0.5 iso-line
    of the raster follows the true boundary to a small fraction of a pixel, where a
    boolean raster's staircase biases the photo code's sizes by about 0.4 px.

    Returns
    -------
    numpy.ndarray of float, values in [0, 1]

    Examples
    --------
    >>> c = coverage_disks([[0, 0, 10]], 1.0, (-12, -12), (24, 24))
    >>> bool(abs(c.sum() - np.pi * 100) < 0.5)      # area of a radius-10 disk, in pixels
    True
    """
    d = as_disks(disks)
    rows, cols = shape
    ys = origin[1] + (np.arange(rows) + 0.5) / px_per_unit
    xs = origin[0] + (np.arange(cols) + 0.5) / px_per_unit
    # signed distance (in pixels) of each pixel centre to the nearest circle; the union is
    # where it is negative for some disk
    sd = np.full(shape, np.inf)
    for x, y, r in d:
        sd = np.minimum(sd, (np.hypot(xs[None, :] - x, ys[:, None] - y) - r) * px_per_unit)
    cov = (sd < 0).astype(float)
    # every circle (not only the nearest) crossing a pixel: test each against all disks
    edge = np.zeros(shape, dtype=bool)
    for x, y, r in d:
        dist = (np.hypot(xs[None, :] - x, ys[:, None] - y) - r) * px_per_unit
        edge |= np.abs(dist) <= 0.7072
    edge &= sd <= 0.7072
    ri, ci = np.nonzero(edge)
    if len(ri):
        k = int(supersample)
        off = (np.arange(k) + 0.5) / k - 0.5
        oy, ox = np.meshgrid(off, off, indexing="ij")
        py = ys[ri][:, None] + oy.ravel()[None, :] / px_per_unit
        px = xs[ci][:, None] + ox.ravel()[None, :] / px_per_unit
        inside = np.zeros(py.shape, dtype=bool)
        for x, y, r in d:
            inside |= (px - x) ** 2 + (py - y) ** 2 <= r * r
        cov[ri, ci] = inside.mean(axis=1)
    return cov


def normalise_disks(disks) -> tuple[np.ndarray, float, np.ndarray]:
    """Scale and shift disks so their union has unit area and its centroid at the origin.

    Returns
    -------
    disks : numpy.ndarray
        The normalised disks.
    scale : float
        The factor the lengths were multiplied by (``1/sqrt(area)``).
    centroid : numpy.ndarray
        The union's centroid before normalisation.

    Examples
    --------
    >>> d, s, c = normalise_disks([[2, 3, 1]])
    >>> round(float(d[0, 2] ** 2 * np.pi), 12), np.abs(d[0, :2]).max() < 1e-12
    (1.0, np.True_)
    """
    d = as_disks(disks).copy()
    area, centroid = union_area_centroid(d)
    scale = 1.0 / np.sqrt(area)
    d[:, :2] = (d[:, :2] - centroid) * scale
    d[:, 2] *= scale
    return d, float(scale), centroid


def rotate_disks(disks, angle: float) -> np.ndarray:
    """Disks rotated counter-clockwise by ``angle`` (radians) about the origin."""
    d = as_disks(disks).copy()
    c, s = np.cos(angle), np.sin(angle)
    x, y = d[:, 0].copy(), d[:, 1].copy()
    d[:, 0] = c * x - s * y
    d[:, 1] = s * x + c * y
    return d


def bounding_radius(disks) -> float:
    """Radius of the smallest origin-centred circle that holds every disk."""
    d = as_disks(disks)
    return float(np.max(np.hypot(d[:, 0], d[:, 1]) + d[:, 2]))
