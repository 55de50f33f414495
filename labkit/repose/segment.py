"""Pile silhouette in a side-view photo: sand-coloured pixels above the plate edge, the
connected region standing on the plate, with the checks that reject a bad photo."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.errors import InputError
from labkit.repose.baseline import Baseline
from labkit.repose.rim import cut_smooth_strips

__all__ = ["Silhouette", "segment_pile", "segment_pile_intensity", "NoPileError",
           "PileCutError",
           "image_too_dark", "SAND_HUE_DEG",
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


class NoPileError(InputError):
    """Nothing pile-like stands on the plate (the segmentation found no candidate); a
    caller may try another plate line or another segmentation."""


class PileCutError(InputError):
    """The only pile-shaped candidate runs off the image edge."""


@dataclass(frozen=True, eq=False)
class Silhouette:
    """The pile's mask (bool, image shape), its smoothed version (float 0-1) and bbox."""

    mask: np.ndarray
    soft: np.ndarray
    bbox: tuple  # (row0, col0, row1, col1), exclusive ends
    area_px: int
    method: str = "colour"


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
        raise NoPileError(f"no pile found: nothing sand-coloured (hue {lo:g}-{hi:g} deg, "
                         f"saturation >= {min_saturation:g}) stands on the plate", file=source)
    low = lab[(v > 0.5) & (v < 4.0)]
    on_plate = np.unique(low[low > 0])
    if on_plate.size == 0:
        raise NoPileError(f"no pile found: nothing sand-coloured (hue {lo:g}-{hi:g} deg, "
                         f"saturation >= {min_saturation:g}) stands on the plate", file=source)
    areas = ndimage.sum_labels(np.ones_like(lab), lab, on_plate)
    order = np.argsort(-areas)
    big = float(areas[order[0]])
    if big < MIN_PILE_AREA_FRACTION * H * W:
        raise NoPileError(f"no pile found: the largest sand-coloured region on the plate is "
                         f"{big / (H * W):.2%} of the image (need "
                         f"{MIN_PILE_AREA_FRACTION:.1%})", file=source)
    if order.size > 1 and areas[order[1]] >= SECOND_PILE_FRACTION * big:
        raise InputError(f"two piles found on the plate ({int(big)} and "
                         f"{int(areas[order[1]])} px); photograph one pile at a time",
                         file=source)
    mask = lab == on_plate[order[0]]
    mask = ndimage.binary_fill_holes(mask)
    r0, c0, r1, c1 = _bbox(mask)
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


#: Shape limits of a silhouette accepted by the colour-free fallback
#: (:func:`segment_pile_intensity`): least monotony of each flank (1 - the area between
#: the profile and its rising/falling envelope, over the height times the width), least
#: solidity (mask area over the area under its top profile), the range of the fill
#: (area under the profile over height times footprint: 0.5 for a triangle, 1 for a box),
#: and the steepest mean slope atan(2H/D), degrees. Project choices: a pile is one
#: single-peaked blob, wider than tall.
MIN_MONOTONY, MIN_SOLIDITY, FILL_RANGE, MAX_MEAN_SLOPE_DEG = 0.97, 0.9, (0.3, 0.8), 62.0
#: Highest profile, as a fraction of the pile height, within the outer 2 % of the
#: footprint at either end (a pile's toe runs out onto the plate).
MAX_TOE_HEIGHT = 0.2
#: Largest rise or fall of the top profile over 3 columns, as a fraction of the pile
#: height (a flank at 60 deg rises 5 px there; a box edge or a spur jumps).
MAX_STEP_HEIGHT = 0.12


