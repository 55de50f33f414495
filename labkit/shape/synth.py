"""Synthetic grains with analytically known roundness and sphericity, and photos of them.

Every synthetic grain is a convex *core* polygon dilated by a disc of radius ``rc`` (a
Minkowski sum): all its corners are circular arcs of radius ``rc`` joined tangentially by
straight sides. For such a grain, exactly,

* r_inscribed = r_in(core) + rc and r_circumscribed = r_mec(core) + rc (dilating a convex set
  by a disc adds the disc's radius to both);
* roundness R = rc / r_inscribed (every corner circle has radius rc; Wadell);
* sphericity S = r_inscribed / r_circumscribed.

Special cases, with the issue's formulas: rounded rectangle (half sides a >= b):
R = rc/b, S = b / (sqrt((a-rc)^2 + (b-rc)^2) + rc); rounded regular n-gon of apothem h:
R = rc/h, S = h / ((h-rc)/cos(pi/n) + rc); stadium (core a segment) R = 1, S = b/a;
disc (core a point) R = S = 1. Irregular grains use a random convex core.

Photos: grains are rasterised with 4 x 4 super-sampling (area coverage), then blurred,
lit unevenly, given noise and quantised, dark on light or light on dark.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from labkit.shape.geometry import (
    chebyshev_inradius,
    convex_hull,
    minimum_enclosing_circle,
    polygon_area,
    polygon_centroid,
)

__all__ = [
    "SynthGrain",
    "rounded_polygon",
    "rounded_rectangle",
    "rounded_ngon",
    "stadium",
    "disc",
    "irregular_grain",
    "grain_outline_for",
    "Photo",
    "render_photo",
    "random_photo",
    "write_photo_folder",
]


@dataclass(frozen=True, eq=False)
class SynthGrain:
    """A synthetic grain outline and its exact shape values.

    Attributes
    ----------
    outline : (N, 2) array
        Closed polygon, counter-clockwise, x right y up, no repeated last point, centred on
        its area centroid. Same length unit as the radii.
    roundness, sphericity : float
        Exact values of the analytic shape (R = rc / r_in, S = r_in / r_circ).
    inscribed_radius, circumscribed_radius, corner_radius : float
    kind : str
        ``rounded_rectangle``, ``rounded_ngon``, ``stadium``, ``disc``, ``irregular`` or
        ``rounded_polygon``.
    """

    outline: np.ndarray
    roundness: float
    sphericity: float
    inscribed_radius: float
    circumscribed_radius: float
    corner_radius: float
    kind: str = "rounded_polygon"
    params: dict = field(default_factory=dict)

    def rotated(self, angle_rad: float) -> SynthGrain:
        """The same grain turned counter-clockwise by ``angle_rad`` about its centroid."""
        c, s = math.cos(angle_rad), math.sin(angle_rad)
        xy = self.outline @ np.array([[c, s], [-s, c]])
        return SynthGrain(xy, self.roundness, self.sphericity, self.inscribed_radius,
                          self.circumscribed_radius, self.corner_radius, self.kind,
                          dict(self.params))

    def scaled(self, factor: float) -> SynthGrain:
        """The same grain scaled by ``factor`` (R and S unchanged)."""
        return SynthGrain(self.outline * factor, self.roundness, self.sphericity,
                          self.inscribed_radius * factor, self.circumscribed_radius * factor,
                          self.corner_radius * factor, self.kind, dict(self.params))


def rounded_polygon(core: np.ndarray, rc: float, step: float | None = None,
                    kind: str = "rounded_polygon", params: dict | None = None) -> SynthGrain:
    """Dilate a convex core polygon by a disc of radius ``rc``; exact R and S.

    Parameters
    ----------
    core : (K, 2) array
        Convex polygon (any orientation), a segment (K = 2) or a point (K = 1).
    rc : float
        Corner radius (>= 0).
    step : float, optional
        Spacing of the outline's points (default: 1/2000 of the perimeter).

    Examples
    --------
    >>> g = rounded_polygon(np.array([[-1.0, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]), 0.5)
    >>> round(g.roundness, 6), round(g.sphericity, 6)   # R = .5/1, S = 1/(sqrt(1.25)+.5)
    (0.5, 0.618034)
    """
    core = np.atleast_2d(np.asarray(core, float))
    if rc < 0:
        raise ValueError(f"rc must be >= 0, got {rc}")
    if len(core) >= 3:
        core = convex_hull(core)
    elif len(core) == 2 and np.allclose(core[0], core[1]):
        core = core[:1]
    mec = minimum_enclosing_circle(core) if len(core) > 1 else None
    r_mec = (mec.r if mec is not None else 0.0) + rc
    r_in = (chebyshev_inradius(core).r if len(core) >= 3 else 0.0) + rc
    if r_in <= 0:
        raise ValueError("a grain needs rc > 0 or a core with an area")
    if step is None:
        perim = 2 * math.pi * rc + _core_perimeter(core)
        step = perim / 2000.0
    xy = _dilate(core, rc, step)
    cx, cy = polygon_centroid(xy)
    xy = xy - [cx, cy]
    return SynthGrain(xy, rc / r_in, r_in / r_mec, r_in, r_mec, rc, kind, params or {})


def _core_perimeter(core):
    if len(core) == 1:
        return 0.0
    if len(core) == 2:
        return 2 * float(np.hypot(*(core[1] - core[0])))
    return float(np.hypot(*np.diff(np.vstack([core, core[:1]]), axis=0).T).sum())


def _dilate(core: np.ndarray, rc: float, step: float) -> np.ndarray:
    if len(core) == 1:
        n = max(int(math.ceil(2 * math.pi * rc / step)), 16)
        t = np.arange(n) * 2 * math.pi / n
        return core[0] + rc * np.column_stack([np.cos(t), np.sin(t)])
    if len(core) == 2:
        loop = core  # a segment: each end turns by pi, a half circle
    else:
        if polygon_area(core) < 0:
            core = core[::-1]
        loop = core
    k = len(loop)
    pts = []
    for i in range(k):
        p_prev, p, p_next = loop[i - 1], loop[i], loop[(i + 1) % k]
        e_in = p - p_prev
        e_out = p_next - p
        # outward normals (right of the direction of travel, counter-clockwise loop)
        a0 = math.atan2(-e_in[0], e_in[1])
        a1 = math.atan2(-e_out[0], e_out[1])
        turn = (a1 - a0) % (2 * math.pi)
        n_arc = max(int(math.ceil(turn * rc / step)), 1) if rc > 0 else 1
        t = a0 + turn * np.arange(n_arc + 1) / n_arc
        arc = p + rc * np.column_stack([np.cos(t), np.sin(t)])
        pts.append(arc)
        # straight side to the next vertex
        q0 = arc[-1]
        q1 = p_next + (arc[-1] - p)
        L = float(np.hypot(*(q1 - q0)))
        n_side = int(L // step)
        if n_side > 1:
            s = np.arange(1, n_side) / n_side
            pts.append(q0 + s[:, None] * (q1 - q0))
    xy = np.vstack(pts)
    keep = np.ones(len(xy), bool)
    d = np.hypot(*np.diff(np.vstack([xy, xy[:1]]), axis=0).T)
    keep[1:] = d[:-1] > 1e-9 * max(rc, 1e-300) + 1e-12
    xy = xy[keep]
    if polygon_area(xy) < 0:
        xy = xy[::-1]
    return xy


def rounded_rectangle(a: float, b: float, rc: float, **kw) -> SynthGrain:
    """Rectangle of half sides ``a`` >= ``b`` with corners of radius ``rc`` <= b.

    R = rc / b, S = b / (sqrt((a - rc)^2 + (b - rc)^2) + rc).

    Examples
    --------
    >>> g = rounded_rectangle(2.0, 1.0, 0.3)
    >>> round(g.roundness, 9), round(g.sphericity, 8)   # 0.3, 1/(sqrt(1.7^2+0.7^2)+0.3)
    (0.3, 0.46762238)
    """
    a, b = max(a, b), min(a, b)
    if not 0 <= rc <= b:
        raise ValueError(f"rc must be in [0, b], got {rc}")
    ca, cb = a - rc, b - rc
    if cb <= 0:
        core = np.array([[-ca, 0.0], [ca, 0.0]]) if ca > 0 else np.zeros((1, 2))
    else:
        core = np.array([[-ca, -cb], [ca, -cb], [ca, cb], [-ca, cb]])
    return rounded_polygon(core, rc, kind="rounded_rectangle", params={"a": a, "b": b, "rc": rc},
                           **kw)


def rounded_ngon(n: int, h: float, rc: float, **kw) -> SynthGrain:
    """Regular n-gon of apothem ``h`` with corners of radius ``rc`` <= h.

    R = rc / h, S = h / ((h - rc) / cos(pi / n) + rc).

    Examples
    --------
    >>> g = rounded_ngon(3, 1.0, 0.25)
    >>> round(g.roundness, 9), round(g.sphericity, 9)   # 1 / (0.75 / 0.5 + 0.25)
    (0.25, 0.571428571)
    """
    if n < 3:
        raise ValueError(f"n must be >= 3, got {n}")
    R0 = (h - rc) / math.cos(math.pi / n)
    t = math.pi / 2 + 2 * math.pi * np.arange(n) / n
    core = R0 * np.column_stack([np.cos(t), np.sin(t)])
    return rounded_polygon(core, rc, kind="rounded_ngon", params={"n": n, "h": h, "rc": rc},
                           **kw)


def stadium(a: float, b: float, **kw) -> SynthGrain:
    """Stadium of half length ``a`` and half width ``b``: R = 1, S = b / a.

    Examples
    --------
    >>> g = stadium(2.0, 1.0)
    >>> g.roundness, g.sphericity
    (1.0, 0.5)
    """
    return rounded_polygon(np.array([[-(a - b), 0.0], [a - b, 0.0]]), b, kind="stadium",
                           params={"a": a, "b": b}, **kw)


def disc(r: float, **kw) -> SynthGrain:
    """Disc of radius ``r``: R = S = 1."""
    return rounded_polygon(np.zeros((1, 2)), r, kind="disc", params={"r": r}, **kw)


def irregular_grain(rng: np.random.Generator, roundness: float, elongation: float = 1.4,
                    n_vertices: int | None = None, min_turn_deg: float = 30.0) -> SynthGrain:
    """A random convex grain with rounded corners (all of radius rc), inscribed radius 1.

    Vertices are drawn round an ellipse of axis ratio ``elongation`` with jittered angle and
    radius; vertices whose turning angle is below ``min_turn_deg`` are removed (a nearly
    flat corner is not a corner a reader would see). The core is then scaled so that
    R = rc / r_in equals ``roundness`` exactly.
    """
    if not 0 < roundness < 1:
        raise ValueError(f"roundness must be in (0, 1), got {roundness}")
    n = n_vertices or int(rng.integers(4, 9))
    t = (np.arange(n) + rng.uniform(-0.3, 0.3, n)) * 2 * np.pi / n
    rad = rng.uniform(0.75, 1.15, n)
    core = np.column_stack([elongation * rad * np.cos(t), rad * np.sin(t)])
    core = convex_hull(core)
    while len(core) > 3:
        e_in = core - np.roll(core, 1, axis=0)
        e_out = np.roll(core, -1, axis=0) - core
        turn = np.degrees(np.abs(np.arctan2(
            e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0],
            (e_in * e_out).sum(axis=1))))
        i = int(np.argmin(turn))
        if turn[i] >= min_turn_deg:
            break
        core = np.delete(core, i, axis=0)
    rin_core = chebyshev_inradius(core).r
    # rc / (s * rin_core + rc) = R with r_in = 1 -> rc = R, s = (1 - R) / rin_core
    s = (1 - roundness) / rin_core
    g = rounded_polygon(core * s, roundness, kind="irregular",
                        params={"n_vertices": len(core), "elongation": elongation})
    return g


def grain_outline_for(roundness: float, sphericity: float, inscribed_radius: float = 1.0,
                      step: float | None = None) -> SynthGrain:
    """An analytic grain whose exact roundness and sphericity are the targets.

    With r_in = 1 the corner radius is rc = R and the core polygon must have inradius 1 - R
    and circumradius 1/S - R, a ratio q = (1/S - R)/(1 - R) >= 1:

    * R = 1: a stadium (S = b/a), or a disc when S = 1;
    * q >= sqrt(2): a rounded rectangle, core half sides (1-R) sqrt(q^2 - 1) and 1 - R;
    * 1 < q < sqrt(2): a regular n-gon core (the fewest sides whose 1/cos(pi/n) <= q)
      stretched along x until its ratio is q (bisection).

    The returned grain's ``roundness`` equals the target exactly (up to float rounding);
    ``sphericity`` equals it to within 1e-6, except where q < 1/cos(pi/64) (S within about
    0.1 % of 1 with R < 1), where a rounded 64-gon is returned and its exact S, slightly
    below the target, is reported.

    Parameters
    ----------
    roundness : float
        Target R in [0, 1].
    sphericity : float
        Target S in (0, 1].
    inscribed_radius : float
        Scale of the result (its inscribed radius).

    Examples
    --------
    >>> g = grain_outline_for(0.3, 0.6)
    >>> g.kind, round(g.roundness, 9), round(g.sphericity, 9)
    ('rounded_rectangle', 0.3, 0.6)
    >>> g = grain_outline_for(0.5, 0.85)
    >>> g.kind, round(g.roundness, 9), round(g.sphericity, 6)
    ('rounded_polygon', 0.5, 0.85)
    """
    R, S = float(roundness), float(sphericity)
    if not 0.0 <= R <= 1.0:
        raise ValueError(f"roundness must be in [0, 1], got {roundness}")
    if not 0.0 < S <= 1.0:
        raise ValueError(f"sphericity must be in (0, 1], got {sphericity}")
    if R >= 1.0 - 1e-12:
        g = disc(1.0, step=step) if S >= 1.0 - 1e-12 else stadium(1.0 / S, 1.0, step=step)
        return g.scaled(inscribed_radius)
    q = max((1.0 / S - R) / (1.0 - R), 1.0)
    rin = 1.0 - R
    if q >= math.sqrt(2.0) - 1e-12:
        alpha = rin * math.sqrt(max(q * q - 1.0, 1.0))
        core = np.array([[-alpha, -rin], [alpha, -rin], [alpha, rin], [-alpha, rin]])
        g = rounded_polygon(core, R, step=step, kind="rounded_rectangle",
                            params={"a": alpha + R, "b": 1.0, "rc": R})
        return g.scaled(inscribed_radius)
    n = 5
    while 1.0 / math.cos(math.pi / n) > q and n < 64:
        n += 1
    t = math.pi / 2 + 2 * math.pi * np.arange(n) / n
    base = np.column_stack([np.cos(t), np.sin(t)])

    def ratio(k):
        c = base * [k, 1.0]
        return minimum_enclosing_circle(c).r / chebyshev_inradius(c).r, c

    lo, hi = 1.0, 1.0
    if ratio(1.0)[0] < q:
        hi = 2.0
        while ratio(hi)[0] < q:
            hi *= 2
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if ratio(mid)[0] < q:
                lo = mid
            else:
                hi = mid
    _, core = ratio(hi)
    core = core * (rin / chebyshev_inradius(core).r)
    g = rounded_polygon(core, R, step=step, kind="rounded_polygon",
                        params={"n": n, "stretch": hi})
    return g.scaled(inscribed_radius)


# ----------------------------------------------------------------------------- photos


@dataclass(frozen=True, eq=False)
class Photo:
    """A rendered photo and the truth of each grain in it.

    ``image`` is uint8 or uint16, 2-D (gray) or 3-D (RGB). ``truth`` rows: grain index,
    centroid (x = column, y = row, pixels), R, S, inscribed radius in pixels, kind, and
    whether the grain touches another or the border.
    """

    image: np.ndarray
    truth: list
    params: dict


def render_photo(grains, positions, shape=(1000, 1400), *, angles=None, blur_px=1.2,
                 noise=0.02, light_gradient=0.25, dark_on_light=True, bit_depth=8,
                 color=False, contrast=0.55, shadow=0.0, shadow_offset=(5.0, 7.0),
                 shadow_blur=6.0, texture=0.0, seed=0, supersample=4, rim_roughness=0.0,
                 rim_correlation_px=3.0, highlights=0, background_ramp=0.0,
                 translucent=0.0) -> Photo:
    """Render grains (outlines in pixels, x right y up, about their centroid) into a photo.

    Parameters
    ----------
    grains : list of SynthGrain
        Outlines in pixel units.
    positions : list of (x, y)
        Centroids in image coordinates (x = column, y = row).
    angles : list of float, optional
        Rotation of each grain in radians (counter-clockwise as seen on screen).
    blur_px : float
        Gaussian blur (optics), standard deviation in pixels.
    noise : float
        Gaussian noise, standard deviation as a fraction of full scale.
    light_gradient : float
        Relative change of the illumination across the image (a linear ramp plus a
        vignette).
    dark_on_light : bool
        Dark grains on a light background (True) or light on dark.
    contrast : float
        Grain-to-background difference as a fraction of full scale.
    shadow : float
        Depth of a soft shadow cast beside each grain (offset ``shadow_offset`` px, blurred
        by ``shadow_blur`` px), as a fraction of ``contrast``; it always darkens.
    texture : float
        Mottling inside the grains (a smooth random field of 4 px correlation length), its
        standard deviation as a fraction of ``contrast``.
    rim_roughness : float
        RMS (pixels) of a random displacement of each outline along its normal, smoothed
        along the outline by a Gaussian of ``rim_correlation_px`` (the grain's surface
        roughness). The truth keeps the smooth grain's R (roughness is not roundness) and
        takes S from the roughened outline (``sphericity``; ``sphericity_smooth`` is the
        smooth grain's).
    highlights : int
        Specular highlights per grain: Gaussian spots of 1.5-4 px std. dev., anywhere in
        the grain (some reach the rim), whose peak brightens the grain by 0.5-1.3 times
        the contrast (on a dark grain on a light background: up to and past the
        background's level, so they can bite into the outline).
    background_ramp : float
        The background (only; not the grains) darkens by this fraction of full scale
        across the image along a random direction, so the grain-to-background contrast
        changes across the photo (a backdrop lit from one side).
    translucent : float
        Fraction of the contrast lost in a grain's interior (0: opaque); the contrast stays
        full in a band about 4 px wide inside the rim (light refracted away at the edge),
        as a translucent quartz grain looks when lit from the front.
    """
    import cv2
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    H, W = shape
    f = supersample
    cover = np.zeros((H, W), np.float32)
    truth = []
    spots = []
    for k, (g, (px, py)) in enumerate(zip(grains, positions, strict=True)):
        ang = 0.0 if angles is None else float(angles[k])
        gg = g.rotated(ang)
        s_rough = None
        if rim_roughness > 0:
            gg = _roughen(gg, rim_roughness, rim_correlation_px, rng)
            s_rough = _exact_sphericity(gg.outline)
        for _ in range(int(highlights)):
            # a point inside: a random outline point moved towards the centroid
            q = gg.outline[int(rng.integers(0, len(gg.outline)))] * rng.uniform(0.0, 0.97)
            spots.append((q[0] + px, -q[1] + py, rng.uniform(1.5, 4.0), rng.uniform(0.5, 1.3)))
        # image coordinates: column = x, row = -y
        xy = np.column_stack([gg.outline[:, 0] + px, -gg.outline[:, 1] + py])
        x0, y0 = np.floor(xy.min(axis=0)).astype(int) - 2
        x1, y1 = np.ceil(xy.max(axis=0)).astype(int) + 3
        x0c, y0c, x1c, y1c = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
        if x1c <= x0c or y1c <= y0c:
            continue
        hw, hh = (x1c - x0c) * f, (y1c - y0c) * f
        hi = np.zeros((hh, hw), np.uint8)
        # low-res pixel centre j maps to high-res centres (j - x0c + 0.5) * f - 0.5.
        # cv2.fillPoly also fills the pixels its edges pass through (about half a high-res
        # pixel all round): draw the outline moved inwards by that half pixel.
        inner = _offset_inwards(gg.outline, 0.5 / f)
        xs = np.column_stack([inner[:, 0] + px, -inner[:, 1] + py])
        pts = ((xs - [x0c, y0c] + 0.5) * f - 0.5) * 16
        cv2.fillPoly(hi, [np.round(pts).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
        lo = hi.reshape(y1c - y0c, f, x1c - x0c, f).mean(axis=(1, 3))
        sub = cover[y0c:y1c, x0c:x1c]
        np.maximum(sub, lo.astype(np.float32), out=sub)
        border = x0 < 0 or y0 < 0 or x1 > W or y1 > H
        truth.append({"grain": k + 1, "x_px": float(px), "y_px": float(py),
                      "roundness": g.roundness,
                      "sphericity": g.sphericity if s_rough is None else s_rough,
                      "sphericity_smooth": g.sphericity,
                      "inscribed_radius_px": g.inscribed_radius, "kind": g.kind,
                      "angle_deg": math.degrees(ang), "cut_by_border": bool(border)})
    if blur_px > 0:
        cover = ndimage.gaussian_filter(cover, blur_px, mode="nearest")
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    u, v = xx / W - 0.5, yy / H - 0.5
    theta = rng.uniform(0, 2 * np.pi)
    light = 1.0 + light_gradient * (np.cos(theta) * u + np.sin(theta) * v) \
        - 0.5 * light_gradient * (u * u + v * v)
    bg, fg = (0.8, 0.8 - contrast) if dark_on_light else (0.15, 0.15 + contrast)
    depth = cover
    if translucent > 0:
        # full contrast in a rim band, less inside (distance from the 0.5 coverage line)
        d_in = ndimage.distance_transform_edt(cover > 0.5)
        depth = cover * (1.0 - translucent * (1.0 - np.exp(-d_in / 4.0))).astype(np.float32)
    img = bg + (fg - bg) * depth
    if background_ramp > 0:
        phi = rng.uniform(0, 2 * np.pi)
        ramp = (np.cos(phi) * u + np.sin(phi) * v) / (abs(np.cos(phi)) + abs(np.sin(phi)))
        sign = -1.0 if dark_on_light else 1.0
        img = img + sign * background_ramp * (ramp + 0.5) * (1.0 - cover)
    if spots:
        hl = np.zeros_like(cover)
        for x, y, sd, amp in spots:
            r = int(3 * sd) + 1
            xi, yi = int(round(x)), int(round(y))
            sl = (slice(max(yi - r, 0), min(yi + r + 1, H)),
                  slice(max(xi - r, 0), min(xi + r + 1, W)))
            ys, xs = np.mgrid[sl]
            blob = amp * np.exp(-((xs - x) ** 2 + (ys - y) ** 2) / (2 * sd * sd))
            np.maximum(hl[sl], blob.astype(np.float32), out=hl[sl])
        # a highlight brightens: on a dark grain, towards (and past) the background
        img = img + abs(bg - fg) * hl * cover
    if texture > 0:
        tex = ndimage.gaussian_filter(rng.normal(0.0, 1.0, cover.shape).astype(np.float32), 4.0)
        tex *= texture * contrast / max(float(tex.std()), 1e-12)
        img = img + tex * cover
    if shadow > 0:
        sh = ndimage.shift(cover, (shadow_offset[1], shadow_offset[0]), order=1)
        sh = ndimage.gaussian_filter(sh, shadow_blur)
        img = img - shadow * contrast * sh * (1.0 - cover) * (bg / 0.8)
    img = img * light
    img = img + rng.normal(0.0, noise, img.shape).astype(np.float32)
    full = 255 if bit_depth == 8 else 65535
    img = np.clip(img, 0, 1) * full
    img = np.round(img).astype(np.uint8 if bit_depth == 8 else np.uint16)
    if color:
        tint = np.array([1.0, 0.93, 0.85])
        img = np.clip(img[..., None] * tint, 0, full).astype(img.dtype)
    params = {"shape": list(shape), "blur_px": blur_px, "noise": noise,
              "light_gradient": light_gradient, "dark_on_light": dark_on_light,
              "shadow": shadow, "texture": texture, "rim_roughness": rim_roughness,
              "rim_correlation_px": rim_correlation_px, "highlights": highlights,
              "background_ramp": background_ramp, "translucent": translucent,
              "bit_depth": bit_depth, "color": color, "contrast": contrast, "seed": seed}
    return Photo(img, truth, params)


def _roughen(g: SynthGrain, rms: float, corr: float, rng) -> SynthGrain:
    """The grain with its outline resampled every 0.25 px and moved along its normal by a
    smooth random signal of RMS ``rms`` and correlation length ``corr`` (pixels)."""
    from labkit.shape.contour import resample_closed, smooth_closed

    xy = resample_closed(g.outline, 0.25)
    n = len(xy)
    e = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
    nrm = np.column_stack([e[:, 1], -e[:, 0]])
    nrm /= np.maximum(np.hypot(nrm[:, 0], nrm[:, 1]), 1e-300)[:, None]
    w = smooth_closed(np.column_stack([rng.normal(0, 1, n), np.zeros(n)]), corr / 0.25)[:, 0]
    w *= rms / max(float(np.sqrt(np.mean(w * w))), 1e-300)
    return SynthGrain(xy + w[:, None] * nrm, g.roundness, g.sphericity, g.inscribed_radius,
                      g.circumscribed_radius, g.corner_radius, g.kind,
                      dict(g.params, rim_roughness=rms))


def _exact_sphericity(xy: np.ndarray) -> float:
    """S = r_inscribed / r_circumscribed of a polygon, exactly (to the inscribed circle's
    sub-pixel search tolerance)."""
    from labkit.shape.geometry import largest_inscribed_circle

    return float(largest_inscribed_circle(xy).r / minimum_enclosing_circle(xy).r)


def _offset_inwards(xy: np.ndarray, d: float) -> np.ndarray:
    """Move each vertex of a counter-clockwise outline inwards by ``d`` along its normal."""
    e = np.roll(xy, -1, axis=0) - xy
    nrm = np.column_stack([e[:, 1], -e[:, 0]])
    nrm /= np.maximum(np.hypot(nrm[:, 0], nrm[:, 1]), 1e-300)[:, None]
    v = nrm + np.roll(nrm, 1, axis=0)
    v /= np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-300)[:, None]
    # at a corner between edges with normals n1, n2 the offset is d / cos(half the turn)
    c = np.clip((v * nrm).sum(axis=1), 0.2, 1.0)
    return xy - (d / c)[:, None] * v


def random_photo(seed: int, n_grains: int = 6, inscribed_px: float = 70.0,
                 shape=(1000, 1400), kinds=("rectangle", "triangle", "hexagon", "stadium",
                                            "disc", "irregular"),
                 r_range=(0.15, 0.9), touching: bool = False, **render) -> Photo:
    """A photo of ``n_grains`` random analytic grains of inscribed radius ``inscribed_px``,
    placed without overlap (unless ``touching``: then grains 1 and 2 touch), each turned
    by a random angle.
    """
    rng = np.random.default_rng(seed)
    grains = []
    for i in range(n_grains):
        kind = kinds[(i + int(rng.integers(0, len(kinds)))) % len(kinds)]
        R = float(rng.uniform(*r_range))
        if kind == "rectangle":
            g = rounded_rectangle(float(rng.uniform(1.0, 2.2)), 1.0, R)
        elif kind == "triangle":
            g = rounded_ngon(3, 1.0, R)
        elif kind == "hexagon":
            g = rounded_ngon(6, 1.0, R)
        elif kind == "square":
            g = rounded_ngon(4, 1.0, R)
        elif kind == "stadium":
            g = stadium(float(rng.uniform(1.1, 2.2)), 1.0)
        elif kind == "disc":
            g = disc(1.0)
        else:
            g = irregular_grain(rng, min(max(R, 0.1), 0.9), float(rng.uniform(1.0, 1.6)))
        grains.append(g.scaled(inscribed_px * float(rng.uniform(0.95, 1.1))))
    H, W = shape
    positions = []
    radii = [g.circumscribed_radius for g in grains]
    for r in radii:
        for _ in range(2000):
            p = (float(rng.uniform(r + 8, W - r - 8)), float(rng.uniform(r + 8, H - r - 8)))
            if all(math.hypot(p[0] - q[0], p[1] - q[1]) > r + radii[j] + 6
                   for j, q in enumerate(positions)):
                positions.append(p)
                break
        else:
            raise ValueError(f"could not place {n_grains} grains of {inscribed_px} px in "
                             f"{shape}")
    angles = rng.uniform(0, 2 * np.pi, n_grains)
    if touching and n_grains >= 2:
        # put grain 2 against grain 1 along x, both discs for a well-defined contact
        grains[0] = disc(inscribed_px)
        grains[1] = disc(inscribed_px * 0.9)
        x, y = positions[0]
        positions[1] = (x + grains[0].inscribed_radius + grains[1].inscribed_radius - 1.0, y)
    return render_photo(grains, positions, shape, angles=angles,
                        seed=int(rng.integers(0, 2**31)), **render)


def write_photo_folder(folder, n_photos: int = 4, seed: int = 0, n_grains: int = 6,
                       inscribed_px: float = 70.0, shape=(1000, 1400), px_per_mm: float = 100.0,
                       **kw):
    """Write ``n_photos`` random photos (PNG; odd ones light on dark) and ``truth.csv``
    (image, grain, x_px, y_px, roundness, sphericity, ...) into ``folder``; returns the truth
    as a DataFrame. Used by the tests, the benchmark and ``samples/grains``."""
    from pathlib import Path

    import cv2
    import pandas as pd

    from labkit.fileio import atomic_path, write_csv

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for i in range(n_photos):
        opts = dict(kw)
        opts.setdefault("dark_on_light", i % 2 == 0)
        p = random_photo(seed * 1000 + i, n_grains=n_grains, inscribed_px=inscribed_px,
                         shape=shape, **opts)
        name = f"photo_{i + 1:03d}.png"
        with atomic_path(folder / name) as tmp:
            img = p.image if p.image.ndim == 2 else cv2.cvtColor(p.image, cv2.COLOR_RGB2BGR)
            cv2.imwrite(str(tmp), img)
        for t in p.truth:
            rows.append({"image": name, **t, "px_per_mm": px_per_mm})
    truth = pd.DataFrame(rows)
    write_csv(folder / "truth.csv", truth, float_format="%.6g")
    return truth
