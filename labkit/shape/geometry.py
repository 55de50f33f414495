"""Plane geometry of a grain outline: inscribed and enclosing circles, circle fits, polygon
measures and the corner circles of Wadell's roundness.

All functions take a closed polygon as an ``(N, 2)`` array of ``(x, y)`` vertices in a
right-handed frame (x right, y up), counter-clockwise, without a repeated last point. Units are
whatever the caller uses (pixels inside the pipeline); every tolerance is given relative to the
grain (its inscribed radius), so results do not change with resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

__all__ = [
    "Circle",
    "polygon_area",
    "polygon_perimeter",
    "polygon_centroid",
    "point_segment_distance",
    "minimum_enclosing_circle",
    "largest_inscribed_circle",
    "chebyshev_inradius",
    "fit_circle",
    "min_area_rectangle",
    "convex_hull",
]


@dataclass(frozen=True)
class Circle:
    """A circle: centre ``(x, y)`` and radius ``r`` (same units as the outline)."""

    x: float
    y: float
    r: float


def polygon_area(xy: np.ndarray) -> float:
    """Signed area by the shoelace formula (> 0 for counter-clockwise).

    Examples
    --------
    >>> polygon_area(np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float))
    2.0
    """
    x, y = xy[:, 0], xy[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_perimeter(xy: np.ndarray) -> float:
    """Length of the closed polygon.

    Examples
    --------
    >>> polygon_perimeter(np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float))
    6.0
    """
    d = np.diff(np.vstack([xy, xy[:1]]), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def polygon_centroid(xy: np.ndarray) -> tuple[float, float]:
    """Area centroid ``(x, y)`` of a simple polygon.

    Examples
    --------
    >>> polygon_centroid(np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float))
    (1.0, 0.5)
    """
    x, y = xy[:, 0], xy[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = 0.5 * cross.sum()
    cx = ((x + xn) * cross).sum() / (6 * a)
    cy = ((y + yn) * cross).sum() / (6 * a)
    return float(cx), float(cy)


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point ``p`` (M, 2) to the nearest of the segments ``a``-``b`` (K, 2).

    Returns an array of M distances.
    """
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    ap = p[:, None, :] - a[None, :, :]
    t = np.clip((ap * ab[None]).sum(axis=2) / L2[None], 0.0, 1.0)
    d = ap - t[..., None] * ab[None]
    return np.sqrt((d * d).sum(axis=2).min(axis=1))


def convex_hull(xy: np.ndarray) -> np.ndarray:
    """Convex hull vertices, counter-clockwise (Qhull; a point or a segment is returned as
    its distinct points).

    Examples
    --------
    >>> convex_hull(np.array([[0, 0], [1, 0], [0.5, 0.2], [1, 1], [0, 1]], float)).shape
    (4, 2)
    """
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(xy, float)
    if len(pts) <= 2:
        return np.unique(pts, axis=0)
    try:
        h = ConvexHull(pts)
    except QhullError:  # collinear or coincident points
        u = np.unique(pts, axis=0)
        if len(u) <= 2:
            return u
        d = u - u.mean(axis=0)
        axis = np.linalg.svd(d, full_matrices=False)[2][0]
        t = d @ axis
        return u[[int(np.argmin(t)), int(np.argmax(t))]]
    return pts[h.vertices]


def _circle2(a, b):
    cx, cy = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
    return cx, cy, np.hypot(a[0] - cx, a[1] - cy)


def _circle3(a, b, c):
    ax, ay = a
    bx, by = b
    cx, cy = c
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-300:
        # collinear: the circle on the two farthest points
        cands = [_circle2(a, b), _circle2(a, c), _circle2(b, c)]
        return max(cands, key=lambda t: t[2])
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    return ux, uy, np.hypot(ax - ux, ay - uy)


def minimum_enclosing_circle(xy: np.ndarray, seed: int = 0) -> Circle:
    """Smallest circle enclosing the polygon (exact; Welzl's algorithm, iterative form).

    Runs on the convex hull's vertices in a seeded random order, so the result is
    deterministic.

    Notes
    -----
    The smallest enclosing circle of a polygon is that of its vertices, and of its convex
    hull. Welzl (1991) gives expected linear time.

    References
    ----------
    .. [1] Welzl, E. (1991). Smallest enclosing disks (balls and ellipsoids). LNCS 555, 359-370.
       doi:10.1007/BFb0038202

    Examples
    --------
    >>> c = minimum_enclosing_circle(np.array([[0, 0], [4, 0], [4, 2], [0, 2]], float))
    >>> round(c.x, 6), round(c.y, 6), round(c.r, 6)   # half the diagonal sqrt(20)/2
    (2.0, 1.0, 2.236068)
    """
    from labkit.shape._kernels import mec_kernel

    pts = convex_hull(xy)
    if len(pts) == 1:
        return Circle(float(pts[0, 0]), float(pts[0, 1]), 0.0)
    rng = np.random.default_rng(seed)
    pts = np.ascontiguousarray(pts[rng.permutation(len(pts))])
    cx, cy, r = mec_kernel(pts[:, 0].copy(), pts[:, 1].copy())
    return Circle(float(cx), float(cy), float(r))


