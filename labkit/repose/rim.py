"""The top of a colour-free pile mask re-read on the sand's grain speckle: a smooth strip of
clutter joined to a flank (a disc or box as dark as a black sand, a wall as bright as a grey
one behind a texture mask's blurred rim) is cut off where the speckle says it begins."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["speckle_llr", "smooth_strip_depths", "cut_smooth_strips", "STRIP_MAX_PX",
           "STRIP_MIN_PX", "STRIP_HALF_WIDTH_PX", "STRIP_MIN_LLR", "STRIP_MIN_RATIO",
           "STRIP_BINS"]

#: Deepest strip (px, down a column from the mask's top) that is looked for: a little more
#: than the thickest clutter strip seen joined to a flank (12-15 px on the renderer's
#: photos 1124 and 1533, seen on their figures).
STRIP_MAX_PX = 24
#: Shallowest strip that is cut, beyond the rim's own smooth band (the median depth over
#: the outline: the sand's first rows below a blurred edge carry fewer specks than its
#: interior, the 3 x 3 median residual of a mixed pixel being weak).
STRIP_MIN_PX = 3
#: Half-width (columns) of the window along the outline over which the specks of each
#: depth are counted: on a black sand (12 % of its pixels specks against the wall's 3.5 %)
#: a row of 2 x 10 + 1 pixels then carries about 0.6 nats of evidence, so a 10 px strip
#: reaches :data:`STRIP_MIN_LLR`.
STRIP_HALF_WIDTH_PX = 10
#: Least log-likelihood ratio (nats) of "a strip of the background's speckle above the
#: sand's" against "sand from the mask's top down" for a strip to be cut: odds of 1000 to 1.
STRIP_MIN_LLR = math.log(1000.0)
#: Least ratio of the sand's speck rate to the background's for the test to act (as
#: :data:`labkit.repose.segment.UNLIKE_MIN_RATIO`: an out-of-focus photo has no speckle).
STRIP_MIN_RATIO = 3.0
#: Histogram bins of the residual's two distributions.
STRIP_BINS = 12


def speckle_llr(resid, sand, back, bins=STRIP_BINS):
    """Per pixel, the log-likelihood ratio (nats) of the sand against the background given
    its grain-scale residual, from the two regions' histograms.

    Parameters
    ----------
    resid : ndarray (H, W) of float
        Residual from a 3 x 3 median, grey levels.
    sand, back : ndarray (H, W) of bool
        Pixels of the sand (the mask's interior) and of the background (the ring outside).
    bins : int
        Histogram bins, at quantiles of the two regions' residuals pooled.

    Returns
    -------
    ndarray (H, W) of float
        ``ln(h_sand / h_back)`` of each pixel's bin (one pseudo-count a bin).
    """
    pooled = np.concatenate([resid[sand], resid[back]])
    edges = np.unique(np.quantile(pooled, np.linspace(0.0, 1.0, bins + 1)[1:-1]))
    idx = np.searchsorted(edges, resid, side="right")
    nb = edges.size + 1
    hs = np.bincount(idx[sand], minlength=nb) + 1.0
    hb = np.bincount(idx[back], minlength=nb) + 1.0
    table = np.log(hs / hs.sum()) - np.log(hb / hb.sum())
    return table[idx]


def smooth_strip_depths(mask, llr, valid):
    """Per column, the depth (px) of a strip at the top of ``mask`` whose pixels read as
    background rather than sand, and the strip's log-likelihood ratio.

    Parameters
    ----------
    mask : ndarray (H, W) of bool
        The pile mask.
    llr : ndarray (H, W) of float
        Per-pixel log-likelihood ratio of sand against background (:func:`speckle_llr`).
    valid : ndarray (H, W) of bool
        Pixels that may be counted (above the plate edge).

    Returns
    -------
    depth : ndarray (W,) of int
        Rows from each column's top that read as background (0: none, or no mask there).
    strength : ndarray (W,) of float
        The strip's log-likelihood ratio of background against sand (nats) over the
        column's window.

    Notes
    -----
    Each depth ``o`` below a column's top row ``t(c)`` sums the ratios of the pixels
    ``(t(c') + o, c')`` over the window ``|c' - c| <= STRIP_HALF_WIDTH_PX``, each column
    read down from its own top, so the window follows the flank's slope. The evidence that
    a strip of depth ``d`` is background is minus the sum over ``o < d`` (pixels taken as
    independent); the depth with the most evidence is the change point.
    """
    H, W = mask.shape
    has = mask.any(axis=0)
    top = np.where(has, np.argmax(mask, axis=0), H)
    offs = np.arange(STRIP_MAX_PX)
    rows = top[None, :] + offs[:, None]  # (depth, W)
    rr = np.minimum(rows, H - 1)
    cc = np.broadcast_to(np.arange(W)[None, :], rr.shape)
    ok = (rows < H) & has[None, :] & valid[rr, cc]
    e = np.where(ok, -llr[rr, cc], 0.0)
    kern = np.ones(2 * STRIP_HALF_WIDTH_PX + 1)
    es = np.apply_along_axis(lambda a: np.convolve(a, kern, mode="same"), 1, e)
    g = np.cumsum(es, axis=0)
    best = np.argmax(g, axis=0)
    strength = g[best, np.arange(W)]
    depth = np.where(has & (strength > 0), best + 1, 0)
    return depth, np.where(has, strength, 0.0)


def cut_smooth_strips(mask, resid, specks, valid, inner, ring):
    """``mask`` with the smooth strips at its top removed (:func:`smooth_strip_depths`),
    or None when the speckle cannot tell the sand from the background or nothing is cut.

    Parameters
    ----------
    mask, valid : ndarray (H, W) of bool
        As for :func:`smooth_strip_depths`.
    resid : ndarray (H, W) of float
        Residual from a 3 x 3 median (grey levels).
    specks : ndarray (H, W) of bool
        Grain specks (the residual above the background's noise), whose rates inside and
        outside gate the test.
    inner, ring : ndarray (H, W) of bool
        The mask's interior and the background ring outside it, where the two
        distributions of the residual are read.

    Returns
    -------
    ndarray (H, W) of bool or None
        Strips at least :data:`STRIP_MIN_PX` deeper than the rim's own smooth band (the
        median depth over the outline's columns) whose evidence is at least
        :data:`STRIP_MIN_LLR` are cleared, column by column, down to that band.
    """
    if inner.sum() < 500 or ring.sum() < 500:
        return None
    # an out-of-focus photo has no speckle to read: the sand's specks must be several
    # times as frequent as the background's
    p_s, p_b = float(specks[inner].mean()), max(float(specks[ring].mean()), 1e-3)
    if not p_s >= STRIP_MIN_RATIO * p_b:
        return None
    llr = speckle_llr(resid, inner, ring)
    depth, strength = smooth_strip_depths(mask, llr, valid)
    # the rim's own smooth band: a blurred edge's first rows of sand carry fewer specks
    # (1-4 px on the renderer's sands, more on a bright one), the same along the whole
    # outline, which is mostly right; only a strip deeper than that band is clutter
    has = mask.any(axis=0)
    own = int(np.median(depth[has])) if has.any() else 0
    extra = depth - own
    cut = has & (extra >= STRIP_MIN_PX) & (strength >= STRIP_MIN_LLR)
    if not cut.any():
        return None
    out = mask.copy()
    H = mask.shape[0]
    top = np.argmax(mask, axis=0)
    for c in np.flatnonzero(cut):
        out[top[c]:min(top[c] + extra[c], H), c] = False
    return out
