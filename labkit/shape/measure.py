"""Per-grain measurement: sphericities, roundness and chart cell of one closed outline.

Definitions (2-D, of the photographed outline):

* sphericity S = r_inscribed / r_circumscribed (thesis eq. 7.1; largest inscribed circle,
  smallest enclosing circle), both to sub-pixel accuracy;
* roundness R = mean radius of the corner circles / r_inscribed (Wadell 1932), each corner
  radius capped at r_inscribed, so a disc gives exactly 1 (:mod:`labkit.shape.corners`);
* regularity = (R + S) / 2 (Cho et al. 2006);
* Zheng & Hryciw (2015) sphericities reported beside S: area A / (pi r_circ^2); diameter
  D_equivalent / D_circumscribed; perimeter (perimeter of the equal-area circle) / P;
  width-to-length W / L of the minimum-area bounding rectangle;
* a quality flag, ``quality``: "ok", or which of rough (rim departing from a circle by
  more than :data:`ROUGH_DEPARTURE` r_inscribed), low contrast, split (cut from touching
  grains) and touching apply, with the measures behind it (``rim_departure``,
  ``contrast``, ``contrast_noise_ratio``, ``touching``).

Coordinates: ``centroid_x_px`` is the image column and ``centroid_y_px`` the row, origin at
the top-left pixel's centre.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from labkit.errors import InputError
from labkit.shape.chart import chart_cell
from labkit.shape.contour import contour_from_field, orient_ccw, resample_closed, smooth_closed
from labkit.shape.corners import Corner, corner_circles, outline_departure, roundness_from_corners
from labkit.shape.geometry import (
    Circle,
    largest_inscribed_circle,
    min_area_rectangle,
    minimum_enclosing_circle,
    polygon_area,
    polygon_centroid,
    polygon_perimeter,
)

__all__ = ["GrainResult", "GrainGeometry", "ImageResult", "CSV_FIELDS", "measure_contour",
           "quality_flag", "QUALITY_FLAGS",
           "measure_image", "measure_mask",
           "measure_outline", "OUTLINE_SMOOTHING", "OUTLINE_SMOOTHING_PX"]

#: Smoothing of the outline before its corners are found (std. dev. along the curve), as
#: a fraction of the equivalent radius (surface roughness is not corners) ...
OUTLINE_SMOOTHING = 0.025
#: ... and not below this many pixels, the smoothing of the outline whose sizes give S
#: (removes the pixel-scale noise of the contour).
OUTLINE_SMOOTHING_PX = 1.2
#: The corner-fit tolerance follows the outline's departure from a circle
#: (:func:`labkit.shape.corners.outline_departure`) read on the outline smoothed at
#: :data:`OUTLINE_SMOOTHING` alone, without the pixel floor, so at the same fraction of the
#: grain's size at every resolution (the corners are still fitted to the floored outline).
#: skimage's coins, R mean at 1x / 3x: 0.834 / 0.876 without, 0.899 / 0.876 with; grains
#: above 48 px equivalent radius are not affected.
DEPARTURE_RELATIVE = True
#: Gaussian blur of a binary mask before its 0.5 iso-line is taken (pixels).
MASK_BLUR_PX = 1.5
#: Noise floor of a binary mask's contour (pixels; see :func:`measure_contour`).
MASK_NOISE_PX = 0.35
#: Points per equivalent radius when the outline is resampled along its length.
POINTS_PER_RADIUS = 160
#: Quality flags (``quality`` in grains.csv; "ok" when none applies). A rim departing from
#: a circle over +/- 0.2 r_inscribed by more than this fraction of r_inscribed is "rough"
#: (clean synthetic grains 0.0005, coins 0.0015-0.003, 1 px RMS roughness at 70 px
#: 0.006: R reads there with errors of about 0.05 instead of 0.002) ...
ROUGH_DEPARTURE = 0.004
#: ... a grain whose contrast is below this many times the background noise, or below
#: :data:`LOW_CONTRAST_RELATIVE` of the photo's typical grain's, is "low contrast" (its
#: edge is placed less surely) ...
LOW_CONTRAST_CNR = 10.0
LOW_CONTRAST_RELATIVE = 0.4
#: ... a grain cut from a touching group by the watershed is "split" (its corners on the
#: cut are excluded from R, its S is that of the cut outline), and one with another grain
#: within 2 px "touching" (its outline there may follow the neighbour's shadow or edge).
QUALITY_FLAGS = ("rough", "low contrast", "split", "touching")


@dataclass(frozen=True, eq=False)
class GrainGeometry:
    """What the figures draw: outline and circles in pixels, frame x right y up
    (x = column, y = -row)."""

    outline: np.ndarray
    inscribed: Circle
    circumscribed: Circle
    corners: tuple[Corner, ...]


@dataclass(frozen=True)
class GrainResult:
    """One grain's measures (every column of ``grains.csv``; lengths in mm)."""

    sample: str
    image: str
    grain: int
    centroid_x_px: float
    centroid_y_px: float
    px_per_mm: float
    area_mm2: float
    equivalent_diameter_mm: float
    perimeter_mm: float
    inscribed_radius_mm: float
    circumscribed_radius_mm: float
    roundness: float
    sphericity: float
    regularity: float
    sphericity_area: float
    sphericity_diameter: float
    sphericity_perimeter: float
    sphericity_width_length: float
    chart_roundness: float
    chart_sphericity: float
    corners: int
    corners_excluded: int
    split: bool
    #: departure of the rim from a circle over +/- 0.2 r_inscribed, fraction of
    #: r_inscribed (:func:`labkit.shape.corners.outline_departure`)
    rim_departure: float = float("nan")
    #: grain-to-background contrast, fraction of the photo's typical grain's
    contrast: float = float("nan")
    contrast_noise_ratio: float = float("nan")
    touching: bool = False
    #: "ok", or the flags of :data:`QUALITY_FLAGS` that apply, joined by ";"
    quality: str = "ok"
    geometry: GrainGeometry | None = field(default=None, compare=False, repr=False)

    def row(self) -> dict:
        """The ``grains.csv`` row (no geometry)."""
        return {k: getattr(self, k) for k in CSV_FIELDS}


