"""Pile silhouette in a side-view photo: sand-coloured pixels above the plate edge, the
connected region standing on the plate, with the checks that reject a bad photo."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.errors import InputError
from labkit.repose.baseline import Baseline

__all__ = ["Silhouette", "segment_pile", "image_too_dark", "SAND_HUE_DEG",
           "MIN_SATURATION", "MIN_PILE_AREA_FRACTION", "SECOND_PILE_FRACTION",
           "DARK_LUMINANCE"]

#: Hue band of sand under white light, degrees on the HSV circle (yellow-orange-brown:
#: quartz, feldspar and iron-stained grains; project choice from the thesis's Fig. 5.10).
SAND_HUE_DEG = (14.0, 70.0)
#: Least HSV saturation of a sand pixel (greys of a wall or plate lie below).
MIN_SATURATION = 0.15
#: A pile must cover at least this fraction of the image.
MIN_PILE_AREA_FRACTION = 0.005
#: A second region on the plate this large relative to the largest makes "two piles".
SECOND_PILE_FRACTION = 0.2
#: Photos whose 99th-percentile luminance (0-255) is below this are too dark to segment.
DARK_LUMINANCE = 40.0


@dataclass(frozen=True, eq=False)
class Silhouette:
    """The pile's mask (bool, image shape), its smoothed version (float 0-1) and bbox."""

    mask: np.ndarray
    soft: np.ndarray
    bbox: tuple  # (row0, col0, row1, col1), exclusive ends
    area_px: int


def image_too_dark(rgb) -> float | None:
    """99th-percentile luminance (0-255) when below :data:`DARK_LUMINANCE`, else None."""
    lum = np.asarray(rgb, np.float32).mean(axis=2)
    p99 = float(np.percentile(lum, 99))
    return p99 if p99 < DARK_LUMINANCE else None


def _sand_like(rgb, hue, min_sat):
    import cv2

    f = cv2.GaussianBlur(np.asarray(rgb, np.float32) / 255.0, (0, 0), 1.5)
    hsv = cv2.cvtColor(f, cv2.COLOR_RGB2HSV)  # H in degrees 0-360 for float input
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    return (h >= hue[0]) & (h <= hue[1]) & (s >= min_sat) & (
        v > 0.04)


def segment_pile(rgb, base: Baseline, *, sand_hue=SAND_HUE_DEG,
                 min_saturation: float = MIN_SATURATION, source: str = "image") -> Silhouette:
    """Segment the pile standing on the plate.

    Parameters
    ----------
    rgb : ndarray (H, W, 3), uint8
        The photo.
    base : Baseline
        The plate's top edge.
    sand_hue : (float, float)
        Hue band of the sand, degrees on the HSV circle (default :data:`SAND_HUE_DEG`).
    min_saturation : float
        Least HSV saturation (0-1) of a sand pixel (default :data:`MIN_SATURATION`).

    Returns
    -------
    Silhouette

    Raises
    ------
    InputError
        No pile on the plate, two piles, or the pile cut by the image edge.

    Notes
    -----
    Sand-coloured pixels (hue in :data:`SAND_HUE_DEG`, saturation >= :data:`MIN_SATURATION`;
    hue and saturation do not change when the light is brighter or dimmer, so uneven
    lighting does not move the outline) above the plate edge are opened (3 px disc) to cut
    thin bridges to clutter; the connected regions that reach down to within 3 px of the
    edge stand on the plate. The largest is the pile; its holes (dark grains) are filled and
    the mask is smoothed with a Gaussian (sigma 1 px), whose 0.5 level is the outline.
    """
    import cv2
    from scipy import ndimage

    rgb = np.asarray(rgb)
    H, W = rgb.shape[:2]
    cols, rows = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    _, v = base.to_level(cols, rows)
    lo, hi = (float(t) for t in sand_hue)
    if not (0.0 <= lo < hi <= 360.0):
        raise InputError(f"sand hue band must satisfy 0 <= lo < hi <= 360 deg, got ({lo:g}, "
                         f"{hi:g})", field="sand_hue")
    if not (0.0 <= min_saturation < 1.0):
        raise InputError(f"min_saturation must be in [0, 1), got {min_saturation:g}",
                         field="min_saturation")
    cand = _sand_like(rgb, (lo, hi), min_saturation) & (v > 0.5)
    kern = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    cand = cv2.morphologyEx(cand.astype(np.uint8), cv2.MORPH_OPEN, kern).astype(bool)
    lab, n = ndimage.label(cand)
    if n == 0:
        raise InputError(f"no pile found: nothing sand-coloured (hue {lo:g}-{hi:g} deg, "
                         f"saturation >= {min_saturation:g}) stands on the plate", file=source)
    low = lab[(v > 0.5) & (v < 4.0)]
    on_plate = np.unique(low[low > 0])
    if on_plate.size == 0:
        raise InputError(f"no pile found: nothing sand-coloured (hue {lo:g}-{hi:g} deg, "
                         f"saturation >= {min_saturation:g}) stands on the plate", file=source)
    areas = ndimage.sum_labels(np.ones_like(lab), lab, on_plate)
    order = np.argsort(-areas)
    big = float(areas[order[0]])
    if big < MIN_PILE_AREA_FRACTION * H * W:
        raise InputError(f"no pile found: the largest sand-coloured region on the plate is "
                         f"{big / (H * W):.2%} of the image (need "
                         f"{MIN_PILE_AREA_FRACTION:.1%})", file=source)
    if order.size > 1 and areas[order[1]] >= SECOND_PILE_FRACTION * big:
        raise InputError(f"two piles found on the plate ({int(big)} and "
                         f"{int(areas[order[1]])} px); photograph one pile at a time",
                         file=source)
    mask = lab == on_plate[order[0]]
    mask = ndimage.binary_fill_holes(mask)
    rr, cc = np.nonzero(mask)
    r0, r1, c0, c1 = int(rr.min()), int(rr.max()) + 1, int(cc.min()), int(cc.max()) + 1
    edges = []
    if r0 <= 1:
        edges.append("top")
    if c0 <= 1:
        edges.append("left")
    if c1 >= W - 1:
        edges.append("right")
    if edges:
        raise InputError(f"the pile is cut by the image edge ({', '.join(edges)}); frame the "
                         "whole pile", file=source)
    soft = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), 1.0)
    return Silhouette(mask=mask, soft=soft, bbox=(r0, c0, r1, c1), area_px=int(mask.sum()))


