"""The base line of a pile photo: the plate's top edge, found as the longest straight
bright-below edge across the image, and the levelled frame it defines."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from labkit.errors import InputError

__all__ = ["Baseline", "find_baseline", "find_plate_edges", "MAX_TILT_DEG", "MIN_EDGE_COLUMNS"]

#: Largest camera tilt searched for, degrees (a side-view photo taken with care).
MAX_TILT_DEG = 6.0
#: Fraction of the sampled columns that must lie on the plate edge line.
MIN_EDGE_COLUMNS = 0.4
#: Line hypotheses tried by the RANSAC search for the plate edge.
RANSAC_TRIALS = 3000


@dataclass(frozen=True)
class Baseline:
    """The plate's top edge ``row = row0 + slope * col`` and the levelled frame on it.

    Levelled coordinates: ``u`` along the edge (px, increasing with col), ``v`` up from the
    edge (px, perpendicular to it). ``tilt_deg = atan(-slope)`` is the camera roll
    (positive: the plate rises to the right in the image).
    """

    row0: float
    slope: float
    method: str = "detected"
    inliers: float = 1.0

    @property
    def tilt_deg(self) -> float:
        return math.degrees(math.atan(-self.slope))

    def _axes(self):
        n = math.hypot(1.0, self.slope)
        return (1.0 / n, self.slope / n), (self.slope / n, -1.0 / n)

    def to_level(self, col, row):
        """Image (col, row) -> levelled (u, v)."""
        (ex, ey), (nx, ny) = self._axes()
        dc, dr = np.asarray(col, float), np.asarray(row, float) - self.row0
        return dc * ex + dr * ey, dc * nx + dr * ny

    def to_image(self, u, v):
        """Levelled (u, v) -> image (col, row)."""
        (ex, ey), (nx, ny) = self._axes()
        u, v = np.asarray(u, float), np.asarray(v, float)
        return u * ex + v * nx, self.row0 + u * ey + v * ny

    def row_at(self, col):
        """Row of the edge at ``col``."""
        return self.row0 + self.slope * np.asarray(col, float)


def find_baseline(lum, *, source: str = "image", step: int = 4, seed: int = 0,
                  polarity: str = "bright_below", exclude=()) -> Baseline:
    """Find the plate's top edge in a luminance image.

    Parameters
    ----------
    lum : ndarray (H, W)
        Luminance, any scale.
    step : int
        Column sampling step, px.
    seed : int
        Seed of the RANSAC sampling (the result is deterministic for a given seed).
    polarity : {"bright_below", "dark_below", "any"}
        Sign of the edge: the plate brighter than what stands above it (default), darker,
        or either (``|gradient|``: a pale pile on a darker plate flips the sign under it).
    exclude : sequence of Baseline
        Lines already found; edge points within 8 px of them are not candidates (used by
        :func:`find_plate_edges` to find the next line).

    Returns
    -------
    Baseline

    Raises
    ------
    InputError
        No straight edge across at least ``MIN_EDGE_COLUMNS`` of the width.

    Notes
    -----
    The plate is the bright band under the pile, so its top edge is where the image gets
    brighter going down. Per sampled column the strongest positive vertical gradient rows
    (the top eight) are candidates; RANSAC over lines with ``|tilt| <= MAX_TILT_DEG`` keeps
    the line through most columns (within 1.5 px), and a least-squares fit through the
    sub-pixel gradient peaks (parabola through the peak and its neighbours) gives the edge.
    """
    import cv2

    lum = np.asarray(lum, dtype=np.float32)
    H, W = lum.shape
    if polarity not in ("bright_below", "dark_below", "any"):
        raise ValueError(f"polarity must be bright_below, dark_below or any, got {polarity!r}")

    def vgrad(sigma):
        g = cv2.GaussianBlur(lum, (0, 0), sigma)
        out = np.zeros_like(g)
        out[1:-1] = 0.5 * (g[2:] - g[:-2])
        if polarity == "dark_below":
            out = -out
        elif polarity == "any":
            out = np.abs(out)
        return out

    # coarse (sigma 2.5 px, to quiet the sand texture) for the search, fine for the fit
    gy = vgrad(1.2)
    cols = np.arange(2, W - 2, step)
    sub = vgrad(2.5)[:, cols]
    sub[: max(2, H // 10)] = 0  # the plate is not at the very top
    sub[-2:] = 0
    # one candidate per edge: keep only the local maxima along each column
    peak = np.zeros_like(sub, dtype=bool)
    peak[1:-1] = (sub[1:-1] >= sub[:-2]) & (sub[1:-1] > sub[2:])
    rows_ = np.arange(H, dtype=float)[:, None]
    for ln in exclude:  # after the maxima, so the cut does not make new ones at its ends
        peak &= np.abs(rows_ - ln.row_at(cols)[None, :]) > 8.0
    sub = np.where(peak, sub, 0.0)
    # with either sign allowed, grain texture competes with the plate edge under a pale
    # pile: keep more candidates per column
    k = 8 if polarity != "any" else 16
    cand = np.argsort(-sub, axis=0)[:k]  # rows of the k strongest positive edges
    strength = np.take_along_axis(sub, cand, axis=0)
    cc = np.broadcast_to(cols, cand.shape).ravel()
    rr = cand.ravel().astype(float)
    ok = strength.ravel() > 0
    cc, rr = cc[ok], rr[ok]
    if cc.size < 10:
        raise InputError("no plate edge found (no bright-below edge); give base_row in the "
                         "manifest", file=source, field="base_row")
    rng = np.random.default_rng(seed)
    max_slope = math.tan(math.radians(MAX_TILT_DEG))
    # RANSAC: one point from each half of the width (the plate spans both), vectorised in
    # chunks; with 8 candidates per column a pair is on the edge 1 time in 64, so 3000
    # trials miss it with probability exp(-47)
    left, right = np.flatnonzero(cc < W / 2), np.flatnonzero(cc >= W / 2)
    best, best_n = None, -1
    if left.size and right.size:
        for _ in range(6):
            i = left[rng.integers(0, left.size, RANSAC_TRIALS // 6)]
            j = right[rng.integers(0, right.size, RANSAC_TRIALS // 6)]
            b = (rr[j] - rr[i]) / (cc[j] - cc[i])
            ok_b = np.abs(b) <= max_slope
            i, b = i[ok_b], b[ok_b]
            if b.size == 0:
                continue
            a = rr[i] - b * cc[i]
            n = (np.abs(rr[None, :] - (a[:, None] + b[:, None] * cc[None, :])) <= 1.5).sum(1)
            k_best = int(np.argmax(n))
            if n[k_best] > best_n:
                best, best_n = (float(a[k_best]), float(b[k_best])), int(n[k_best])
    if best is not None:
        # least squares through the best line's inliers, so the refinement starts on it
        inl = np.abs(rr - (best[0] + best[1] * cc)) <= 1.5
        best_n = int(np.unique(cc[inl]).size)
        if inl.sum() >= 2:
            bb, aa = np.polyfit(cc[inl], rr[inl], 1)
            if abs(bb) <= max_slope:
                best = (aa, bb)
    if best is None or best_n < MIN_EDGE_COLUMNS * cols.size:
        raise InputError(f"no plate edge found (straight edge across {best_n} of {cols.size} "
                         "sampled columns); give base_row in the manifest", file=source,
                         field="base_row")
    a, b = best
    for _ in range(2):
        pred = a + b * cols
        r0 = np.clip(np.round(pred).astype(int), 1, H - 2)
        # the gradient peak within +-2 px of the line, per column
        win = np.stack([gy[np.clip(r0 + d, 1, H - 2), cols] for d in range(-2, 3)])
        pk = np.argmax(win, axis=0)
        rp = r0 + pk - 2
        y0 = gy[np.clip(rp - 1, 0, H - 1), cols]
        y1 = gy[rp, cols]
        y2 = gy[np.clip(rp + 1, 0, H - 1), cols]
        den = y0 - 2 * y1 + y2
        off = np.where(np.abs(den) > 1e-9, 0.5 * (y0 - y2) / np.where(den == 0, 1, den), 0.0)
        rs = rp + np.clip(off, -1, 1)
        good = (y1 > 0) & (np.abs(rs - pred) <= 1.5)
        if good.sum() < MIN_EDGE_COLUMNS * cols.size:
            raise InputError("no plate edge found (the edge line could not be refined); give "
                             "base_row in the manifest", file=source, field="base_row")
        A = np.column_stack([np.ones(good.sum()), cols[good]])
        a, b = np.linalg.lstsq(A, rs[good], rcond=None)[0]
    method = "detected" if polarity == "bright_below" else f"detected ({polarity})"
    return Baseline(row0=float(a), slope=float(b), method=method,
                    inliers=float(best_n / cols.size))


def find_plate_edges(lum, *, max_lines: int = 3, source: str = "image",
                     seed: int = 0) -> list:
    """Straight edges of either sign across the image, top to bottom.

    Parameters
    ----------
    lum : ndarray (H, W)
        Luminance, any scale.
    max_lines : int
        Most lines returned.

    Returns
    -------
    list of Baseline
        Each line found by :func:`find_baseline` with ``polarity="any"``, the points of the
        lines before it excluded; sorted by the row at the centre column. Empty when none.

    Notes
    -----
    The plate's top edge is usually the topmost of them (below it: the plate's front face
    and the table); which one the pile stands on is decided by the segmentation.
    """
    lum = np.asarray(lum, dtype=np.float32)
    found = []
    for _ in range(int(max_lines)):
        try:
            found.append(find_baseline(lum, source=source, seed=seed, polarity="any",
                                       exclude=found))
        except InputError:
            break
    mid = 0.5 * lum.shape[1]
    return sorted(found, key=lambda b: float(b.row_at(mid)))