def _otsu(x):
    from skimage.filters import threshold_otsu

    x = np.asarray(x, float).ravel()
    if x.size > 200_000:
        x = x[:: x.size // 200_000]
    if np.ptp(x) <= 0:
        return None
    return float(threshold_otsu(x))


def _shape_score(mask, base):
    """(accepted, score, reason) of a filled component as a pile standing on ``base``."""
    cols = np.flatnonzero(mask.any(axis=0))
    c0, c1 = int(cols[0]), int(cols[-1]) + 1
    sub = mask[:, c0:c1]
    has = sub.any(axis=0)
    top = np.argmax(sub, axis=0).astype(float)
    h = np.where(has, base.row_at(np.arange(c0, c1)) - top, 0.0)
    hmax = float(h.max())
    if hmax < 3:
        return False, 0.0, "flat"
    k = int(np.argmax(h))
    left, right = h[: k + 1], h[k:]
    dev_l = float((np.maximum.accumulate(left) - left).sum())
    dev_r = float((np.maximum.accumulate(right[::-1]) - right[::-1]).sum())
    mono = 1.0 - (dev_l + dev_r) / (hmax * h.size)
    solid = float(sub.sum()) / max(float(np.clip(h, 0, None).sum()), 1.0)
    fill = float(h.sum()) / (hmax * h.size)
    slope = np.degrees(np.arctan(2.0 * hmax / h.size))
    score = mono * min(solid, 1.0)
    # a pile runs out onto the plate at both ends; a cliff at an end is something attached
    # (a box, a cable) or the frame's edge
    end = max(2, h.size // 50)
    toe = max(float(h[:end].max()), float(h[-end:].max())) / hmax
    if toe > MAX_TOE_HEIGHT:
        return False, score, f"ends in a cliff ({toe:.0%} of the height at a toe)"
    # nor does its surface step: a jump over 3 columns is a box edge or a spur
    step = float(np.abs(h[3:] - h[:-3]).max()) / hmax if h.size > 3 else 0.0
    if step > MAX_STEP_HEIGHT:
        return False, score, f"steps by {step:.0%} of the height within 3 columns"
    if mono < MIN_MONOTONY:
        return False, score, f"not single-peaked (monotony {mono:.2f})"
    if solid < MIN_SOLIDITY:
        return False, score, f"not solid (solidity {solid:.2f})"
    if not (FILL_RANGE[0] <= fill <= FILL_RANGE[1]):
        return False, score, f"not pile-shaped (fill {fill:.2f})"
    if slope > MAX_MEAN_SLOPE_DEG:
        return False, score, f"too steep (atan(2H/D) {slope:.0f} deg)"
    return True, score, ""


#: Least shape score (monotony x solidity) of a second blob counted as a second pile.
LOOSE_MONOTONY = 0.85
#: Window (Gaussian sigma, px) over which the grain-scale speckle is averaged for the
#: "speckled" candidate of :func:`segment_pile_intensity`.
SPECKLE_SIGMA_PX = 3.0
#: Openings (disc diameters, px) tried in turn on each colour-free candidate.
OPEN_SIZES_PX = (5, 11, 21)


def _pile_components(cand, low, base, H, W, name, reasons, source, misses=None):
    """The pile-shaped component of a candidate mask standing on the plate, or None;
    and whether a pile-shaped component ran off the image edge. With ``misses`` (a
    dict), the best-scoring component rejected for its shape alone (inside the frame,
    not across it) is kept there under ``name``: ``(score, area, mask, bbox, why)``."""
    from scipy import ndimage

    lab, n = ndimage.label(cand)
    if n == 0:
        return None, False
    ids = np.unique(lab[low])
    ids = ids[ids > 0]
    if ids.size == 0:
        return None, False
    areas = np.bincount(lab.ravel(), minlength=n + 1)[ids]
    objs = ndimage.find_objects(lab)
    piles, cut, loose = [], False, []
    for j in np.argsort(-areas)[:3]:
        if areas[j] < MIN_PILE_AREA_FRACTION * H * W:
            break
        sl = objs[ids[j] - 1]
        r0, r1, c0, c1 = sl[0].start, sl[0].stop, sl[1].start, sl[1].stop
        mask = np.zeros((H, W), bool)
        mask[sl] = ndimage.binary_fill_holes(lab[sl] == ids[j])
        if c0 <= 1 and c1 >= W - 1:
            # the plate's face, a wall or the table seen above a lower edge line
            reasons.append(f"{name}: spans the image width")
            continue
        ok, score, why = _shape_score(mask, base)
        if score >= LOOSE_MONOTONY and not why.startswith("ends in a cliff"):
            # a second pile runs out onto the plate too; a box or a disc standing on it
            # (as dark as a black sand) ends in a cliff
            loose.append(int(mask.sum()))
        if r0 <= 1 or c0 <= 1 or c1 >= W - 1:
            cut = cut or ok
            reasons.append(f"{name}: touches the image edge")
            continue
        if not ok:
            reasons.append(f"{name}: {why}")
            if misses is not None and score > misses.get(name, (-1.0,))[0]:
                misses[name] = (score, int(mask.sum()), mask, (r0, c0, r1, c1), why)
            continue
        piles.append((score, int(mask.sum()), mask, (r0, c0, r1, c1)))
    # a second blob nearly pile-shaped (clutter edges may spoil its outline) is a pile too
    others = sorted((a for a in loose if not piles or a != piles[0][1]), reverse=True)
    if piles and others and others[0] >= SECOND_PILE_FRACTION * piles[0][1]:
        raise InputError(f"two piles found on the plate ({piles[0][1]} and {others[0]} "
                         "px); photograph one pile at a time", file=source)
    return (piles[0] if piles else None), cut


#: Largest chroma distance (CIELAB a*b*, 8-bit units) from a candidate's median chroma at
#: the plate kept by the "one colour" candidates, and the multiple of the chroma's robust
#: spread there that widens it for a speckled sand.
CHROMA_TOL, CHROMA_SPREAD_K = 6.0, 4.0


def _one_chroma(cand, low, chroma):
    """The pixels of ``cand`` whose chroma is within tolerance of the candidate's median
    chroma where it meets the plate (``low``), or None when the candidate has no such
    pixels or loses none."""
    foot = cand & low
    if foot.sum() < 20:
        return None
    c = chroma[foot]
    med = np.median(c, axis=0)
    d_foot = np.hypot(*(c - med).T)
    tol = max(CHROMA_TOL, CHROMA_SPREAD_K * 1.4826 * float(np.median(d_foot)))
    d = np.hypot(chroma[..., 0] - med[0], chroma[..., 1] - med[1])
    out = cand & (d <= tol)
    if out.sum() == cand.sum():
        return None
    return out


def _open_until_pile(cand0, low, base, name, reasons, source, misses=None):
    """Growing openings of a candidate mask (:data:`OPEN_SIZES_PX`), which cut thin
    attachments (edges of clutter touching the pile, a cable behind it), until one
    pile-shaped blob remains: (its :func:`_pile_components` entry or None, whether a
    pile-shaped blob ran off the image edge)."""
    import cv2

    H, W = cand0.shape
    cand0 = cand0.astype(np.uint8)
    cut = False
    for size in OPEN_SIZES_PX:
        kern = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
        cand = cv2.morphologyEx(cand0, cv2.MORPH_OPEN, kern).astype(bool)
        found, cut_here = _pile_components(cand, low, base, H, W, name, reasons, source,
                                           misses)
        cut = cut or cut_here
        if found is not None:
            return found, cut
    return None, cut


def segment_pile_intensity(rgb, base: Baseline, *, source: str = "image") -> Silhouette:
    """Segment the pile without using its colour (grey, white or black sands).

    Parameters
    ----------
    rgb : ndarray (H, W, 3)
        The photo (any brightness scale).
    base : Baseline
        The plate's top edge.

    Returns
    -------
    Silhouette
        ``method`` names the candidate chosen ("brighter", "darker", "textured", ...).

    Raises
    ------
    NoPileError
        No candidate is a single, pile-shaped blob standing on the plate, even once
        cleaned; the message names the plate edge's row and the nearest candidate's reason.
    InputError
        The pile is cut by the image edge, or two piles stand on the plate.

    Notes
    -----
    Candidate silhouettes above the plate edge: pixels brighter, or darker, than the
    Otsu threshold of the luminance above the plate (the sand's polarity against its
    background is not known beforehand), pixels whose grain-scale texture (local standard
    deviation of the luminance, Gaussian window of sigma 2 px) is above its Otsu threshold,
    and the brighter/darker candidates restricted to textured pixels. Each is opened
    (discs of :data:`OPEN_SIZES_PX`, in turn, until a pile-shaped region appears), the
    regions reaching down to within 4 px of the edge are filled, and
    those that are one single-peaked, solid, wider-than-tall blob whose ends run out onto
    the plate (:data:`MIN_MONOTONY`, :data:`MIN_SOLIDITY`, :data:`FILL_RANGE`,
    :data:`MAX_MEAN_SLOPE_DEG`, :data:`MAX_TOE_HEIGHT`, :data:`MAX_STEP_HEIGHT`) are kept; the
    candidate with the best shape score (monotony times solidity, to 0.001), then the
    first in the order above, wins. When none is, the brighter and darker candidates are
    tried once more with only the pixels within :data:`CHROMA_TOL` (or
    :data:`CHROMA_SPREAD_K` robust spreads) of their median CIELAB chroma where they meet the
    plate ("brighter, one colour", "darker, one colour"): a colourless sand has one chroma,
    and coloured clutter touching a flank is cut away. A texture candidate's outline is
    snapped to the brightness (:func:`_snap_to_levels`); then, whichever candidate won,
    regions joined to the pile that are unlike its sand (another chroma, another
    brightness, no grain speckle) are dropped and bites that hold its specks are filled
    (:func:`_drop_unlike`). When still no candidate is pile-shaped, each candidate's
    best-scoring rejected blob is cleaned the same way (snap, then the clean-up) and judged
    again (:func:`_best_repaired`; ``method`` then ends in ", cleaned"): the speckle frays
    a texture mask's rim where a flank is shaded, and those bites read as a step or a
    cliff before the snap that mends them. Last, a smooth strip still joined to the top of
    the mask (clutter at the sand's brightness and nearly its chroma, thinner than the
    clean-up's windows) is cut down each column to where the grain speckle begins
    (:func:`labkit.repose.rim.cut_smooth_strips`; ``method`` then ends in ", rim on the
    speckle"). The outline is then refined on the colours as for the colour segmentation.
    """
    import cv2

    rgb = np.asarray(rgb, np.float32)
    H, W = rgb.shape[:2]
    cols, rows = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    _, v = base.to_level(cols, rows)
    above = v > 0.5
    if above.sum() < 100:
        raise NoPileError("no pile found: nothing of the image lies above the plate edge",
                          file=source)
    lum = cv2.GaussianBlur(rgb.mean(axis=2), (0, 0), 1.5)
    raw = rgb.mean(axis=2)
    # moments over the pixels above the plate only (normalised convolution), so the plate
    # edge itself is not "texture" joining everything along it
    w = above.astype(np.float32)
    wn = np.maximum(cv2.GaussianBlur(w, (0, 0), 2.0), 1e-3)
    m1 = cv2.GaussianBlur(raw * w, (0, 0), 2.0) / wn
    m2 = cv2.GaussianBlur(raw * raw * w, (0, 0), 2.0) / wn
    tex = np.sqrt(np.clip(m2 - m1 * m1, 0.0, None))
    # grain-scale speckle: what a 3 x 3 median removes. A median keeps step edges and
    # lines wider than a pixel, so clutter's outlines, which the local deviation above
    # lights up as brightly as the sand, stay dark here
    resid = np.abs(raw - cv2.medianBlur(raw, 3)) * w
    speck = cv2.GaussianBlur(resid, (0, 0), SPECKLE_SIGMA_PX) / np.maximum(
        cv2.GaussianBlur(w, (0, 0), SPECKLE_SIGMA_PX), 1e-3)
    cands = {}
    t_l = _otsu(lum[above])
    if t_l is not None:
        cands["brighter"] = lum > t_l
        cands["darker"] = lum < t_l
    t_s = _otsu(np.log1p(speck[above]))
    if t_s is not None:
        cands["speckled"] = np.log1p(speck) > t_s
    t_t = _otsu(np.log1p(tex[above]))
    if t_t is not None:
        textured = np.log1p(tex) > t_t
        kc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7))
        textured = cv2.morphologyEx(textured.astype(np.uint8), cv2.MORPH_CLOSE,
                                    kc).astype(bool)
        cands["textured"] = textured
        if t_l is not None:
            cands["brighter, textured"] = cands["brighter"] & textured
            cands["darker, textured"] = cands["darker"] & textured
    low = above & (v < 4.0)
    best, reasons, cut, speckle_pile, misses = None, [], False, False, {}
    for order, (name, cand0) in enumerate(cands.items()):
        if speckle_pile and "textured" in name:
            # the local deviation lights up clutter's outlines as brightly as the sand
            # (a flank touched by a box takes the box's edge); the speckle is the same
            # cue without them, so the textured candidates are only its fallback
            continue
        found, cut_here = _open_until_pile(cand0 & above, low, base, name, reasons, source,
                                           misses)
        cut = cut or cut_here
        if found is not None:
            # the best shape score, then the plain brighter/darker candidates (sharp
            # edges) before the textured ones (edges blurred by the texture window)
            key = (round(found[0], 3), -order)
            if best is None or key > best[0]:
                best = (key, name, found)
            speckle_pile = speckle_pile or name == "speckled"
    if best is None:
        # clutter of another colour touching the flank (a blue disc behind it, a purple
        # box at its toe) joins a brightness candidate and spoils its shape; a colourless
        # sand has one chroma, so, as a last resort, each brightness candidate is tried
        # again without the pixels far from its own chroma at the plate
        chroma = _chroma(rgb)
        for name in ("brighter", "darker"):
            one = _one_chroma(cands[name] & above, low, chroma) if name in cands else None
            if one is None:
                continue
            name = name + ", one colour"
            found, cut_here = _open_until_pile(one, low, base, name, reasons, source,
                                               misses)
            cut = cut or cut_here
            if found is not None and (best is None or round(found[0], 3) > best[0][0]):
                best = ((round(found[0], 3), 0), name, found)
    repaired = False
    if best is None and not cut:
        # every candidate was judged on its raw outline, before the clean-up that the
        # chosen one gets; a texture mask's rim frays where the sand's speckle weakens
        # (a shaded flank: bites that read as a step or a cliff at a toe), and clutter
        # of the sand's brightness joined to a flank spoils a brightness mask's shape.
        # As a last resort the near misses are judged again after that clean-up
        best, misses = _best_repaired(misses, list(cands), lum, rgb, raw, above, resid,
                                      base)
        repaired = best is not None
    if best is None:
        if cut:  # a pile-shaped candidate ran off the edge (not merely: one was tried)
            raise PileCutError("the pile is cut by the image edge; frame the whole pile",
                               file=source)
        raise NoPileError(_no_pile_message(misses, reasons, base, W), file=source)
    _, name, (score, area, mask, bbox) = best
    # (a repaired near miss, named "..., cleaned", was snapped and cleaned already, and
    # comes with the box and area of its cleaned mask)
    if name in ("speckled", "textured"):
        mask = _snap_to_levels(mask, lum, above, resid=resid)
    # after the snap: the brightness takes a textured sand's dark grains at the rim for
    # background where the wall is only a little darker, and clutter of the sand's
    # brightness for sand; the speckle and the chroma tell both apart
    clean = None if repaired else _drop_unlike(mask, rgb, raw, above, base)
    if clean is not None:
        mask = clean[0]
    # a smooth strip of clutter left on a flank (a disc or box at a black sand's
    # brightness and nearly its chroma, a wall at a grey sand's brightness under a texture
    # mask's blurred rim) is thinner than the clean-up's windows resolve; down each
    # column the speckle says where the sand begins
    inner, _, ring = _rings(mask, above)
    strip = cut_smooth_strips(mask, resid, _specks(resid, above, ring), above, inner, ring)
    if strip is not None:
        strip = _largest_on(strip, inner)
    if strip is not None and _shape_score(strip, base)[0]:
        mask = strip
        name = name + ", rim on the speckle"
    if clean is not None or strip is not None or name in ("speckled", "textured"):
        bbox = _bbox(mask)
        area = int(mask.sum())
    soft = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), 1.0)
    return Silhouette(mask=mask, soft=soft, bbox=bbox, area_px=area, method=name)


