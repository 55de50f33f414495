"""Segmentation of grain photos: polarity, uneven light, touching grains, border and specks.

Steps (:func:`segment_image`):

1. gray level in [0, 1] (8 or 16 bit, gray or colour);
2. polarity: the background is the class (Otsu) that holds most of the image border;
3. illumination: a quadratic surface is fitted to the background pixels and divided out;
   the image is then rescaled to a *grain field* f, 0 on the background and 1 in the
   grains (the larger of that and the same with the surface subtracted, so that added
   light such as glare does not dim the grains under it);
4. mask: the connected regions of f > :data:`GROW_LEVEL` that reach f > 1/2 somewhere
   (hysteresis, after a Gaussian of :data:`DENOISE_PX`), holes filled, so a grain dimmer
   than the photo's typical one, or one with dark texture, is found whole; components
   under the minimum size are specks, components touching the image border are excluded
   (both counted; a warning when specks hold more than :data:`SPECK_WARN_FRACTION` of the
   foreground);
5. touching grains: a component that is not convex enough is split by a distance-transform
   watershed; two parts stay one grain unless the neck between them is narrower than
   :data:`NECK_RATIO` of the smaller part's inscribed radius;
6. per grain, a local field (other grains blanked) normalised between the background
   ring round the grain and the grain's own level next to each edge point (its interior
   carried outwards by a normalised Gaussian convolution, so mottled or unevenly coloured
   grains keep their edges), whose 1/2 iso-line
   (:func:`labkit.shape.contour.contour_from_field`) is the sub-pixel outline; the
   grain's closed interior is lifted to the grain level first, so texture and highlights
   at the rim do not bite into it (:data:`CLOSE_FRACTION`); outline points on a watershed
   cut are flagged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from labkit.errors import InputError

__all__ = ["GrainRegion", "Segmentation", "to_gray", "detect_polarity", "segment_image",
           "DENOISE_PX", "NECK_RATIO", "MIN_GRAIN_PX", "SOLIDITY_SPLIT"]

#: Gaussian denoising of the grain field before contouring (pixels).
DENOISE_PX = 1.0
#: The grain field is the larger of the multiplicative one (the photo divided by its
#: fitted background: uneven lighting) and an additive one (the photo minus it: glare, a
#: backdrop lit from one side). skimage's coins: 24 of 24 found whole, 22 with the
#: multiplicative field alone (two coins in a corner brightened by glare).
ADDITIVE_FIELD = True
#: Split two parts of a component when neck half-width < NECK_RATIO x the smaller
#: part's largest distance-transform value.
NECK_RATIO = 0.7
#: Depth (pixels) of the grain interior whose level is carried to the edge ...
INNER_PX = 4
#: ... by a normalised Gaussian convolution of this width (pixels; 0: one level per grain).
LOCAL_LEVEL_PX = 4.0
#: Components with fewer pixels than this are specks (default; ``min_grain_px``).
MIN_GRAIN_PX = 300
#: Components with solidity (area / convex-hull area) above this are not tested for
#: splitting.
SOLIDITY_SPLIT = 0.96
#: A grain is a connected region of the grain field above this level that reaches 1/2
#: somewhere (hysteresis): a grain dimmer than the photo's typical one, or a textured
#: one, is found whole instead of as fragments or not at all.
GROW_LEVEL = 0.3
#: A region above :data:`GROW_LEVEL` that never reaches 1/2 is a (dim) grain when it is
#: at least the minimum grain size and at least this solid (area / convex-hull area).
DIM_GRAIN_SOLIDITY = 0.85
#: Rim texture (dark patches, highlights) must not bite into the outline: the grain's own
#: region (local field above 1/2) is closed by a disc of this fraction of its equivalent
#: radius (at least :data:`CLOSE_MIN_PX`) and its interior, more than
#: :data:`EDGE_KEEP_PX` from that closed boundary, is set to the grain level; the
#: sub-pixel edge is still read on the field's own ramp.
CLOSE_FRACTION = 0.15
CLOSE_MIN_PX = 2
EDGE_KEEP_PX = 2
#: Warn when specks (components under the minimum size), or fragments, hold more than this
#: fraction of the foreground pixels: the photo is probably not segmented as it should be.
SPECK_WARN_FRACTION = 0.05
#: A part of a watershed-split group smaller than this fraction of the group's largest
#: part is a fragment (measured as a grain, and counted for the warning).
FRAGMENT_FRACTION = 0.15


@dataclass(frozen=True, eq=False)
class GrainRegion:
    """One grain ready for contouring: a local field, its iso-level and its cut mask."""

    field: np.ndarray
    level: float
    offset: tuple[int, int]
    cut: np.ndarray
    seed_xy: tuple[float, float]
    split: bool
    area_px: int
    #: grain level minus background level in the grain field (1 for the photo's typical
    #: grain)
    contrast: float = float("nan")
    #: that contrast over the robust noise (1.4826 MAD) of the background round the grain
    contrast_noise_ratio: float = float("nan")
    #: another grain lies within 2 px (a split grain always does)
    touching: bool = False


@dataclass(frozen=True, eq=False)
class Segmentation:
    """All grains of a photo and what was left out."""

    grains: list
    polarity: str
    excluded_border: int
    excluded_specks: int
    labels: np.ndarray = field(repr=False)
    #: (reason, x, y, width, height) in pixels of each component left out ("border"; specks
    #: are only counted)
    excluded: tuple = ()
    #: what a person should check (a large share of the foreground in specks or fragments)
    warnings: tuple = ()
    #: fraction of the foreground pixels in specks
    speck_fraction: float = 0.0


def to_gray(image: np.ndarray) -> np.ndarray:
    """Gray level in [0, 1] as float32 from an 8/16-bit or float, gray/RGB/RGBA image.

    Examples
    --------
    >>> to_gray(np.array([[0, 65535]], np.uint16)).tolist()
    [[0.0, 1.0]]
    """
    img = np.asarray(image)
    if img.ndim == 3:
        if img.shape[2] == 4:
            img = img[..., :3]
        if img.shape[2] == 3:
            w = np.array([0.299, 0.587, 0.114], np.float32)
            img = img.astype(np.float32) @ w
        elif img.shape[2] == 1:
            img = img[..., 0]
    if img.ndim != 2:
        raise InputError(f"expected a 2-D gray or RGB image, got shape {np.shape(image)}")
    if np.issubdtype(np.asarray(image).dtype, np.integer):
        full = float(np.iinfo(np.asarray(image).dtype).max)
    else:
        full = float(np.nanmax(img)) if np.nanmax(img) > 1 else 1.0
    return (np.asarray(img, np.float32) / full).astype(np.float32)


def _otsu(values: np.ndarray) -> float:
    from skimage.filters import threshold_otsu

    return float(threshold_otsu(np.asarray(values, np.float32), nbins=256))


def detect_polarity(gray: np.ndarray) -> str:
    """``"dark_on_light"`` or ``"light_on_dark"``: the image border is mostly background.

    Examples
    --------
    >>> img = np.full((50, 50), 0.9); img[20:30, 20:30] = 0.2
    >>> detect_polarity(img)
    'dark_on_light'
    """
    t = _otsu(gray[::4, ::4].ravel() if min(gray.shape) >= 200 else gray.ravel())
    b = np.concatenate([gray[:3].ravel(), gray[-3:].ravel(), gray[:, :3].ravel(),
                        gray[:, -3:].ravel()])
    return "dark_on_light" if np.mean(b > t) >= 0.5 else "light_on_dark"


def _fit_background(gray, bg_small, q):
    """Quadratic surface through the background: ``bg_small`` is the background mask of
    ``gray[::q, ::q]``; the fit uses every 4th of those samples."""
    import cv2

    H, W = gray.shape
    small = gray[::q, ::q]
    sel = np.zeros_like(bg_small)
    sel[::4, ::4] = bg_small[::4, ::4]
    v = small[sel].astype(np.float64)
    if v.size < 20:
        level = float(np.median(small[bg_small])) if bg_small.any() else 1.0
        return np.full_like(gray, level)
    yy, xx = np.nonzero(sel)
    u, w = (xx * q) / W - 0.5, (yy * q) / H - 0.5
    A = np.column_stack([np.ones_like(u), u, w, u * u, u * w, w * w])
    coef = np.linalg.solve(A.T @ A + 1e-12 * np.eye(6), A.T @ v)
    # one robust pass: drop background samples far from the surface (shadows, dust)
    r = v - A @ coef
    keep = np.abs(r) < 3 * 1.4826 * np.median(np.abs(r)) + 1e-6
    if keep.sum() > 20:
        Ak = A[keep]
        coef = np.linalg.solve(Ak.T @ Ak + 1e-12 * np.eye(6), Ak.T @ v[keep])
    # the surface is smooth: evaluate it on a coarse grid and interpolate
    gh, gw = max(H // 16, 2), max(W // 16, 2)
    U, V = np.meshgrid((np.arange(gw) + 0.5) / gw - 0.5, (np.arange(gh) + 0.5) / gh - 0.5)
    coarse = (coef[0] + coef[1] * U + coef[2] * V + coef[3] * U * U + coef[4] * U * V
              + coef[5] * V * V).astype(np.float32)
    return cv2.resize(coarse, (W, H), interpolation=cv2.INTER_LINEAR)


def grain_field(gray: np.ndarray) -> tuple[np.ndarray, str]:
    """Illumination-corrected grain field (0 background, about 1 in grains) and polarity.

    The class statistics are taken on a 1-in-4 subsample (the image is large and smooth at
    that scale); the correction itself is applied at full resolution.
    """
    q = 4 if min(gray.shape) >= 200 else 1
    small = gray[::q, ::q]
    polarity = detect_polarity(gray)
    t = _otsu(small.ravel())
    fg0 = small < t if polarity == "dark_on_light" else small > t
    bg_small = ~_dilate(fg0, max(1, 4 // q))
    model = _fit_background(gray, bg_small, q)
    lo = max(float(np.median(model[::16, ::16])) * 0.05, 1e-4)
    corr = gray / np.maximum(model, lo)
    cs = corr[::q, ::q]
    t1 = _otsu(cs.ravel())
    fg1 = cs < t1 if polarity == "dark_on_light" else cs > t1
    inner = _erode(fg1, 1)
    fg_level = float(np.median(cs[inner])) if inner.any() else \
        (float(np.median(cs[fg1])) if fg1.any() else 0.0)
    if abs(fg_level - 1.0) < 1e-3:
        return np.zeros_like(gray), polarity
    f = ((corr - 1.0) / (fg_level - 1.0)).astype(np.float32)
    if ADDITIVE_FIELD:
        # the same grains read against an additive background (glare, a backdrop lit from
        # one side add light; they do not multiply it): a grain is where either model
        # sees one
        diff = gray - model
        ds = diff[::q, ::q]
        add_level = float(np.median(ds[inner])) if inner.any() else 0.0
        if abs(add_level) > 1e-3:
            f = np.maximum(f, (diff / add_level).astype(np.float32))
    return f, polarity


def _split_component(own: np.ndarray):
    """Watershed split of one component; returns (labels, n) of the parts."""
    from skimage.feature import peak_local_max
    from skimage.segmentation import watershed

    edt = ndimage.distance_transform_edt(own)
    dmax = float(edt.max())
    peaks = peak_local_max(edt, min_distance=max(3, int(0.35 * dmax)),
                           threshold_abs=0.35 * dmax, labels=own.astype(int),
                           exclude_border=False)
    if len(peaks) < 2:
        return own.astype(int), 1
    markers = np.zeros(own.shape, int)
    for i, (r, c) in enumerate(peaks, start=1):
        markers[r, c] = i
    lab = watershed(-edt, markers, mask=own)
    n = int(lab.max())
    peak_d = np.array([edt[lab == i].max() for i in range(1, n + 1)])
    # neck between each pair of adjacent parts: the largest EDT on their common boundary
    parent = list(range(n + 1))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    necks = {}
    H, W = lab.shape
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        if dc >= 0:
            la, lb = lab[dr:, dc:], lab[:H - dr, :W - dc]
            ea, eb = edt[dr:, dc:], edt[:H - dr, :W - dc]
        else:
            la, lb = lab[dr:, :W + dc], lab[:H - dr, -dc:]
            ea, eb = edt[dr:, :W + dc], edt[:H - dr, -dc:]
        m = (la != lb) & (la > 0) & (lb > 0)
        for x, y, d in zip(la[m], lb[m], np.minimum(ea[m], eb[m]), strict=True):
            key = (int(min(x, y)), int(max(x, y)))
            if d > necks.get(key, 0.0):
                necks[key] = float(d)
    for (x, y), d in sorted(necks.items(), key=lambda kv: -kv[1]):
        if d >= NECK_RATIO * min(peak_d[x - 1], peak_d[y - 1]):
            parent[find(x)] = find(y)
    roots = {}
    out = np.zeros_like(lab)
    for i in range(1, n + 1):
        r = find(i)
        roots.setdefault(r, len(roots) + 1)
        out[lab == i] = roots[r]
    return out, len(roots)


def segment_image(image: np.ndarray, *, min_grain_px: int = MIN_GRAIN_PX,
                  split_touching: bool = True) -> Segmentation:
    """Find the grains of a photo (see the module notes for the steps)."""
    gray = to_gray(image)
    if gray.shape[0] < 16 or gray.shape[1] < 16:
        raise InputError(f"image too small ({gray.shape[1]} x {gray.shape[0]} px)")
    f, polarity = grain_field(gray)
    import cv2

    fs = cv2.GaussianBlur(f, (0, 0), DENOISE_PX, borderType=cv2.BORDER_REPLICATE)
    # hysteresis: components above GROW_LEVEL, kept when they reach 1/2 somewhere
    raw = (fs > GROW_LEVEL).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(raw, connectivity=8, ltype=cv2.CV_32S)
    strong = np.bincount(lab[fs > 0.5], minlength=n) > 0
    H, W = raw.shape
    grains, n_border, n_speck, excluded, speck_px = [], 0, 0, [], 0
    n_frag, frag_px = 0, 0
    labels = np.zeros((H, W), np.int32)
    next_label = 1
    parts = []
    fg_px = 0
    for k in range(1, n):
        x0, y0, w0, h0, a0 = (int(v) for v in stats[k])
        if not strong[k]:
            # a dim grain (all of it below 1/2, where the photo's contrast is low) is a
            # region above GROW_LEVEL as big as a grain and compact; background noise
            # above it comes in specks, leftover shading in sprawling patches
            if a0 < min_grain_px or _solidity(
                    lab[y0:y0 + h0, x0:x0 + w0] == k) < DIM_GRAIN_SOLIDITY:
                continue
        fg_px += a0
        if a0 < min_grain_px // 4:  # a speck even with holes filled: skip the work
            n_speck += 1
            speck_px += a0
            continue
        sl = (slice(y0, y0 + h0), slice(x0, x0 + w0))
        own = ndimage.binary_fill_holes(lab[sl] == k)
        area = int(own.sum())
        if area < min_grain_px:
            n_speck += 1
            speck_px += a0
            continue
        if sl[0].start == 0 or sl[1].start == 0 or sl[0].stop == H or sl[1].stop == W:
            n_border += 1
            excluded.append(("border", x0, y0, w0, h0))
            continue
        sub, m = own.astype(int), 1
        if split_touching and _solidity(own) < SOLIDITY_SPLIT:
            sub, m = _split_component(own)
            if m > 1:
                sizes = np.bincount(sub[own], minlength=m + 1)[1:]
                small = sizes < FRAGMENT_FRACTION * sizes.max()
                n_frag += int(small.sum())
                frag_px += int(sizes[small].sum())
        view = labels[sl]
        view[own] = (sub[own] + next_label - 1).astype(np.int32)
        for j in range(1, m + 1):
            parts.append((next_label + j - 1, sl, m > 1))
        next_label += m
    for lbl, sl, was_split in parts:
        r0, r1 = max(sl[0].start - 10, 0), min(sl[0].stop + 10, H)
        c0, c1 = max(sl[1].start - 10, 0), min(sl[1].stop + 10, W)
        L = labels[r0:r1, c0:c1]
        own = L == lbl
        area = int(own.sum())
        if area < min_grain_px:
            n_speck += 1
            continue
        other = (L > 0) & ~own
        near = _dilate(own, 3)
        fcrop = f[r0:r1, c0:c1]
        fscrop = fs[r0:r1, c0:c1]
        inner = _erode(own, INNER_PX)
        fg = float(np.median(fcrop[inner])) if inner.sum() > 10 else 1.0
        ring = _dilate(own, 8) & ~near & ~_dilate(L > 0, 3)
        bg = float(np.median(fcrop[ring])) if ring.sum() > 10 else 0.0
        noise = (1.4826 * float(np.median(np.abs(fcrop[ring] - bg)))
                 if ring.sum() > 10 else float("nan"))
        touching = bool((_dilate(own, 2) & other).any())
        if LOCAL_LEVEL_PX > 0 and inner.sum() > 10:
            # the grain's own level next to each edge point (texture, uneven colour): the
            # interior's level carried outwards by normalised convolution, so the edge is
            # taken half-way between the local grain level and the background
            w = cv2.GaussianBlur(inner.astype(np.float32), (0, 0), LOCAL_LEVEL_PX)
            v = cv2.GaussianBlur(np.where(inner, fscrop, 0).astype(np.float32), (0, 0),
                                 LOCAL_LEVEL_PX)
            local = np.where(w > 0.02, v / np.maximum(w, 1e-6), fg)
            local = np.clip(local, bg + 0.25 * (fg - bg), None)
            fld = np.where(near & ~other, (fscrop - bg) / (local - bg), 0.0)
            fld = np.where(near & ~other, _fill_rim_bites(fld, own), 0.0)
            level = 0.5
        else:
            fld = np.where(near & ~other, fscrop, 0.0)
            level = 0.5 * (fg + bg)
        cut = _dilate(other, 2) if was_split else np.zeros_like(own)
        edt = cv2.distanceTransform(own.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        rr, cc = np.unravel_index(int(np.argmax(edt)), edt.shape)
        grains.append(GrainRegion(fld, level, (r0, c0), cut, (float(c0 + cc), -float(r0 + rr)),
                                  was_split, area, fg - bg,
                                  (fg - bg) / noise if noise > 0 else float("inf"),
                                  touching or was_split))
    warnings = []
    if fg_px and speck_px > SPECK_WARN_FRACTION * fg_px:
        warnings.append(f"{100 * speck_px / fg_px:.0f} % of the foreground ({n_speck} specks "
                        f"under {min_grain_px} px) is too small to measure: grains may be "
                        f"breaking up (low contrast, texture) or the minimum size is too big")
    if fg_px and frag_px > SPECK_WARN_FRACTION * fg_px:
        warnings.append(f"{100 * frag_px / fg_px:.0f} % of the foreground is in {n_frag} "
                        f"fragments of split groups (under {FRAGMENT_FRACTION:.0%} of the "
                        f"group's largest part): grains may be cut apart by texture")
    return Segmentation(grains, polarity, n_border, n_speck, labels, tuple(excluded),
                        tuple(warnings), speck_px / max(fg_px, 1))


def _fill_rim_bites(fld: np.ndarray, own: np.ndarray) -> np.ndarray:
    """The local field with the grain's interior set to at least 1: the interior of the
    closed, hole-filled region above 1/2, minus a band of :data:`EDGE_KEEP_PX` at its
    boundary (where the edge's own ramp gives the sub-pixel outline)."""
    import cv2

    r_eq = float(np.sqrt(own.sum() / np.pi))
    rc = max(CLOSE_MIN_PX, int(round(CLOSE_FRACTION * r_eq)))
    b = (fld > 0.5).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(b, connectivity=8, ltype=cv2.CV_32S)
    if n < 2:
        return fld
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    pad = rc + 1
    reg = np.pad((lab == k).astype(np.uint8), pad)
    reg = cv2.morphologyEx(reg, cv2.MORPH_CLOSE, _disk(rc))
    # holes filled: the outer contours drawn filled (faster than a flood fill from outside)
    cnts, _ = cv2.findContours(reg, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    reg = cv2.drawContours(np.zeros_like(reg), cnts, -1, 1, cv2.FILLED)[pad:-pad, pad:-pad]
    inner = _erode(reg, EDGE_KEEP_PX)
    return np.where(inner, np.maximum(fld, 1.0), fld)


def _disk(r: int):
    import cv2

    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    import cv2

    return cv2.dilate(mask.astype(np.uint8), _disk(r)).astype(bool)


def _erode(mask: np.ndarray, r: int) -> np.ndarray:
    import cv2

    return cv2.erode(mask.astype(np.uint8), _disk(r), borderValue=0).astype(bool)


def _solidity(own: np.ndarray) -> float:
    """Area / convex-hull area of the component's outer pixel-centre contour."""
    import cv2

    cnts, _ = cv2.findContours(own.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cnts:
        return 1.0
    c = max(cnts, key=len)
    hull = cv2.contourArea(cv2.convexHull(c))
    return float(cv2.contourArea(c) / hull) if hull > 0 else 1.0
