"""Apex, footprint and flank bands of a pile's upper surface profile, and the measurement
of the angle of repose from it (:func:`measure_profile`), shared by photos and model piles."""

from __future__ import annotations

import math

import numpy as np

from labkit.errors import ComputationError, InputError
from labkit.repose.fit import robust_line_fit
from labkit.repose.result import ReposeResult

__all__ = ["measure_profile", "silhouette_profile", "DEFAULT_BAND", "CROWN_FRACTION",
           "DIFF_LIMIT_DEG", "TOE_FRACTION", "MIN_BAND_POINTS"]

#: Height band of the flank fit, fractions of the pile height. The thesis draws its line
#: "near the mid-height of the slope" (sec. 5.3); 25-75 % is the band of the LAMMPS
#: reference (shared/peers/analyze_pile.py).
DEFAULT_BAND = (0.25, 0.75)
#: The crown is the part of the profile at or above this fraction of the height; the flanks
#: lie outside its outermost points, so a crater dug by the falling stream is not a flank
#: (same rule as shared/peers/analyze_pile.py).
CROWN_FRACTION = 0.9
#: The footprint ends where the surface comes down to this fraction of the height above
#: the base (0: anything strictly above the base belongs to the pile; lone grains are cut
#: off by the gap that separates them from it).
TOE_FRACTION = 0.0
#: Left and right angles further apart than this are flagged (project choice; the thesis
#: averages the two sides without a stated limit).
DIFF_LIMIT_DEG = 5.0
#: Fewest profile points a flank band must hold to be fitted.
MIN_BAND_POINTS = 5


def _moving_average(v, k):
    if k <= 1:
        return v.copy()
    pad = k // 2
    vp = np.pad(v, pad, mode="edge")
    c = np.cumsum(np.insert(vp, 0, 0.0))
    return (c[k:] - c[:-k])[: v.size] / k


def _validate(x, y, band, base_y, source):
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise InputError(f"x and y must have the same length, got {x.size} and {y.size}",
                         file=source, field="profile")
    if x.size < 10:
        raise InputError(f"a profile needs at least 10 points, got {x.size}", file=source,
                         field="profile")
    if not np.all(np.isfinite(x)):
        raise InputError("profile x must be finite", file=source, field="x")
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise InputError(f"band must be two fractions (lo, hi), got {band!r}",
                         field="band") from None
    if not (0.0 <= lo < hi <= 1.0):
        raise InputError(f"band must satisfy 0 <= lo < hi <= 1, got ({lo}, {hi})",
                         field="band")
    if base_y is not None and not math.isfinite(float(base_y)):
        raise InputError(f"base_y must be a finite number, got {base_y!r}", field="base_y")
    order = np.argsort(x, kind="stable")
    return x[order], y[order], (lo, hi)