#: Clean-up of a chosen colour-free mask (:func:`_drop_unlike`): the window (Gaussian
#: sigma, px) over which the density of grain specks is counted, the least ratio of the
#: sand's median speck density to the background ring's for the speckle to be used (an
#: out-of-focus photo has none), and the opening (disc diameter, px) that keeps only
#: smooth regions wider than the density's noise and the rim's wobble. Project choices:
#: a window of sigma 4 px holds about 200 pixels; on the renderer's black sand (seed 822)
#: the sand's median density is 0.12 and its 5th percentile 0.055, the ring's median
#: 0.024 (grey and white sands: 0.32-0.37 against 0.06).
UNLIKE_SIGMA_PX, UNLIKE_MIN_RATIO, UNLIKE_OPEN_PX = 4.0, 3.0, 9
#: Opening (disc diameter, px) of the pixels of another chroma: the chroma is read per
#: pixel (not over a window), so a cable a few pixels wide is dropped too.
UNLIKE_CHROMA_OPEN_PX = 3
#: Opening (disc diameter, px) of the pixels outside the sand's brightness range (wider
#: than the one or two mixed pixels of a sharp rim).
UNLIKE_BRIGHT_OPEN_PX = 5
#: Opening (disc diameter, px) of a bite that holds the specks where the density resolves
#: the sand's edge (elsewhere :data:`UNLIKE_OPEN_PX`).
UNLIKE_ADD_OPEN_PX = 7
#: Percentiles of the sand's brightness (over the mask's interior, Gaussian sigma 1.5 px)
#: outside which, by more than :data:`REFINE_MIN_CONTRAST`, a pixel is not sand: dropped
#: from the mask, never added to it.
UNLIKE_LUM_PERCENTILES = (1.0, 99.0)
#: A speck is a pixel whose residual from a 3 x 3 median exceeds this multiple of the mean
#: of the background ring's smallest three quarters of residuals. For Gaussian noise that
#: mean is 0.515 of the residual's standard deviation, so the cut is 2.58 of them (1 % of
#: pure noise's pixels are specks), whatever else (a patch of sand, a clutter edge) holds
#: up to a quarter of the ring.
UNLIKE_SPECK_K = 5.0