CSV_FIELDS = [f.name for f in dataclasses.fields(GrainResult) if f.name != "geometry"]


def measure_contour(xy_px: np.ndarray, px_per_mm: float, *, sample: str = "", image: str = "",
                    grain: int = 1, cut=None, split: bool = False,
                    seed_xy=None, noise_px: float | None = None,
                    contrast: float = float("nan"),
                    contrast_noise_ratio: float = float("nan"),
                    touching: bool = False) -> GrainResult:
    """Measure one closed outline given in pixels (x right, y up: x = column, y = -row).

    Parameters
    ----------
    xy_px : (N, 2) array
        Closed outline (either orientation) in pixels.
    px_per_mm : float
        Scale of the photo.
    cut : (N,) bool array, optional
        Points of ``xy_px`` on an artificial cut (watershed split); corners next to them are
        excluded from R.
    seed_xy : (x, y), optional
        A point deep inside (e.g. the distance-transform maximum), to seed the inscribed
        circle.
    noise_px : float, optional
        Noise of the contour in pixels: a floor of the corner-fit tolerance (default none
        beyond :data:`labkit.shape.corners.FIT_TOLERANCE` r_inscribed; the outline's own
        measured departure from a circle covers a gray-level contour's noise; a binary
        mask's staircase needs about 0.4).
    contrast, contrast_noise_ratio, touching
        What segmentation measured (:class:`labkit.shape.segment.GrainRegion`), for the
        quality flag.
    """
    raw = np.asarray(xy_px, float)
    if cut is not None:
        cut = np.asarray(cut, bool)
        if polygon_area(raw) < 0:
            raw, cut = raw[::-1].copy(), cut[::-1].copy()
    raw = orient_ccw(raw)
    area = polygon_area(raw)
    r_eq = math.sqrt(area / math.pi)
    ds = r_eq / POINTS_PER_RADIUS
    pts, cut_rs = _resample_with_flags(raw, ds, cut)
    ds = polygon_perimeter(pts) / len(pts)
    # sizes (S, area, perimeter) from an outline smoothed only at the pixel scale; corners
    # from one smoothed at the grain's scale too, which removes surface roughness
    c1 = smooth_closed(pts, OUTLINE_SMOOTHING_PX / ds)
    sigma = max(OUTLINE_SMOOTHING * r_eq, OUTLINE_SMOOTHING_PX)
    c_r = c1 if sigma <= OUTLINE_SMOOTHING_PX else smooth_closed(pts, sigma / ds)
    ins = largest_inscribed_circle(c1, seed_xy=None if seed_xy is None else [seed_xy])
    circ = minimum_enclosing_circle(c1)
    dep = outline_departure(c_r, ds, ins.r)
    dep_t = dep
    if DEPARTURE_RELATIVE and OUTLINE_SMOOTHING * r_eq < sigma:
        # the tolerance's departure is read at the same fraction of the grain's size at
        # every resolution: below ~50 px the pixel floor of the smoothing would hide from
        # it the rim's wiggle that a larger photo of the same grain shows (issue 17)
        dep_t = outline_departure(smooth_closed(pts, OUTLINE_SMOOTHING * r_eq / ds), ds, ins.r)
    corners = corner_circles(c_r, ds, ins.r, cut=cut_rs, noise=noise_px, departure=dep_t)
    R = roundness_from_corners(corners, ins.r)
    area = polygon_area(c1)
    perim = polygon_perimeter(c1)
    r_eq = math.sqrt(area / math.pi)
    L, W, _ = min_area_rectangle(c1)
    S = ins.r / circ.r
    cx, cy = polygon_centroid(c1)
    cr, cs = chart_cell(R, S)
    k = px_per_mm
    return GrainResult(
        sample=sample, image=image, grain=int(grain),
        centroid_x_px=cx, centroid_y_px=-cy, px_per_mm=float(px_per_mm),
        area_mm2=area / k**2, equivalent_diameter_mm=2 * r_eq / k, perimeter_mm=perim / k,
        inscribed_radius_mm=ins.r / k, circumscribed_radius_mm=circ.r / k,
        roundness=R, sphericity=S, regularity=(R + S) / 2,
        sphericity_area=area / (math.pi * circ.r**2),
        sphericity_diameter=r_eq / circ.r,
        sphericity_perimeter=2 * math.pi * r_eq / perim,
        sphericity_width_length=W / L,
        chart_roundness=cr, chart_sphericity=cs,
        corners=sum(not c.excluded for c in corners),
        corners_excluded=sum(c.excluded for c in corners),
        split=bool(split),
        rim_departure=dep / ins.r, contrast=float(contrast),
        contrast_noise_ratio=float(contrast_noise_ratio), touching=bool(touching),
        quality=quality_flag(dep / ins.r, contrast, contrast_noise_ratio, split, touching),
        geometry=GrainGeometry(c1, ins, circ, tuple(corners)),
    )


