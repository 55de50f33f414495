"""Corner circles and Wadell roundness of a closed outline.

The method follows the computational geometry of Zheng & Hryciw (2015): find the convex
corners of the smoothed outline and fit a circle to each; R = mean corner radius /
inscribed radius. It differs where that method is known to be weak:

* the outline is a closed curve smoothed along its arc length (no seam, no polar
  r(theta) assumption);
* the fit tolerance follows the outline's own measured departure from a circle at the
  corner's scale (:func:`outline_departure`), with a floor relative to the grain's
  inscribed radius, so roughness and the waviness of a real rim are not cut into corners
  and R does not change with resolution (issue 17);
* a corner's extent is found by growing its arc from the curvature peak, on each side
  independently, while the points stay within a tolerance of one circle (so a corner
  that is a whole half circle, as at a stadium's end, is found whole, and a corner is not
  merged with the straight sides next to it);
* a corner circle may reach, and is capped at, the inscribed radius (a disc gives R = 1);
* the outline is smoothed at a fraction of the grain's size before corners are sought
  (surface roughness and texture are the third scale of shape, not corners);
* the grown arc's ends, where the tangent sides leave the circle by less than the
  tolerance, are trimmed before the final fit, which removes the radius bias of a
  tolerance-based fit; arcs split by one noisy point are merged (while one circle fits
  them in its largest and in its RMS distance: :data:`MERGE_RMS_FACTOR`), slivers dropped;
* an outline that one circle fits within those merge limits (RMS within the roughness's
  bound, without the merge's floor) and that has no low harmonic above the roughness is a
  rough disc, whatever corners its bumps made; one with such a harmonic at order k >= 3
  (a rounded polygon) and a rim smooth against it, but fewer than k corners, is searched
  again with the departure halved (:data:`POLYGON_REFITS`);
* a bump (the outline turns over an arc and back on its flanks) is not a corner, nor an
  arc whose trimmed remainder is a wiggle far sharper than the arc grown round it
  (:data:`NET_TURN`, :data:`TRIM_GUARD`);
* corners running along an artificial cut (watershed split of touching grains) are
  excluded (more than :data:`CUT_FRACTION` of the arc on the cut; a real corner that only
  reaches the cut at its ends, such as a split disc's round side, is kept).

Constants below are the method's only parameters; they are relative to r_inscribed.

References
----------
.. [1] Zheng, J. & Hryciw, R. D. (2015). Traditional soil particle sphericity, roundness and
   surface roughness by computational geometry. Geotechnique 65(6), 494-506.
   doi:10.1680/geot.14.P.192
.. [2] Wadell, H. (1932). Volume, shape, and roundness of rock particles. J. Geol. 40(5),
   443-451. doi:10.1086/623964
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from labkit.shape._kernels import (
    fit_circle_rms_kernel,
    window_fit_kernel,
)
from labkit.shape.contour import curvature_closed
from labkit.shape.geometry import Circle

__all__ = ["Corner", "corner_circles", "outline_departure", "outline_roughness",
           "roundness_from_corners",
           "CURVATURE_SMOOTHING", "CORNER_CURVATURE", "FIT_TOLERANCE", "FIT_TOLERANCE_PX",
           "CORNER_MAX_RADIUS", "CUT_FRACTION"]

#: Gaussian smoothing (std. dev. along the outline) of the curve used to *find* corners,
#: as a fraction of r_inscribed (only where to look: arcs are fitted to the outline; 0.12,
#: not 0.05, so that 1 px RMS rim roughness does not make a candidate of every bump).
CURVATURE_SMOOTHING = 0.12
#: A corner is a convex stretch whose smoothed curvature exceeds this many 1/r_inscribed
#: (Wadell: corners are sharper than the inscribed circle; a stadium's end is exactly 1).
CORNER_CURVATURE = 0.75
#: A corner with more than this fraction of its arc on (or within 2 px of) an artificial
#: cut is an artefact of the cut and excluded from R.
CUT_FRACTION = 0.1
#: Floor of the fit tolerance, fraction of r_inscribed (relative only: the contour's
#: pixel noise is in the measured departure, and a pixel floor would make R depend on
#: resolution; 0.004 keeps clean outlines at mean |R err| 0.003 at 70 px) ...
FIT_TOLERANCE = 0.004
#: ... and in pixels: none by default (a caller's ``noise`` replaces it).
FIT_TOLERANCE_PX = 0.0
#: A fitted circle larger than this many r_inscribed is not a corner; between 1 and this
#: it counts as r_inscribed (Wadell caps corner radii at the inscribed radius).
CORNER_MAX_RADIUS = 1.08
#: Running-mean window of the fit residuals (fraction of r_inscribed along the outline).
RESIDUAL_WINDOW = 0.0
#: ... and at least this long in pixels (the image noise is pixel-scale).
RESIDUAL_WINDOW_PX = 0.0
#: Neighbouring corners are one corner when a single circle fits both within this many
#: fit tolerances (an arc whose growth one noisy point stopped) ...
MERGE_TOLERANCE = 3.0
#: ... and the RMS distance of the points from that circle is at most this many times the
#: outline's roughness, the :data:`DEPARTURE_QUANTILE` quantile of the RMS distances from
#: their fitted circles of its windows of half-length :data:`DEPARTURE_SCALE` r_inscribed
#: (:func:`outline_roughness`) ... A largest distance is the tail of the roughness and
#: allows a systematic departure almost as large (rough rounded hexagons of R 0.65 at
#: 70 px: about +-1.8 px under a 2-3 px tolerance); an RMS adds them. Measured on rough
#: discs (1 px RMS, 70 px; benchmarks/shape_real_photos.py seed sets 1 / 2 and single
#: discs): a circle fitted to a grown or merged arc, up to the whole outline, leaves at most
#: 6.2 times that roughness (6.13); merged arcs of rough rounded hexagons and irregular grains of
#: R 0.55-0.9 that read as one circle leave 5-12 times it. Seed sets 1 / 2: rough rims mean
#: abs(R error) 0.043 / 0.066 without, 0.035 / 0.04996 with 7 (6.5: 0.035 / 0.051, 7.5:
#: 0.035 / 0.056); clean outlines unchanged.
MERGE_RMS_FACTOR = 7.0
#: ... or at most this fraction of r_inscribed (a smooth rim departs from one circle over
#: a whole side without being cut: skimage's coins, whose roughness is 0.001-0.003
#: r_inscribed, leave up to 0.019 r_inscribed at 1x and 0.031 at 3x on merged arcs. 0.02
#: keeps their mean R within 0.012 of what it is without the RMS test (0.891 / 0.857 at
#: 1x / 3x, 0.903 / 0.867 without); 0.019 reads 0.882 / 0.857, 0.018 0.877 / 0.850; 0.021
#: lets a textured grain of R 0.72 merge into one circle again (worst abs(R error) of
#: textured grains 0.278 instead of 0.157, seed set 2). A narrow margin: the coins' smooth
#: rims and rough grains' systematic departures overlap in RMS (0.015-0.031 r_inscribed).
MERGE_RMS_FLOOR = 0.02
#: Neighbouring corners at most this far apart along the outline (fraction of r_in) are
#: tried for a merge, across the gap, where the RMS distance is within the roughness's
#: bound alone (:data:`MERGE_RMS_FACTOR`, not the floor): a rough rim's bump can stop two
#: arcs a few points short of each other, and a stadium's rough end read as arcs of 66, 16
#: and 42 px for a 69 px end (R 0.70 for 1.00). Measured (benchmarks/shape_real_photos.py
#: conditions, 4 photos of 6 grains a set, 2026-12-24): rough rims 1 px RMS mean abs(R
#: error) on sets 2900 / 6100 / 7300 0.0343 / 0.0384 / 0.0639 -> 0.0343 / 0.0384 / 0.0519,
#: on six sets drawn for the check (41000-99900) 0.0616 -> 0.0568 and on four drawn after
#: the change was frozen (123400-159300) 0.0404 -> 0.0405; 2 px RMS (2900 / 6100 / 7300)
#: 0.1157 -> 0.1158; clean and textured grains unchanged; skimage's coins at 3x 0.852 ->
#: 0.858. With the floor also across a gap, a textured grain of R 0.78 merged into one
#: circle (set 123400).
MERGE_GAP = 0.1
#: Orders 2 to this of the outline's distance from one circle are tested before the whole
#: outline is taken as that circle (:func:`_one_circle`) ...
POLYGON_ORDERS = 10
#: ... and one of them whose power exceeds this many times the median power of the nine
#: is a shape (a rounded polygon, an ellipse), not roughness. Roughness's power in one
#: order is about exponentially distributed, its median ln 2 of its mean, so 10 medians
#: is about a 1 % false alarm over nine orders. Measured (1 px RMS roughness at 70 px,
#: 21-30 grains a shape): discs 2-8 medians, rounded hexagons of R 0.65 29-75, R 0.8
#: 5-59 (16 of 24 above 10), R 0.9 2-18, rounded octagons of R 0.7 4-44.
POLYGON_POWER = 10.0
#: ... except an order 2 alone of amplitude at most this fraction of r_in: a slight
#: ellipse (b / a >= 0.98, so R >= 0.98), which one circle reads within 0.02. A rough
#: disc's rim can carry such an order 2 by chance (set 195200 of the issue-17 benchmark,
#: photo 0: 0.49 px at 69 px, 31 medians), and was read as two corners, R 0.86 for 1.
ELLIPSE_AMPLITUDE = 0.01
#: Times the departure is halved and the corners sought again where the outline is a
#: shape at order k >= 3 (:func:`_polygon_order`) but fewer than k corners were found: a
#: rim made wavy by texture, or a small grain's pixel noise, widens the tolerance until an
#: arc grows round a smooth rounded polygon's corners (a textured hexagon of R 0.66 read
#: 1.00 as two arcs of 1.02 r_in) ...
POLYGON_REFITS = 3
#: ... where that order's amplitude is at least this many times the outline's roughness
#: (:func:`outline_roughness`). Chosen on every grain the refit changed without this
#: limit (benchmarks/shape_real_photos.py seed sets 1700, 2900, 6100, 7300, 8300, 9500,
#: 10300 and skimage's coins): at 15 and above, 11 textured grains read better and 1 worse
#: (by 0.012), 1 rough grain better, and two coins lower (0.95 -> 0.83, 1.00 -> 0.87:
#: smooth rims with a 1 % wave of order 3 or 4, corners in Wadell's sense); below 15 (ratios
#: 2.5-14.7), rough grains 12 worse and 6 better (a rough rim's own bumps become corners
#: once the tolerance is halved), textured ones 7 better and 2 worse. Order 2 is left out:
#: a grain read as one circle with a strong order 2 is a slight ellipse, whose R (b / a) is
#: near 1 (a coin at 3x read 1.00 -> 0.70 with it).
POLYGON_CONTRAST = 15.0
#: A corner boxed in by two others and turning less than this (radians) is a sliver.
MIN_FRAGMENT_TURN = 0.2
#: An arc turning less than this (radians) that starts where a corner at least
#: :data:`TAIL_RADIUS_RATIO` times sharper ends is that corner's tail, not a corner.
TAIL_TURN = 0.5
TAIL_RADIUS_RATIO = 1.25
#: Multiple of the expected overshoot sqrt(2 r tol) trimmed off each end of a grown arc
#: before the final fit (1 is the geometric estimate; 1.5 also drops the blurred tangent
#: transition, chosen on synthetic photos: bias +0.003 at 70 px instead of +0.005).
TRIM = 1.5
#: A corner's arc starts this long on each side of its curvature peak (fraction of r_in).
MIN_HALF_ARC = 0.04
#: Half-length (fraction of r_inscribed) of the windows along the outline over which its
#: departure from a circle is measured (:func:`outline_departure`): long enough to see
#: roughness and waviness, short enough that on a clean outline most windows lie within
#: one corner or one side.
DEPARTURE_SCALE = 0.2
#: The outline's departure is this quantile of its windows' departures (a low one:
#: roughness is everywhere, the transitions between corners and sides are not).
DEPARTURE_QUANTILE = 0.25
#: A corner's arc is one circle while no point strays from it by more than this many
#: times the outline's departure at the corner's scale. Chosen on the issue-17 benchmark
#: (benchmarks/shape_real_photos.py): 2 reads skimage's coins R 0.76 / 0.79 (1x / 3x), 3
#: 0.82 / 0.84, 4 0.88 / 0.89; rough rims (1 px RMS) 0.057, 0.054, 0.088 and textured
#: grains 0.045, 0.045, 0.082 mean |R err|; clean ones 0.002 for all three. Re-checked
#: with round 2's bump and trim checks (seed sets 1 / 2): 2 reads coins 0.81 / 0.82, rough
#: rims 0.060 / 0.080, texture 0.042 / 0.037; 3 reads 0.90 / 0.87, 0.043 / 0.066,
#: 0.029 / 0.022; 4 reads 0.90 / 0.90, 0.069 / 0.074, 0.063 / 0.024.
DEPARTURE_FACTOR = 3.0
#: Windows are centred every this many points (the departure is a robust statistic).
DEPARTURE_STRIDE = 4
#: A corner's scale, the half-length at which its tolerance is read: this many times its
#: radius of curvature at the peak (about the half-arc of a corner turning 60 deg), kept
#: between :data:`CORNER_SCALE_MIN` and :data:`CORNER_SCALE_MAX` r_inscribed. Away from
#: the measured scale the departure is taken to scale as h^2, as the sagitta of a
#: curvature error does (measuring it at long scales would count a clean outline's
#: corners and sides; at short ones, the outline is smoothed).
CORNER_SCALE = 0.5
#: The power of h in that scaling.
DEPARTURE_EXPONENT = 2.0
#: (0.4 reads skimage's coins 0.01-0.03 rounder but merges the corners of textured
#: hexagons of R 0.7, whose outline is within 3 px of a circle at 70 px.)
CORNER_SCALE_MAX = 0.3
CORNER_SCALE_MIN = 0.15
#: A corner must bulge from its chord by at least this many fit tolerances (a short arc
#: on a rough side fits a circle of almost any radius within the tolerance).
MIN_SAGITTA = 1.5
#: A corner turns the outline: from just before its arc to just after it (chords over
#: :data:`NET_TURN_REACH` of the arc's length), the outline must turn by at least this
#: fraction of the arc's own turn (chords over 0.1 of its length inside its ends). A bump
#: on a rim (roughness, a burr, a nick's edge) turns the outline and turns it back on its
#: flanks. Measured (benchmarks/shape_real_photos.py, with the other round-2 changes):
#: skimage's coins at 3x R 0.826 without, 0.867 with; textured grains, seed set 1, mean
#: abs(R error) 0.045 without, 0.029 with; clean and rough rims unchanged (0.7: the same
#: within 0.003). A bump on a round rim is not caught (the rim's own turn adds to both).
NET_TURN = 0.5
NET_TURN_REACH = 0.5
#: The arc left after the trim must fit a circle at least 1 / TRIM_GUARD as large as the
#: grown arc's; a much sharper remainder is a wiggle of a rough rim that the grown arc
#: happened to end on, not a corner (rough rims, 1 px RMS at 70 px: mean abs(R error)
#: 0.055 / 0.080 without, 0.043 / 0.066 with, on the two seed sets of
#: benchmarks/shape_real_photos.py; 1.75-2.5 within 0.01 of that; clean outlines unchanged).
TRIM_GUARD = 2.0


@dataclass(frozen=True)
class Corner:
    """One corner circle: centre (x, y), the radius R uses ``r`` (the fitted radius
    ``r_fit`` capped at r_inscribed), and the outline indices it spans."""

    x: float
    y: float
    r: float
    start: int
    stop: int
    excluded: bool = False
    r_fit: float = float("nan")
    #: the fit tolerance its arc was grown with (pixels)
    tol: float = float("nan")


def _take(xy, lo, hi):
    n = len(xy)
    idx = np.arange(lo, hi + 1) % n
    return xy[idx]


def _max_residual(pts, w=1):
    """Largest local-mean distance of the points from their fitted circle (a running mean
    over ``w`` points, so that one noisy point need not end a corner)."""
    worst, _, circ = _fit_rms(pts, w)
    return worst, circ


def _fit_rms(pts, w=1):
    """:func:`_max_residual` and the RMS distance of the points from the circle."""
    cx, cy, r, worst, rms = fit_circle_rms_kernel(np.ascontiguousarray(pts[:, 0]),
                                                  np.ascontiguousarray(pts[:, 1]), 4, w)
    return float(worst), float(rms), Circle(float(cx), float(cy), float(r))


def outline_roughness(xy: np.ndarray, ds: float, r_in: float,
                      scale: float = DEPARTURE_SCALE) -> float:
    """RMS roughness of the outline about circles over arcs of half-length ``scale r_in``:
    the :data:`DEPARTURE_QUANTILE` quantile of the RMS distances of the windows' points from
    their fitted circles (the windows of :func:`outline_departure`; pixels, 0 when a window
    would be longer than the outline).

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 1000, endpoint=False)
    >>> circle = np.column_stack([50 * np.cos(t), 50 * np.sin(t)])
    >>> outline_roughness(circle, 2 * np.pi * 50 / 1000, 50.0) < 1e-9
    True
    """
    return _window_quantile(xy, ds, r_in, scale, 1)


def _window_quantile(xy, ds, r_in, scale, col):
    """The :data:`DEPARTURE_QUANTILE` quantile over the outline's windows of half-length
    ``scale r_in`` of their circle fits' largest (``col`` 0) or RMS (1) distance; 0 when a
    window would be longer than the outline."""
    n = len(xy)
    half = max(int(round(scale * r_in / ds)), 2)
    if 2 * half + 1 > n:
        return 0.0
    d = window_fit_kernel(np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]),
                          half, DEPARTURE_STRIDE)
    return float(np.quantile(d[:, col], DEPARTURE_QUANTILE))


def outline_departure(xy: np.ndarray, ds: float, r_in: float,
                      scale: float = DEPARTURE_SCALE) -> float:
    """How far the outline departs from a circle over arcs of half-length ``scale r_in``.

    A circle is fitted to every window of the outline of that half-length (centred every
    :data:`DEPARTURE_STRIDE` points) and the largest distance of the window's points from
    it is taken; the departure is the :data:`DEPARTURE_QUANTILE` quantile of those.

    Parameters
    ----------
    xy : (N, 2) array
        Equally spaced closed outline, points ``ds`` apart (pixels).
    ds : float
        Spacing of the points (pixels).
    r_in : float
        Inscribed radius (pixels).
    scale : float
        Half-length of the windows, fraction of ``r_in``.

    Returns
    -------
    float
        Departure in pixels (0 when a window would be longer than the outline).

    Notes
    -----
    A clean outline departs from a circle only where a corner meets a side, so the low
    quantile is the contour's noise (about 0.03 px on a synthetic photo at 70 px inscribed
    radius); surface roughness and the broad waviness of a real rim are everywhere, and
    raise it (1 px RMS roughness at 70 px: about 0.45 px). Measured in pixels on the
    outline itself, it scales with the image, so a tolerance taken from it does not change
    with resolution.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 1000, endpoint=False)
    >>> circle = np.column_stack([50 * np.cos(t), 50 * np.sin(t)])
    >>> outline_departure(circle, 2 * np.pi * 50 / 1000, 50.0) < 1e-9
    True
    """
    return _window_quantile(xy, ds, r_in, scale, 0)


def corner_circles(xy: np.ndarray, ds: float, r_in: float, cut=None,
                   noise: float | None = None, departure: float | None = None,
                   _refits: int = 0, _whole=None) -> list[Corner]:
    """Corner circles of an equally spaced, lightly smoothed closed outline.

    Parameters
    ----------
    xy : (N, 2) array
        Counter-clockwise outline, points ``ds`` apart.
    ds : float
        Spacing of the points (outline units).
    r_in : float
        Inscribed radius (outline units).
    cut : (N,) bool array, optional
        Points on or next to an artificial cut (a watershed split between touching grains);
        corners touching them are returned with ``excluded=True``.
    noise : float, optional
        Noise of the outline in its units (pixels): the floor of the fit tolerance
        (default :data:`FIT_TOLERANCE_PX`).
    departure : float, optional
        :func:`outline_departure` of ``xy`` (pixels), when the caller has it already.

    Returns
    -------
    list of Corner
        In order along the outline; ``r`` is the radius R uses (capped at ``r_in``),
        ``r_fit`` the fitted one.

    Notes
    -----
    A corner's arc grows from its curvature peak while none of its points is farther from
    the fitted circle than

    tol = max(floor, F d (h / h_0)^2),

    where d is the outline's own departure from a circle over half-length
    h_0 = DEPARTURE_SCALE r_in (:func:`outline_departure`), F = DEPARTURE_FACTOR,
    h = CORNER_SCALE / kappa_peak (kept within CORNER_SCALE_MIN and CORNER_SCALE_MAX r_in) the
    corner's scale, and floor = max(FIT_TOLERANCE r_in, noise). A clean outline keeps the
    floor; roughness and the waviness of a real rim widen the tolerance in proportion to
    themselves, so they are not cut into corners, and R does not change with resolution.
    An arc whose fitted circle exceeds CORNER_MAX_RADIUS r_in, lies outside the outline or
    bulges from its chord by less than MIN_SAGITTA tolerances is not a corner; the same
    radius and side limits hold for two corners merged into one. The corners found are then
    replaced by one circle where the whole outline is a rough disc (:func:`_one_circle`),
    or sought again with the departure halved where it is a smooth rounded polygon with
    fewer corners than its order (:data:`POLYGON_REFITS`, :data:`POLYGON_CONTRAST`).
    """
    n = len(xy)
    kap = curvature_closed(xy, CURVATURE_SMOOTHING * r_in / ds, ds)
    thr = CORNER_CURVATURE / r_in
    left, right = np.roll(kap, 1), np.roll(kap, -1)
    cand = np.nonzero((kap > thr) & (kap >= left) & (kap > right))[0]
    cand = cand[np.argsort(-kap[cand])]
    floor = max(FIT_TOLERANCE * r_in, FIT_TOLERANCE_PX if noise is None else noise)
    if departure is None:
        departure = outline_departure(xy, ds, r_in) if len(cand) else 0.0
    dep = DEPARTURE_FACTOR * departure
    taken = np.zeros(n, bool)
    m0 = max(int(np.ceil(MIN_HALF_ARC * r_in / ds)), 2)
    w = max(int(round(max(RESIDUAL_WINDOW * r_in, RESIDUAL_WINDOW_PX) / ds)), 1)
    corners = []
    for c in cand:
        if taken[c]:
            continue
        lo, hi = c - m0, c + m0
        # do not start inside another corner
        while taken[lo % n] and lo < c:
            lo += 1
        while taken[hi % n] and hi > c:
            hi -= 1
        if hi - lo < 4:
            continue
        # the tolerance is read at the corner's own scale, fixed while its arc grows (a
        # tolerance growing with the arc would let it run on along the sides)
        h = min(max(CORNER_SCALE / (kap[c] * r_in), CORNER_SCALE_MIN), CORNER_SCALE_MAX)
        tol = max(floor, dep * (h / DEPARTURE_SCALE) ** DEPARTURE_EXPONENT)
        res, circ = _max_residual(_take(xy, lo, hi), w)
        step_l = step_r = max((hi - lo) // 4, 1)
        grow_l = grow_r = True
        while grow_l or grow_r:
            if hi - lo + 1 >= n:
                break
            if grow_l:
                new = lo - step_l
                ok = new > hi - n and not taken[np.arange(new, lo) % n].any()
                if ok:
                    r2, c2 = _max_residual(_take(xy, new, hi), w)
                    ok = r2 <= tol
                if ok:
                    lo, circ = new, c2
                    step_l = max((hi - lo) // 6, 1)
                elif step_l > 1:
                    step_l //= 2
                else:
                    grow_l = False
            if grow_r:
                new = hi + step_r
                ok = new < lo + n and not taken[np.arange(hi + 1, new + 1) % n].any()
                if ok:
                    r2, c2 = _max_residual(_take(xy, lo, new), w)
                    ok = r2 <= tol
                if ok:
                    hi, circ = new, c2
                    step_r = max((hi - lo) // 6, 1)
                elif step_r > 1:
                    step_r //= 2
                else:
                    grow_r = False
        if TRIM > 0 and hi - lo + 1 < n:
            # the grown arc overshoots onto the straight sides by about sqrt(2 r tol) at
            # each end (where a tangent leaves the circle by tol): refit without it
            k = int(round(TRIM * np.sqrt(2.0 * circ.r * tol) / ds))
            if hi - lo - 2 * k >= 6:
                _, trimmed = _max_residual(_take(xy, lo + k, hi - k), 1)
                if trimmed.r * TRIM_GUARD < circ.r:
                    # what is left of the arc is a wiggle, far sharper than the arc grown
                    # round it: a bump of a rough rim between two corners, not a corner
                    continue
                circ = trimmed
        idx = np.arange(lo, hi + 1) % n
        if (circ.r > CORNER_MAX_RADIUS * r_in or not _inside(xy, c, circ)
                or _sagitta(_take(xy, lo, hi)) < MIN_SAGITTA * tol
                or _is_bump(xy, lo, hi)):
            continue
        taken[idx] = True
        excluded = False
        if cut is not None:
            # a corner made by the cut runs along it for a good part of its arc (measured:
            # 30-66 % of it, the mask being 2 px wider than the cut); a real corner grown
            # up to the cut only touches it at its ends (a split disc's round side: 2-3 %)
            excluded = float(cut[idx].mean()) > CUT_FRACTION
        corners.append(Corner(circ.x, circ.y, min(circ.r, r_in), int(lo % n), int(hi % n),
                              excluded, circ.r, tol))
    corners.sort(key=lambda k: k.start)
    whole = _whole or _WholeOutline(xy, ds, r_in, w)
    corners = _merge_adjacent(xy, corners, w, r_in, floor, whole)
    corners = _drop_fragments(corners, n, ds)
    one = _one_circle(corners, r_in, floor, whole)
    if one is not corners or _refits >= POLYGON_REFITS or (cut is not None and cut.any()):
        return one
    k, amp = whole.polygon
    if (k >= 3 and sum(not c.excluded for c in corners) < k and dep > 0
            and amp >= POLYGON_CONTRAST * whole.roughness):
        return corner_circles(xy, ds, r_in, cut, noise, departure / 2, _refits + 1, whole)
    return corners


class _WholeOutline:
    """What the corner search reads of the whole outline, each computed once when first
    asked for: its roughness (:func:`outline_roughness`), one circle fitted to all of it
    (:func:`_fit_rms`: largest and RMS distance, circle) and its strongest shape harmonic
    about that circle (:func:`_polygon_order`). None depends on the fit tolerance, so a
    polygon refit of the same outline reuses them."""

    def __init__(self, xy, ds, r_in, w):
        self.xy, self.ds, self.r_in, self.w = xy, ds, r_in, w

    @cached_property
    def roughness(self):
        return outline_roughness(self.xy, self.ds, self.r_in)

    @cached_property
    def fit(self):
        return _fit_rms(self.xy, self.w)

    @cached_property
    def polygon(self):
        return _polygon_order(self.xy, self.fit[2], amplitude=True)

    @cached_property
    def slight_ellipse(self):
        """Whether the outline's only shape about its circle is an order 2 of amplitude at
        most :data:`ELLIPSE_AMPLITUDE` r_in, with every order 3 to :data:`POLYGON_ORDERS` at
        most half that: an ellipse of b / a >= 1 - 2 ELLIPSE_AMPLITUDE, whose
        R is that close to 1, not a polygon."""
        k, amp = self.polygon
        if k != 2 or amp > ELLIPSE_AMPLITUDE * self.r_in:
            return False
        higher = _harmonic_amplitudes(self.xy, self.fit[2])[3:POLYGON_ORDERS + 1]
        return bool(np.all(higher <= 0.5 * ELLIPSE_AMPLITUDE * self.r_in))

    def rms_bound(self, floor):
        """The largest RMS distance from one circle that the outline's roughness allows
        a merge (:data:`MERGE_RMS_FACTOR` roughnesses, at least ``floor``)."""
        return max(MERGE_RMS_FACTOR * self.roughness, floor)


def _one_circle(corners, r_in, floor, whole):
    """The corners, or one circle for the whole outline where it is a rough disc.

    Corners grown on a rough disc can stop at the roughness's larger bumps and leave small
    "corners" between them (1 px RMS roughness at 70 px: single discs read R 0.63-0.79 on
    5 of 20 seeds, benchmark discs 0.63-0.98). Where one circle fits the whole outline
    within the limits of a merge (largest distance within :data:`MERGE_TOLERANCE` of the
    corners' largest tolerance, radius at most :data:`CORNER_MAX_RADIUS` r_in, RMS distance
    within :data:`MERGE_RMS_FACTOR` roughnesses) and no low harmonic of its departure stands
    above the roughness (:func:`_polygon_order`), the outline is that circle.

    The merge's floor of :data:`MERGE_RMS_FLOOR` r_in is not applied: it is there for a
    smooth rim's departure over a side, and over a whole outline it passed smooth rounded
    polygons (textured grains of R 0.71-0.85 read 1). The harmonic test is there because
    the RMS alone passed rough rounded hexagons of R 0.65 as discs (2 of 12 seeds; their
    whole outline leaves 5.9-11.2 roughnesses, discs 3.2-6.1). Not for a grain with a
    corner on an artificial cut, which is not a whole outline.
    """
    n = len(whole.xy)
    if not corners or any(k.excluded for k in corners) or (
            len(corners) == 1 and (corners[0].stop - corners[0].start + 1) % n == 0):
        return corners
    res, rms, c = whole.fit
    tol = max(k.tol for k in corners)
    if (res <= MERGE_TOLERANCE * tol and c.r <= CORNER_MAX_RADIUS * r_in
            and rms <= whole.rms_bound(floor)
            and (not whole.polygon[0] or whole.slight_ellipse)):
        return [Corner(c.x, c.y, min(c.r, r_in), 0, n - 1, False, c.r, tol)]
    return corners


def _polygon_order(xy, c, amplitude=False):
    """The order of the outline's strongest harmonic about the circle ``c`` where it is a
    shape, else 0 (with ``amplitude``: the pair, the amplitude in the outline's units).

    The outline's distance from ``c`` along its equally spaced points is a shape at order
    k (2 to :data:`POLYGON_ORDERS`) when that order's power is more than
    :data:`POLYGON_POWER` times the median power of those orders: the signature of a
    rounded polygon or an ellipse, which roughness spreads over every order.
    """
    a = _harmonic_amplitudes(xy, c)
    hi = min(POLYGON_ORDERS, len(a) - 1)
    k, amp = 0, 0.0
    if hi >= POLYGON_ORDERS:
        band = a[2:hi + 1] ** 2
        j = int(np.argmax(band))
        if band[j] > POLYGON_POWER * float(np.median(band)):
            k, amp = j + 2, float(a[j + 2])
    return (k, amp) if amplitude else k


def _harmonic_amplitudes(xy, c):
    """Amplitude of each order of the outline's distance from the circle ``c`` along its
    equally spaced points (index = order; the outline's units)."""
    d = np.hypot(xy[:, 0] - c.x, xy[:, 1] - c.y) - c.r
    return 2.0 * np.abs(np.fft.rfft(d - d.mean())) / len(d)


def _turn(xy, lo, hi, a0, a1, b0, b1):
    """Turn (radians) of the outline from the chord a0 -> a1 to the chord b0 -> b1 (indices
    round an arc lo..hi), accumulated along the outline, so more than half a turn is read
    as such."""
    n = len(xy)
    first, last = min(a0, lo), max(b1, hi)
    pts = xy[np.arange(first, last + 1) % n]
    seg = np.diff(pts, axis=0)
    ang = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    a = pts[a1 - first] - pts[a0 - first]
    b = pts[b1 - first] - pts[b0 - first]

    def wrap(t):
        return (t + np.pi) % (2 * np.pi) - np.pi

    ia, ib = a0 - first, b1 - first - 1
    return float(ang[ib] - ang[ia] + wrap(np.arctan2(b[1], b[0]) - ang[ib])
                 - wrap(np.arctan2(a[1], a[0]) - ang[ia]))


def _is_bump(xy, lo, hi):
    """Whether the arc lo..hi is a bump on the rim rather than a corner: the outline
    turns over the arc (chords just inside its ends) and turns back on its flanks, so
    from just before the arc to just after it (chords over :data:`NET_TURN_REACH` of its
    length) it turns by less than :data:`NET_TURN` of the arc's own turn."""
    n = len(xy)
    L = hi - lo
    m = max(int(round(NET_TURN_REACH * L)), 2)
    m = min(m, (n - L - 2) // 2)
    k = max(int(round(0.1 * L)), 1)
    if m < 2 or L < 2 * k + 2:
        return False
    own = _turn(xy, lo, hi, lo, lo + k, hi - k, hi)
    if own <= 0:
        return False
    net = _turn(xy, lo, hi, lo - m, lo, hi, hi + m)
    return net < NET_TURN * own


def _sagitta(pts):
    """Largest distance of an arc's points from the chord through its ends."""
    a, b = pts[0], pts[-1]
    ch = b - a
    L = float(np.hypot(*ch))
    if L < 1e-12:
        return float(np.hypot(*(pts - a).T).max())
    return float(np.abs(ch[0] * (pts[:, 1] - a[1]) - ch[1] * (pts[:, 0] - a[0])).max() / L)


def _inside(xy, c, circ):
    """Whether the circle lies on the inner side of the outline at point ``c`` (a convex
    corner)."""
    n = len(xy)
    c %= n
    mid = xy[c]
    nrm = np.array([-(xy[(c + 1) % n, 1] - xy[c - 1, 1]), xy[(c + 1) % n, 0] - xy[c - 1, 0]])
    return bool(np.dot([circ.x - mid[0], circ.y - mid[1]], nrm) > 0)


def _drop_fragments(corners, n, ds):
    """Drop slivers left between two grown corners (an arc turning less than
    :data:`MIN_FRAGMENT_TURN` with a corner on either side)."""
    if len(corners) < 2:
        return corners
    keep = []
    for i, c in enumerate(corners):
        prev, nxt = corners[i - 1], corners[(i + 1) % len(corners)]
        span = ((c.stop - c.start) % n + 1) * ds
        after_prev = (c.start - prev.stop) % n <= 2
        before_next = (nxt.start - c.stop) % n <= 2
        turn = span / max(c.r, 1e-300)
        if after_prev and before_next and turn < MIN_FRAGMENT_TURN:
            continue
        # the tail of a corner (where it eases into a straight side, noise can end its arc
        # early): a flatter arc, turning little, right next to a sharper corner
        if turn < TAIL_TURN and any(
                adj and nb is not c and nb.r * TAIL_RADIUS_RATIO < c.r
                for adj, nb in ((after_prev, prev), (before_next, nxt))):
            continue
        keep.append(c)
    return keep


def _merge_adjacent(xy, corners, w, r_in, floor, whole):
    """Join neighbouring corners that one circle fits (an arc split by noise: largest
    distance within :data:`MERGE_TOLERANCE` tolerances, RMS distance within
    :data:`MERGE_RMS_FACTOR` roughnesses or :data:`MERGE_RMS_FLOOR` r_in), when that circle
    is still a corner (at most :data:`CORNER_MAX_RADIUS` r_in, on the inner side)."""
    n = len(xy)
    changed = True
    while changed and len(corners) > 1:
        changed = False
        for i in range(len(corners)):
            a, b = corners[i], corners[(i + 1) % len(corners)]
            if a is b:
                break
            gap = (b.start - a.stop) % n
            if gap > max(2, MERGE_GAP * r_in / whole.ds) or a.excluded != b.excluded:
                continue
            lo = a.start
            hi = a.start + ((b.stop - a.start) % n)
            if hi - lo + 1 >= n:
                continue
            res, rms, c = _fit_rms(_take(xy, lo, hi), w)
            tol = max(a.tol, b.tol)
            if res > MERGE_TOLERANCE * tol:
                continue
            # across a gap the arcs were parted by something on the rim, so the rim's own
            # roughness bounds the merge (the floor is for a smooth rim's departure over a
            # side, which parts no arcs)
            bound = whole.rms_bound(floor)
            if rms > (max(bound, MERGE_RMS_FLOOR * r_in) if gap <= 2 else bound):
                continue
            # the merged arc is a new corner: the same limits as a grown one
            if c.r > CORNER_MAX_RADIUS * r_in or not _inside(xy, (lo + hi) // 2, c):
                continue
            merged = Corner(c.x, c.y, min(c.r, r_in), a.start, b.stop, a.excluded, c.r, tol)
            keep = [k for j, k in enumerate(corners) if j not in (i, (i + 1) % len(corners))]
            corners = sorted(keep + [merged], key=lambda k: k.start)
            changed = True
            break
    return corners


def roundness_from_corners(corners: list[Corner], r_in: float) -> float:
    """Wadell roundness: mean radius of the (not excluded) corner circles / r_inscribed,
    each radius capped at r_inscribed, so 0 < R <= 1.

    With no corner at all (possible only for a nearly circular outline whose curvature
    never exceeds the threshold) R = 1.

    Examples
    --------
    >>> roundness_from_corners([Corner(0, 0, 2.0, 0, 1), Corner(0, 0, 4.0, 2, 3)], 10.0)
    0.3
    """
    rs = [min(k.r, r_in) for k in corners if not k.excluded]
    if not rs:
        return float("nan") if corners else 1.0
    return float(np.mean(rs) / r_in)