def _rings(mask, above, b=None):
    """(inner, band, ring): the mask eroded by ``b`` px (default :data:`SNAP_BAND_PX`), the
    band of ``b`` px either side of its outline above the plate, and the ``b``-px ring
    just outside the mask grown by ``b`` px (the sand, the outline and the background next
    to it)."""
    import cv2

    b = SNAP_BAND_PX if b is None else b
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * b + 1, 2 * b + 1))
    m8 = mask.astype(np.uint8)
    inner = cv2.erode(m8, disc) > 0
    grown = cv2.dilate(m8, disc)
    band = (grown > 0) & ~inner & above
    ring = (cv2.dilate(grown, disc) > 0) & (grown == 0) & above
    return inner, band, ring


def _chroma(rgb):
    """CIELAB chroma (a*, b*) per pixel, smoothed over Gaussian sigma 1.5 px, (H, W, 2)."""
    import cv2

    lab = cv2.cvtColor(np.clip(rgb, 0, 255).astype(np.uint8), cv2.COLOR_RGB2LAB)
    return cv2.GaussianBlur(lab[..., 1:].astype(np.float32), (0, 0), 1.5)


def _unlike_colour(rgb, inner):
    """(far, chroma, sand's chroma): pixels whose CIELAB chroma (a*, b*) is far from the
    sand's (the median over ``inner``), more than :data:`CHROMA_TOL` or
    :data:`CHROMA_SPREAD_K` robust spreads of the sand's own."""
    chroma = _chroma(rgb)
    c = chroma[inner]
    med = np.median(c, axis=0)
    spread = 1.4826 * float(np.median(np.hypot(*(c - med).T)))
    tol = max(CHROMA_TOL, CHROMA_SPREAD_K * spread)
    far = np.hypot(chroma[..., 0] - med[0], chroma[..., 1] - med[1]) > tol
    return far, chroma, med