def largest_inscribed_circle(xy: np.ndarray, seed_xy=None, tol: float | None = None) -> Circle:
    """Largest circle inside the polygon, to sub-pixel accuracy.

    A coarse seed (the maximum of a Euclidean distance transform of the rasterised polygon,
    or ``seed_xy`` if given) is refined by a shrinking-pattern search on the exact distance
    to the polygon's edges.

    Parameters
    ----------
    xy : (N, 2) array
        Closed polygon, counter-clockwise.
    seed_xy : sequence of (x, y), optional
        Starting centres (for instance distance-transform maxima of the grain's mask).
    tol : float, optional
        Final step of the search (default 1e-6 of the polygon's size).

    Notes
    -----
    The centre maximises :math:`d(p) = \\min_k \\mathrm{dist}(p, e_k)` over points inside
    the polygon; :math:`d` is 1-Lipschitz, so a pattern search whose step halves converges
    to a local maximum, and the distance-transform seed lies within one raster cell of the
    global one.

    Examples
    --------
    >>> sq = np.array([[0, 0], [4, 0], [4, 2], [0, 2]], float)
    >>> round(largest_inscribed_circle(sq).r, 6)
    1.0
    """
    xy = np.asarray(xy, float)
    span = float(np.ptp(xy, axis=0).max())
    if tol is None:
        tol = 1e-6 * span
    if seed_xy is None:
        seeds, cell = _raster_seeds(xy)
    else:
        seeds = np.atleast_2d(np.asarray(seed_xy, float))
        cell = max(span / 200.0, 0.5)
    from labkit.shape._kernels import inscribed_kernel

    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    best = None
    for s in seeds:
        cx, cy, r = inscribed_kernel(x, y, float(s[0]), float(s[1]), float(cell), float(tol))
        if best is None or r > best.r:
            best = Circle(float(cx), float(cy), float(r))
    return best


def _raster_seeds(xy: np.ndarray, n_cells: int = 160, k: int = 3):
    from skimage.draw import polygon as draw_polygon

    lo = xy.min(axis=0)
    span = float(np.ptp(xy, axis=0).max())
    cell = span / n_cells
    ij = (xy - lo) / cell + 2
    shape = (int(np.ceil(ij[:, 1].max())) + 3, int(np.ceil(ij[:, 0].max())) + 3)
    rr, cc = draw_polygon(ij[:, 1], ij[:, 0], shape)
    mask = np.zeros(shape, bool)
    mask[rr, cc] = True
    edt = ndimage.distance_transform_edt(mask)
    flat = np.argsort(edt.ravel())[::-1][: max(k * 8, 1)]
    seeds = []
    for f in flat:
        r, c = divmod(int(f), shape[1])
        p = np.array([c, r], float)
        if all(np.hypot(*(p - q)) > 4 for q in seeds):
            seeds.append(p)
        if len(seeds) >= k:
            break
    seeds = np.array(seeds)
    return (seeds - 2) * cell + lo, cell


def chebyshev_inradius(vertices: np.ndarray) -> Circle:
    """Largest inscribed circle of a convex polygon, exact, by linear programming.

    Maximise r subject to ``n_k . c + r <= n_k . v_k`` for every edge (outward unit normal
    ``n_k``). Degenerate polygons (a point or a segment) give r = 0.

    Examples
    --------
    >>> c = chebyshev_inradius(np.array([[0, 0], [4, 0], [4, 2], [0, 2]], float))
    >>> round(c.r, 9)
    1.0
    """
    from scipy.optimize import linprog

    v = np.asarray(vertices, float)
    if len(v) < 3 or abs(polygon_area(v)) < 1e-14 * max(np.ptp(v), 1.0) ** 2:
        c = v.mean(axis=0)
        return Circle(float(c[0]), float(c[1]), 0.0)
    if polygon_area(v) < 0:
        v = v[::-1]
    e = np.roll(v, -1, axis=0) - v
    n = np.column_stack([e[:, 1], -e[:, 0]])
    n /= np.hypot(n[:, 0], n[:, 1])[:, None]
    A = np.column_stack([n, np.ones(len(n))])
    bvec = (n * v).sum(axis=1)
    res = linprog([0, 0, -1], A_ub=A, b_ub=bvec, bounds=[(None, None)] * 2 + [(0, None)],
                  method="highs")
    x, y, r = res.x
    return Circle(float(x), float(y), float(r))


def fit_circle(xy: np.ndarray, iterations: int = 6) -> Circle:
    """Least-squares (geometric) circle through points: Kasa's algebraic fit refined by
    Gauss-Newton on the orthogonal distances.

    Examples
    --------
    >>> t = np.linspace(0, 1.0, 20)
    >>> c = fit_circle(np.column_stack([3 + 2 * np.cos(t), -1 + 2 * np.sin(t)]))
    >>> round(c.x, 6), round(c.y, 6), round(c.r, 6)
    (3.0, -1.0, 2.0)
    """
    from labkit.shape._kernels import fit_circle_kernel

    pts = np.asarray(xy, float)
    cx, cy, r, _ = fit_circle_kernel(np.ascontiguousarray(pts[:, 0]),
                                     np.ascontiguousarray(pts[:, 1]), iterations, 1)
    return Circle(float(cx), float(cy), float(r))


def min_area_rectangle(xy: np.ndarray) -> tuple[float, float, float]:
    """Minimum-area bounding rectangle (rotating calipers, OpenCV ``minAreaRect``).

    Returns ``(length, width, angle_rad)`` with length >= width.

    Examples
    --------
    >>> L, W, _ = min_area_rectangle(np.array([[0, 0], [4, 0], [4, 2], [0, 2]], float))
    >>> round(L, 9), round(W, 9)
    (4.0, 2.0)
    """
    import cv2

    (_, _), (w, h), ang = cv2.minAreaRect(np.asarray(xy, np.float32))
    return float(max(w, h)), float(min(w, h)), float(np.radians(ang))