#: Half-height of the colour windows above and below the outline used by
#: :func:`refine_outline`, px: background from ``-WIN..-GAP``, sand from ``GAP..WIN``.
REFINE_GAP, REFINE_WIN = 4, 8
#: Least colour difference (RGB, 0-255) between sand and background for the refinement.
REFINE_MIN_CONTRAST = 15.0


def refine_outline(rgb, cols, rows):
    """Move each column's outline point to where the colour is half-way between the
    background just above it and the sand just below (sub-pixel, background-independent).

    Parameters
    ----------
    rgb : ndarray (H, W, 3)
        The photo.
    cols : ndarray of int
        Columns of the outline points.
    rows : ndarray of float
        Their rows from the mask (sub-pixel).

    Returns
    -------
    ndarray of float
        Refined rows (unchanged where the contrast is below :data:`REFINE_MIN_CONTRAST` or
        no crossing is found within 3 px).

    Notes
    -----
    A blurred edge pixel is a mixture ``c = a s + (1 - a) b`` of the sand colour ``s`` and
    the background ``b``; with both taken as column medians of the windows below and above
    the outline, ``a = (c - b).(s - b) / |s - b|^2`` and the edge is at ``a = 0.5``. A mask
    from a colour gate puts the edge where the gate flips instead, which moves with the
    background's colour (a green box behind the flank pushes it out, a grey wall in).
    """
    import cv2

    f = cv2.GaussianBlur(np.asarray(rgb, np.float32), (0, 0), 0.8)
    H = f.shape[0]
    cols = np.asarray(cols, int)
    rows = np.asarray(rows, float)
    r0 = np.round(rows).astype(int)
    offs = np.arange(-REFINE_WIN, REFINE_WIN + 1)
    rr = np.clip(r0[None, :] + offs[:, None], 0, H - 1)
    prof = f[rr, cols[None, :]]  # (2*WIN+1, n, 3)
    bg = np.median(prof[: REFINE_WIN - REFINE_GAP + 1], axis=0)
    sd = np.median(prof[REFINE_WIN + REFINE_GAP:], axis=0)
    d = sd - bg
    dd = (d ** 2).sum(axis=1)
    alpha = ((prof - bg[None]) * d[None]).sum(axis=2) / np.where(dd > 0, dd, 1.0)[None]
    out = rows.copy()
    mid = slice(REFINE_WIN - 3, REFINE_WIN + 4)
    a = alpha[mid]  # rows r0-3 .. r0+3
    above = a >= 0.5
    k = np.argmax(above, axis=0)
    ok = (np.sqrt(dd) >= REFINE_MIN_CONTRAST) & above.any(axis=0) & (k > 0)
    idx = np.flatnonzero(ok)
    a1 = a[k[idx], idx]
    a0 = a[k[idx] - 1, idx]
    den = np.where(a1 - a0 > 1e-6, a1 - a0, 1.0)
    out[idx] = r0[idx] - 3 + (k[idx] - 1) + (0.5 - a0) / den
    return out