def _nearer_clutter(drop, chroma, med, region):
    """Pixels of ``region`` near ``drop`` whose chroma is nearer the dropped clutter's
    local chroma (a window of :data:`SNAP_LEVEL_SIGMA_PX`) than the sand's ``med``.

    A chroma tolerance is crossed where a blurred edge is a few tenths clutter, a pixel or
    two inside the sand; the nearer of the two chromas is crossed half-way, at the edge.
    """
    import cv2

    w = drop.astype(np.float32)
    den = cv2.GaussianBlur(w, (0, 0), SNAP_LEVEL_SIGMA_PX)
    loc = np.stack([cv2.GaussianBlur(chroma[..., k] * w, (0, 0), SNAP_LEVEL_SIGMA_PX)
                    for k in (0, 1)], axis=-1) / np.maximum(den, 1e-6)[..., None]
    near = (cv2.dilate(drop.astype(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (2 * SNAP_BAND_PX + 1,) * 2)) > 0) & region & (den > 0.02)
    d_sand = np.hypot(chroma[..., 0] - med[0], chroma[..., 1] - med[1])
    d_clut = np.hypot(chroma[..., 0] - loc[..., 0], chroma[..., 1] - loc[..., 1])
    return near & (d_clut < d_sand)


def _speck_density(raw, above, ring):
    """Density (0-1) of grain specks over a window of :data:`UNLIKE_SIGMA_PX`: pixels whose
    residual from a 3 x 3 median exceeds the background ring's noise
    (:data:`UNLIKE_SPECK_K`). Counting specks, not averaging the
    residual, keeps a dark sand's few strong specks apart from the sensor noise that a
    smooth box or cable carries (on a black sand the mean residual is only 1.5x the
    noise's)."""
    import cv2

    w = above.astype(np.float32)
    sp = _specks(np.abs(raw - cv2.medianBlur(raw, 3)), above, ring).astype(np.float32)
    return cv2.GaussianBlur(sp, (0, 0), UNLIKE_SIGMA_PX) / np.maximum(
        cv2.GaussianBlur(w, (0, 0), UNLIKE_SIGMA_PX), 1e-3)