def quality_flag(rim_departure: float, contrast: float, contrast_noise_ratio: float,
                 split: bool, touching: bool) -> str:
    """The ``quality`` column: "ok", or the flags that apply, joined by ";".

    NaN measures (a mask has no contrast) raise no flag.

    Examples
    --------
    >>> quality_flag(0.0005, 1.0, 90.0, False, False)
    'ok'
    >>> quality_flag(0.006, 0.3, 90.0, True, True)
    'rough;low contrast;split'
    """
    flags = []
    if rim_departure > ROUGH_DEPARTURE:
        flags.append("rough")
    if contrast < LOW_CONTRAST_RELATIVE or contrast_noise_ratio < LOW_CONTRAST_CNR:
        flags.append("low contrast")
    if split:
        flags.append("split")
    elif touching:
        flags.append("touching")
    return ";".join(flags) or "ok"


def _resample_with_flags(raw, ds, flags):
    pts = resample_closed(raw, ds)
    if flags is None:
        return pts, None
    closed = np.vstack([raw, raw[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    t = np.arange(len(pts)) * (s[-1] / len(pts))
    seg = np.clip(np.searchsorted(s, t, side="right") - 1, 0, len(raw) - 1)
    return pts, flags[seg] | flags[(seg + 1) % len(raw)]


def measure_outline(xy, *, sample: str = "", image: str = "", grain: int = 1) -> GrainResult:
    """Measure an outline given in mm (x right, y up), e.g. a clump's silhouette or a grain
    read back from ``outlines.json``.

    The outline is measured by the same code as photos, at a nominal resolution of 160
    points per equivalent radius with no pixel noise floor beyond that scale; the
    ``*_px`` fields are in that nominal pixel (1 px = equivalent radius / 100).

    Examples
    --------
    >>> from labkit.shape.synth import rounded_rectangle
    >>> g = rounded_rectangle(2.0, 1.0, 0.5)
    >>> m = measure_outline(g.outline)
    >>> round(g.roundness, 3), round(m.roundness, 2), round(g.sphericity, 3), round(m.sphericity, 3)
    (0.5, 0.5, 0.481, 0.481)
    """
    xy = np.asarray(xy, float)
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 3 or not np.isfinite(xy).all():
        raise InputError(f"expected an (N, 2) array of finite x, y with N >= 3, got shape "
                         f"{xy.shape}", field="outline")
    a = abs(polygon_area(xy))
    if a <= 0:
        raise InputError("the outline has no area", field="outline")
    scale = 100.0 / math.sqrt(a / math.pi)  # nominal pixels per mm
    return measure_contour(xy * scale, scale, sample=sample, image=image, grain=grain)


def measure_mask(mask, px_per_mm: float, *, sample: str = "", image: str = "",
                 min_area_px: int = 50) -> list[GrainResult]:
    """Measure every grain (8-connected component) of a boolean mask, by the same code as
    the photos.

    Components touching the border and components under ``min_area_px`` pixels are skipped;
    holes are filled. The sub-pixel outline is the 0.5 iso-line of the mask smoothed by a
    Gaussian of :data:`MASK_BLUR_PX`; a binary staircase is coarser than a gray-level edge,
    so expect S about 0.01 low on a 60 px disc (a photo's gray edge does better), and
    rasterise at >= 100 px inscribed radius, or call :func:`measure_outline` on the exact
    outline, when the values matter. Rows are image rows (``mask[row, col]``).

    Parameters
    ----------
    mask : 2-D bool array, or float array of area coverage in [0, 1]
        True on the grains. A float array is read as each pixel's covered fraction (an
        anti-aliased rasterisation); its outline is then as good as a photo's.
    px_per_mm : float
        Pixels per millimetre (> 0).

    Returns
    -------
    list of GrainResult
        Numbered 1, 2, ... in order of the component labels (row-major scan).

    Examples
    --------
    >>> yy, xx = np.mgrid[0:200, 0:200]
    >>> res = measure_mask((xx - 100) ** 2 + (yy - 90) ** 2 <= 60 ** 2, px_per_mm=10.0)
    >>> len(res), round(res[0].roundness, 2), round(res[0].sphericity, 2)  # staircase: S 0.99
    (1, 1.0, 0.99)
    >>> round(res[0].centroid_x_px, 1), round(res[0].centroid_y_px, 1)
    (100.0, 90.0)

    An anti-aliased (coverage) mask of a rounded rectangle, R = 0.3 and
    S = 1 / (sqrt(1.2^2 + 0.7^2) + 0.3) = 0.5920:

    >>> from labkit.shape.synth import render_photo, rounded_rectangle
    >>> g = rounded_rectangle(1.5, 1.0, 0.3).scaled(60)
    >>> p = render_photo([g], [(150, 120)], (240, 300), blur_px=0, noise=0, light_gradient=0,
    ...                  contrast=0.8, dark_on_light=False)
    >>> cov = (p.image / 255.0 - 0.15) / 0.8
    >>> r = measure_mask(cov, px_per_mm=10.0)[0]
    >>> round(r.roundness, 2), round(r.sphericity, 3)
    (0.3, 0.592)
    """
    from scipy import ndimage

    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise InputError(f"expected a 2-D mask, got {mask.ndim} dimensions", field="mask")
    if not (np.isfinite(px_per_mm) and px_per_mm > 0):
        raise InputError(f"px_per_mm must be a number > 0, got {px_per_mm!r}",
                         field="px_per_mm")
    coverage = None
    if np.issubdtype(mask.dtype, np.floating):
        coverage = np.clip(np.nan_to_num(mask.astype(float)), 0.0, 1.0)
        mask = coverage > 0.5
    mask = ndimage.binary_fill_holes(mask.astype(bool))
    lab, n = ndimage.label(mask, structure=np.ones((3, 3)))
    out = []
    H, W = mask.shape
    for k, sl in enumerate(ndimage.find_objects(lab), start=1):
        if sl is None:
            continue
        r0, r1 = max(sl[0].start - 4, 0), min(sl[0].stop + 4, H)
        c0, c1 = max(sl[1].start - 4, 0), min(sl[1].stop + 4, W)
        own = lab[r0:r1, c0:c1] == k
        if own.sum() < min_area_px:
            continue
        if sl[0].start == 0 or sl[1].start == 0 or sl[0].stop == H or sl[1].stop == W:
            continue
        if coverage is None:
            fld = ndimage.gaussian_filter(own.astype(float), MASK_BLUR_PX)
            noise = MASK_NOISE_PX
        else:
            near = ndimage.binary_dilation(own, iterations=2)
            others = (lab[r0:r1, c0:c1] > 0) & ~own
            fld = np.where(near & ~others, coverage[r0:r1, c0:c1], 0.0)
            fld = ndimage.gaussian_filter(fld, 0.7)
            noise = None
        xy = contour_from_field(fld, 0.5, offset=(r0, c0))
        if xy is None:
            continue
        out.append(measure_contour(xy, px_per_mm, sample=sample, image=image,
                                   grain=len(out) + 1, noise_px=noise))
    return out


@dataclass(frozen=True, eq=False)
class ImageResult:
    """Every grain of one photo and what segmentation left out."""

    grains: list
    polarity: str
    excluded_border: int
    excluded_specks: int
    failed_grains: int = 0
    #: (reason, x, y, width, height) of components left out (see Segmentation.excluded)
    excluded: tuple = ()
    #: what a person should check (see Segmentation.warnings)
    warnings: tuple = ()


def measure_image(image, px_per_mm: float, *, sample: str = "", image_name: str = "",
                  min_grain_px: int | None = None, split_touching: bool = True) -> ImageResult:
    """Segment a photo (:func:`labkit.shape.segment.segment_image`) and measure each grain.

    Parameters
    ----------
    image : 2-D or 3-D array
        8/16-bit or float, gray or RGB; grains dark on light or light on dark.
    px_per_mm : float
        Pixels per millimetre (> 0).
    min_grain_px : int, optional
        Smaller components are specks (default
        :data:`labkit.shape.segment.MIN_GRAIN_PX`).
    """
    from labkit.shape.segment import MIN_GRAIN_PX, segment_image

    if not (np.isfinite(px_per_mm) and px_per_mm > 0):
        raise InputError(f"px_per_mm must be a number > 0, got {px_per_mm!r}",
                         field="px_per_mm")
    seg = segment_image(image, min_grain_px=min_grain_px or MIN_GRAIN_PX,
                        split_touching=split_touching)
    out, failed = [], 0
    for reg in seg.grains:
        xy = contour_from_field(reg.field, reg.level, offset=reg.offset)
        if xy is None or len(xy) < 16:
            failed += 1
            continue
        cut = None
        if reg.split:
            rows = np.clip(np.round(-xy[:, 1] - reg.offset[0]).astype(int), 0,
                           reg.cut.shape[0] - 1)
            cols = np.clip(np.round(xy[:, 0] - reg.offset[1]).astype(int), 0,
                           reg.cut.shape[1] - 1)
            cut = reg.cut[rows, cols]
        try:
            out.append(measure_contour(xy, px_per_mm, sample=sample, image=image_name,
                                       grain=len(out) + 1, cut=cut, split=reg.split,
                                       seed_xy=reg.seed_xy, contrast=reg.contrast,
                                       contrast_noise_ratio=reg.contrast_noise_ratio,
                                       touching=reg.touching))
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            failed += 1
    return ImageResult(out, seg.polarity, seg.excluded_border, seg.excluded_specks, failed,
                       seg.excluded, seg.warnings)