def measure_profile(x, y, *, band=DEFAULT_BAND, base_y=None, unit: str = "m",
                    smooth: float | None = None, diff_limit_deg: float = DIFF_LIMIT_DEG,
                    source: str = "profile", warnings=(), inputs=None) -> ReposeResult:
    """Measure the angle of repose from a pile's upper surface profile.

    Parameters
    ----------
    x, y : array_like
        Surface height ``y`` at abscissa ``x`` (same length unit, ``y`` up). ``NaN`` in ``y``
        marks "no surface" (outside the pile). Need not be sorted.
    band : (float, float)
        Height band of the flank fit as fractions of the pile height (default 0.25, 0.75).
    base_y : float, optional
        Level of the base (plate). Default: the lowest point of the profile.
    unit : str
        Name of the length unit, carried into the result.
    smooth : float, optional
        Width (x units) of the moving average used only to locate the band limits; the fit
        uses the raw points. Default 2 % of the footprint width.
    diff_limit_deg : float
        Left-right difference above which ``diff_flag`` is set.
    source : str
        Name of the input, for messages and provenance.

    Returns
    -------
    ReposeResult

    Raises
    ------
    InputError
        The profile has no height or a flank has too few points in the band.

    Notes
    -----
    Apex: the highest point; height ``H = y_apex - base_y``. Footprint: the contiguous run of
    points around the apex with ``y - base_y > TOE_FRACTION * H`` (0); its ends are the toes and
    ``D = x_toe_right - x_toe_left``. Crown: points with ``y - base_y >= max(0.9, hi) H``; each
    flank lies between its toe and the crown. The band limits are the x where the smoothed
    flank first reaches ``lo H`` and last stays below ``hi H``; every raw point between them
    is fitted (choosing by x, not by each point's own height, keeps the roughness from
    flattening the fit). Angle = ``atan(|slope|)`` of a Huber line fit
    (:func:`robust_line_fit`); ``mean = (left + right) / 2`` as in thesis sec. 5.3;
    cross-check ``atan(2H / D)``.

    Examples
    --------
    A symmetric 30-degree wedge, 1 m high:

    >>> import numpy as np
    >>> x = np.linspace(-2.0, 2.0, 401)
    >>> y = np.clip(1.0 - np.abs(x) * np.tan(np.radians(30.0)), 0.0, None)
    >>> r = measure_profile(x, y, base_y=0.0)
    >>> round(r.left_deg, 6), round(r.right_deg, 6), round(r.height, 6)
    (30.0, 30.0, 1.0)
    """
    x, y, (lo, hi) = _validate(x, y, band, base_y, source)
    warn = list(warnings)
    finite = np.isfinite(y)
    if not finite.any():
        raise InputError("the profile has no surface points", file=source, field="profile")
    base = float(np.nanmin(y)) if base_y is None else float(base_y)
    h = np.where(finite, y - base, -np.inf)
    i_apex = int(np.argmax(h))
    height = float(h[i_apex])
    if not height > 0:
        raise InputError("the profile has no height above the base", file=source,
                         field="profile")
    covered = h > TOE_FRACTION * height
    # footprint: contiguous covered run around the apex (lone grains beyond a gap excluded)
    gaps = np.flatnonzero(~covered)
    left_gaps, right_gaps = gaps[gaps < i_apex], gaps[gaps > i_apex]
    i0 = int(left_gaps[-1]) + 1 if left_gaps.size else 0
    i1 = int(right_gaps[0]) - 1 if right_gaps.size else x.size - 1
    xs, hs = x[i0:i1 + 1], h[i0:i1 + 1]
    toe_l, toe_r = float(xs[0]), float(xs[-1])
    width = toe_r - toe_l
    if width <= 0:
        raise InputError("the pile has no width on the base", file=source, field="profile")
    crown_level = max(CROWN_FRACTION, hi) * height
    crown = np.flatnonzero(hs >= crown_level)
    c0, c1 = int(crown[0]), int(crown[-1])
    if smooth is None:
        smooth = 0.02 * width
    dx = float(np.median(np.diff(xs))) if xs.size > 1 else 1.0
    k = max(1, int(round(smooth / dx)) | 1)
    sm = _moving_average(hs, k)
    lo_h, hi_h = lo * height, hi * height

    def flank(side):
        if side == "left":
            idx = np.arange(0, c0)
            seg = sm[idx]
            a = np.flatnonzero(seg >= lo_h)
            b = np.flatnonzero(seg <= hi_h)
            if a.size == 0 or b.size == 0:
                return None
            ia, ib = idx[a[0]], idx[b[-1]]
        else:
            idx = np.arange(c1 + 1, xs.size)
            seg = sm[idx]
            a = np.flatnonzero(seg <= hi_h)
            b = np.flatnonzero(seg >= lo_h)
            if a.size == 0 or b.size == 0:
                return None
            ia, ib = idx[a[0]], idx[b[-1]]
        if ib - ia + 1 < MIN_BAND_POINTS:
            return None
        return robust_line_fit(xs[ia:ib + 1], hs[ia:ib + 1] + base)

    fits = {}
    for side in ("left", "right"):
        f = flank(side)
        if f is None:
            raise InputError(f"the {side} flank has fewer than {MIN_BAND_POINTS} profile points"
                             f" between {lo:g} and {hi:g} of the height", file=source,
                             field="profile")
        fits[side] = f
    lf, rf = fits["left"], fits["right"]
    if lf.slope <= 0:
        warn.append("left flank does not rise towards the apex")
    if rf.slope >= 0:
        warn.append("right flank does not fall away from the apex")
    left, right = lf.angle_deg, rf.angle_deg
    if not (math.isfinite(left) and math.isfinite(right)):
        raise ComputationError(f"{source}: flank fit did not converge")
    diff = abs(left - right)
    if diff > diff_limit_deg:
        warn.append(f"left and right angles differ by {diff:.1f} deg (> {diff_limit_deg:g})")
    fitted_w = float("nan")
    if lf.slope != 0 and rf.slope != 0:
        fitted_w = (base - rf.intercept) / rf.slope - (base - lf.intercept) / lf.slope
    info = {"smooth": float(smooth), "toe_fraction": TOE_FRACTION,
            "crown_fraction": crown_level / height, "diff_limit_deg": float(diff_limit_deg),
            "n_profile_points": int(x.size)}
    info.update(inputs or {})
    return ReposeResult(
        left_deg=left, right_deg=right, mean_deg=0.5 * (left + right),
        left_se_deg=lf.angle_se_deg, right_se_deg=rf.angle_se_deg,
        mean_se_deg=0.5 * math.hypot(lf.angle_se_deg, rf.angle_se_deg),
        left_right_diff_deg=diff, diff_flag=bool(diff > diff_limit_deg), height=height,
        base_width=width, cross_check_deg=math.degrees(math.atan2(2.0 * height, width)),
        fitted_base_width=float(fitted_w), apex_x=float(x[i_apex]), apex_y=float(y[i_apex]),
        base_y=base, toe_left_x=toe_l, toe_right_x=toe_r, band=(lo, hi),
        band_y=(base + lo_h, base + hi_h), left_fit=lf, right_fit=rf,
        profile_x=xs.copy(), profile_y=hs + base, unit=unit, source=source,
        method="upper surface profile; Huber line fit per flank over the height band "
               "(thesis sec. 5.3: line near mid-height each side, mean of the two)",
        warnings=tuple(warn), inputs=info)