def _specks(d, above, ring):
    """Grain specks above the plate: pixels whose residual ``d`` from a 3 x 3 median
    (grey levels; its values off the plate are not read) exceeds :data:`UNLIKE_SPECK_K`
    times the background ring's noise."""
    dr = d[ring]
    t = UNLIKE_SPECK_K * float(dr[dr <= np.percentile(dr, 75)].mean())
    return (d > t) & above


def _drop_unlike(mask, rgb, raw, above, base):
    """``(mask, dropped)``: the chosen mask cleaned by :func:`_clean_unlike`; None when
    nothing changes or the result is no longer pile-shaped (:func:`_shape_score`)."""
    out = _clean_unlike(mask, rgb, raw, above)
    if out is None or not _shape_score(out[0], base)[0]:
        return None
    return out


def _clean_unlike(mask, rgb, raw, above):
    """``(mask, dropped)``: ``mask`` without the regions unlike its sand and with the
    bites out of it that hold the sand's specks, and the pixels dropped; None when nothing
    changes or nothing is left.

    A colour-free candidate joins whatever touches the pile at the sand's brightness or
    texture: a maroon disc or a green cable as dark as a black sand, a bright patch of wall
    beside a white one, a strip of wall that a texture window closed in between a flank
    and a box; and the brightness snap takes a coarse sand's dark grains at the rim for
    background where the wall is only a little darker. A colourless sand has one chroma,
    one brightness range and a grain speckle; clutter has another chroma, another
    brightness, or none of the speckle. Dropped: regions of another chroma
    (:func:`_unlike_colour`, wider than :data:`UNLIKE_CHROMA_OPEN_PX`, cut where the chroma
    is nearer the clutter's), of a brightness outside the sand's
    (:data:`UNLIKE_LUM_PERCENTILES`, wider than :data:`UNLIKE_BRIGHT_OPEN_PX`: the rim's
    mixed pixels are narrower) and smooth regions (:func:`_smooth_regions`). Added: bites
    that hold the specks (:func:`_speck_bites`).
    """
    import cv2

    inner, _, ring = _rings(mask, above)
    if inner.sum() < 500 or ring.sum() < 500:
        return None
    far, chroma, med = _unlike_colour(rgb, inner)
    lum = cv2.GaussianBlur(raw, (0, 0), 1.5)
    lo, hi = np.percentile(lum[inner], UNLIKE_LUM_PERCENTILES)
    # with the refinement's least contrast as a margin: a coarse sand's darkest grains
    # lie below its 1st percentile in patches wider than the opening
    own = (lum >= lo - REFINE_MIN_CONTRAST) & (lum <= hi + REFINE_MIN_CONTRAST)
    coloured = _opened(mask & far, UNLIKE_CHROMA_OPEN_PX)
    if coloured.any():
        coloured = _nearer_clutter(coloured, chroma, med, mask)
    drop = coloured | _opened(mask & ~own, UNLIKE_BRIGHT_OPEN_PX)
    add = np.zeros_like(mask)
    dens = _speck_density(raw, above, ring)
    d_s, d_b = float(np.median(dens[inner])), max(float(np.median(dens[ring])), 1e-3)
    if d_s >= UNLIKE_MIN_RATIO * d_b:
        drop |= _smooth_regions(mask, dens, d_s, d_b)
        add = _speck_bites(mask, dens, d_s, d_b, inner, above & ~far & own)
    if not drop.any() and not add.any():
        return None
    out = _largest_on((mask | add) & ~drop, inner)
    if out is None:
        return None
    return out, drop


def _best_repaired(misses, names, lum, rgb, raw, above, resid, base):
    """The best near miss (:func:`_pile_components`) that is pile-shaped once cleaned as
    a chosen mask is (the brightness snap of a texture candidate, :func:`_snap_to_levels`,
    then :func:`_clean_unlike`).

    Returns
    -------
    best : tuple or None
        ``((score, -order), name, (score, area, mask, bbox))`` like the candidates of
        :func:`segment_pile_intensity`, ranked as they are (the best shape score, then the
        first in ``names``); None when no near miss is pile-shaped once cleaned.
    cleaned : dict
        ``misses`` with each entry's score, mask and reason after the clean-up (what the
        message of a photo that cannot be measured should say).
    """
    best, cleaned = None, {}
    for name, (_, _, mask, _, _) in misses.items():
        base_name = name.removesuffix(", one colour")
        if base_name in ("speckled", "textured"):
            mask = _snap_to_levels(mask, lum, above, resid=resid)
        clean = _clean_unlike(mask, rgb, raw, above)
        if clean is not None:
            mask = clean[0]
        if not mask.any():
            continue
        ok, score, why = _shape_score(mask, base)
        bbox = _bbox(mask)
        cleaned[name] = (score, int(mask.sum()), mask, bbox, why)
        if not ok:
            continue
        order = names.index(base_name) if base_name in names else len(names)
        key = (round(score, 3), -order)
        if best is None or key > best[0]:
            # named as such: the row's warning then says the shape was judged cleaned
            best = (key, f"{name}, cleaned", (score, int(mask.sum()), mask, bbox))
    return best, cleaned


def _no_pile_message(misses, reasons, base, W):
    """One line saying why no colour-free candidate is a pile on the plate edge ``base``:
    the nearest miss (best shape score) and its reason, and what a pile must be."""
    row = float(base.row_at(W / 2.0))
    where = f"on the plate edge at row {row:.0f} (image centre)"
    expect = ("expected one single-peaked blob, wider than tall, whose toes run out onto "
              "the plate")
    if misses:
        name, (score, _, _, _, why) = max(misses.items(), key=lambda kv: kv[1][0])
        why = f"the nearest, {name}, once cleaned: {why}"
    else:
        why = "; ".join(dict.fromkeys(reasons)) or "no region stands on the plate"
    return f"no pile found {where}: no colour-free candidate is a single pile ({why}); {expect}"


def _bbox(mask):
    """(row0, col0, row1, col1) of a non-empty bool mask, the ends exclusive."""
    rr, cc = np.nonzero(mask)
    return int(rr.min()), int(cc.min()), int(rr.max()) + 1, int(cc.max()) + 1


def _opened(m, size):
    """Opening of a bool mask by a disc of ``size`` px: only regions wider than it."""
    import cv2

    kern = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return cv2.morphologyEx(m.astype(np.uint8), cv2.MORPH_OPEN, kern) > 0


def _smooth_regions(mask, dens, d_s, d_b):
    """Regions of ``mask`` wider than :data:`UNLIKE_OPEN_PX` whose speck density is below
    the geometric mean of the sand's ``d_s`` and the background's ``d_b``, grown by up to
    a window over the pixels below half of ``d_s``: the window blurs the density across a
    smooth region's edge, which lies where it is half-way."""
    import cv2

    drop = _opened(mask & (dens < np.sqrt(d_s * d_b)), UNLIKE_OPEN_PX)
    if not drop.any():
        return drop
    r = int(round(UNLIKE_SIGMA_PX))
    grow = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2)
    return drop | ((cv2.dilate(drop.astype(np.uint8), grow) > 0) & (dens < 0.5 * d_s) & mask)


def _speck_bites(mask, dens, d_s, d_b, inner, allowed):
    """Pixels next to ``mask`` (within two snap bands) that hold the sand's specks: a bite
    out of a flank where the sand's grains are coarse (its 3 x 3 residual is weak inside
    a grain, so the speckle window loses it) or darker than the sand's mean (the
    brightness snap gives it to a wall a little darker). Regions over the geometric mean
    of the densities, wider than :data:`UNLIKE_ADD_OPEN_PX` where the density resolves
    the sand's edge (its 5th percentile over the sand above half its median) and than
    :data:`UNLIKE_OPEN_PX` where not (a black sand's few specks a window), cut at half
    the sand's density. ``allowed``: pixels of the sand's chroma and brightness (a rough,
    high-contrast rim leaves median residuals on the background's side of it too)."""
    import cv2

    near = cv2.dilate(mask.astype(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (4 * SNAP_BAND_PX + 1,) * 2)) > 0
    fine = np.percentile(dens[inner], 5) >= 0.5 * d_s
    size = UNLIKE_ADD_OPEN_PX if fine else UNLIKE_OPEN_PX
    add = _opened(near & ~mask & (dens >= np.sqrt(d_s * d_b)), size)
    # the pixel tests after the opening: the sand's own darkest and brightest grains
    # would riddle the region with holes that no disc fits between
    return add & allowed & (dens >= 0.5 * d_s)