def silhouette_profile(soft, base, *, cols=None, rgb=None):
    """Upper surface profile of a smoothed silhouette, in the levelled frame of ``base``.

    Parameters
    ----------
    soft : ndarray (H, W), float 0-1
        Smoothed pile mask (:class:`labkit.repose.segment.Silhouette` ``.soft``).
    base : Baseline
        The plate edge; gives the levelled frame.
    cols : (int, int), optional
        Column range to scan (default: all).
    rgb : ndarray (H, W, 3), optional
        The photo; when given, each point is refined to the colour half-way between
        background and sand (:func:`labkit.repose.segment.refine_outline`).

    Returns
    -------
    u, v : ndarray
        Levelled coordinates (px) of the topmost 0.5 crossing in each column, linearly
        interpolated between the two rows that straddle it; columns without a crossing
        are left out.

    Examples
    --------
    A half-plane whose top edge is at row 4.5 (rows 0-3 empty, 4 half, 5+ full):

    >>> import numpy as np
    >>> from labkit.repose.baseline import Baseline
    >>> s = np.zeros((10, 3)); s[4] = 0.5; s[5:] = 1.0
    >>> u, v = silhouette_profile(s, Baseline(row0=9.0, slope=0.0))
    >>> v.tolist()   # plate edge at row 9: 9 - 4 = 5 px up
    [5.0, 5.0, 5.0]
    """
    soft = np.asarray(soft, dtype=float)
    c0, c1 = (0, soft.shape[1]) if cols is None else cols
    sub = soft[:, c0:c1]
    above = sub >= 0.5
    has = above.any(axis=0)
    r = np.argmax(above, axis=0)
    c = np.arange(c0, c1)
    ok = has & (r > 0)
    r, c = r[ok], c[ok]
    p1 = soft[r, c]
    p0 = soft[r - 1, c]
    den = np.where(p1 - p0 > 1e-9, p1 - p0, 1.0)
    row = (r - 1) + (0.5 - p0) / den
    if rgb is not None:
        from labkit.repose.segment import refine_outline

        row = refine_outline(rgb, c, row)
    return base.to_level(c.astype(float), row)