def _largest_on(mask, ref):
    """The component of ``mask`` that holds most of ``ref``, holes filled (None when
    ``mask`` is empty)."""
    from scipy import ndimage

    lab, n = ndimage.label(mask)
    if n == 0:
        return None
    return ndimage.binary_fill_holes(_component_holding(lab, n, ref))


def _component_holding(lab, n, ref):
    """The component of the labelled ``lab`` (``n`` components) that holds most of the
    pixels of ``ref``."""
    keep = np.bincount(lab[ref], minlength=n + 1)
    keep[0] = 0
    return lab == int(np.argmax(keep))


#: Band (px) either side of a texture mask's outline re-read on the brightness by
#: :func:`_snap_to_levels`, and the window (Gaussian sigma, px) of its local levels.
SNAP_BAND_PX, SNAP_LEVEL_SIGMA_PX = 6, 12.0
#: Speckle check of :func:`_snap_to_levels`: the window (Gaussian sigma, px) of the fine
#: speckle, the least ratio of the sand's speckle to the background's for the check to
#: act, and the fraction of the way from the background's level to the sand's below which
#: a pixel is smooth (not sand). Project choices: at sigma 2 px the sand's fine speckle
#: falls below a quarter of the way for under 0.3 % of a grey or white sand's pixels, and
#: a straight edge's smoothed step crosses a quarter of the way 0.67 sigma outside it, so
#: the check stays off a correctly snapped edge.
SNAP_SPECKLE_SIGMA_PX, SNAP_SPECKLE_RATIO, SNAP_SPECKLE_FRACTION = 2.0, 2.0, 0.25
#: Least standard deviation of the brightness (0-255) over the background ring, within
#: the level window, for the speckle check to act: half :data:`REFINE_MIN_CONTRAST`. A
#: ring of one level (a plain wall) leaves the outline to the brightness: on the
#: plain-wall photos of ``tests/labkit/repose/test_qa_photos.py`` an ungated check cut
#: patches of a sand whose speckle is blotchy (mean flank error 0.29 -> 0.35 deg).
SNAP_RING_SPREAD = 7.5


def _snap_to_levels(mask, lum, above, resid=None):
    """A texture mask's outline moved to where the brightness crosses half-way between
    the sand just inside and the background just outside, wherever the two differ by at
    least :data:`REFINE_MIN_CONTRAST`; elsewhere (clutter as bright as the sand touching
    it) the texture outline stays. With ``resid`` (the grain-scale speckle, grey levels
    per pixel), pixels of the band as smooth as the background are then dropped wherever
    the sand's speckle stands out from the background's (:data:`SNAP_SPECKLE_RATIO`) and
    the background ring is not of one brightness (:data:`SNAP_RING_SPREAD`: clutter
    within reach of the outline).

    A texture is averaged over a window, so its mask's edge lies up to a window outside
    the sand where the sand meets a contrasting background (its grain-rough rim is
    texture too) - further than :func:`refine_outline` searches. Where a strip of wall as
    bright as the sand lies between the sand and a contrasting clutter item (a cable or a
    box edge parallel to the flank), the strip is nearer the sand's brightness than the
    background ring's (which the clutter darkens or brightens), so the brightness takes it
    for sand; the strip is smooth, which the speckle at a 2 px window resolves.
    """
    import cv2
    from scipy import ndimage

    inner_b, band, ring_b = _rings(mask, above)
    inner = inner_b.astype(np.float32)
    ring = ring_b.astype(np.float32)

    def level(w, img=lum):
        den = cv2.GaussianBlur(w, (0, 0), SNAP_LEVEL_SIGMA_PX)
        num = cv2.GaussianBlur(img * w, (0, 0), SNAP_LEVEL_SIGMA_PX)
        return num / np.maximum(den, 1e-6), den

    sand, ws = level(inner)
    back, wb = level(ring)
    ok = band & (ws > 0.02) & (wb > 0.02) & (np.abs(sand - back) >= REFINE_MIN_CONTRAST)
    out = mask.copy()
    out[ok] = np.abs(lum[ok] - sand[ok]) < np.abs(lum[ok] - back[ok])
    if resid is not None:
        w = above.astype(np.float32)
        fine = cv2.GaussianBlur(resid * w, (0, 0), SNAP_SPECKLE_SIGMA_PX) / np.maximum(
            cv2.GaussianBlur(w, (0, 0), SNAP_SPECKLE_SIGMA_PX), 1e-3)
        s_in, _ = level(inner, fine)
        s_out, _ = level(ring, fine)
        back2, _ = level(ring, lum * lum)
        mixed = np.sqrt(np.clip(back2 - back * back, 0.0, None)) >= SNAP_RING_SPREAD
        smooth = band & (ws > 0.02) & (wb > 0.02) & mixed & (
            s_in >= SNAP_SPECKLE_RATIO * s_out) & (
            fine < s_out + SNAP_SPECKLE_FRACTION * (s_in - s_out))
        out[smooth] = False
    lab, n = ndimage.label(out)
    if n > 1:
        out = _component_holding(lab, n, mask & inner_b)
    return ndimage.binary_fill_holes(out)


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
