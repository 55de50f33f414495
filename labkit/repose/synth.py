"""Synthetic piles with known flank angles: model piles made of disks
(:func:`model_pile_along_flanks`) and side-view pile photos (:func:`pile_photo`)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["model_pile_along_flanks", "pile_photo", "write_photo_set", "SAND_RGB",
           "PHOTO_KINDS"]


def model_pile_along_flanks(left_deg: float, right_deg: float, *, height: float = 0.05,
                            radius: float = 1e-3, spread: float = 0.3, n_strays: int = 0,
                            seed: int = 0):
    """Disks filling a triangular pile whose two flanks rise at known angles.

    The core is a hexagonal lattice of disks of radius ``radius`` inside the triangle; the
    surface is a chain of disks with radii uniform in ``radius * (1 +- spread)``, each
    tangent to the flank line from below and overlapping its neighbours, so the upper
    envelope follows the flank line with grain-scale scallops.

    Parameters
    ----------
    left_deg, right_deg : float
        Flank angles to the horizontal, degrees (the truth to measure).
    height : float
        Apex height above the base ``y = 0``, metres.
    radius : float
        Median particle radius, metres.
    spread : float
        Relative half-width of the surface radii distribution.
    n_strays : int
        Lone grains placed on the base well outside the toes (half left, half right),
        plus one in the air above the pile when ``n_strays >= 3``.
    seed : int
        Random seed.

    Returns
    -------
    x, y, r : ndarray
        Centres and radii, metres; the apex is at ``x = 0``.
    """
    rng = np.random.default_rng(seed)
    tl, tr = math.tan(math.radians(left_deg)), math.tan(math.radians(right_deg))
    xl, xr = -height / tl, height / tr  # toes on the base

    def inside(px, py, inset):
        # distance below each flank line, measured normal to it
        dl = (height + tl * px - py) / math.hypot(1.0, tl)
        dr = (height - tr * px - py) / math.hypot(1.0, tr)
        return (dl >= inset) & (dr >= inset) & (py >= inset)

    # hexagonal core, touching neighbours (spacing 2 r)
    dy = math.sqrt(3.0) * radius
    rows = np.arange(radius, height, dy)
    cols = np.arange(xl, xr + 2 * radius, 2 * radius)
    gx, gy = np.meshgrid(cols, rows)
    gx = gx + (np.arange(rows.size)[:, None] % 2) * radius
    gx, gy = gx.ravel(), gy.ravel()
    core = inside(gx, gy, radius)
    xs, ys, rs = [gx[core]], [gy[core]], [np.full(int(core.sum()), radius)]

    for sign, t in ((-1.0, tl), (1.0, tr)):
        length = math.hypot(height, height / t)
        ux, uy = sign / math.hypot(1.0, t), -t / math.hypot(1.0, t)  # down the flank
        nx, ny = -uy * sign, ux * sign  # inward normal (down into the pile)
        if ny > 0:
            nx, ny = -nx, -ny
        s, chain = 0.0, []
        rad = radius * (1.0 + spread * rng.uniform(-1.0, 1.0))
        while s < length:
            chain.append((s, rad))
            nxt = radius * (1.0 + spread * rng.uniform(-1.0, 1.0))
            s += 0.9 * (rad + nxt)
            rad = nxt
        for s, rad in chain:
            px, py = ux * s + nx * rad, height + uy * s + ny * rad
            if py - rad < 0.0:
                continue
            xs.append(np.array([px]))
            ys.append(np.array([py]))
            rs.append(np.array([rad]))
    if n_strays:
        n_left = n_strays // 2 + n_strays % 2
        n_right = n_strays // 2
        w = xr - xl
        sx = np.r_[xl - rng.uniform(0.1, 0.5, n_left) * w, xr + rng.uniform(0.1, 0.5, n_right) * w]
        xs.append(sx)
        ys.append(np.full(sx.size, radius))
        rs.append(np.full(sx.size, radius))
        if n_strays >= 3:
            xs.append(np.array([0.0]))
            ys.append(np.array([1.5 * height]))
            rs.append(np.array([radius]))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(rs)


# --- side-view photos -------------------------------------------------------------------

#: Sand colours (RGB, 0-255, under white light) used for the synthetic photos; chosen to
#: look like the thesis's five sands in its Figure 5.10, not measured.
SAND_RGB = {
    "Sile": (206, 178, 126),
    "Silivri": (198, 158, 102),
    "Crushed": (176, 150, 112),
    "Meric": (166, 124, 80),
    "Sakarya": (150, 118, 82),
}

#: The kinds of photo :func:`pile_photo` draws: a good photo and the four bad inputs.
PHOTO_KINDS = ("ok", "no_pile", "cut", "two_piles", "dark")


def _smooth_noise(rng, shape, sigma):
    import cv2

    n = rng.standard_normal(shape).astype(np.float32)
    if sigma > 0:
        n = cv2.GaussianBlur(n, (0, 0), sigma)
    s = n.std()
    return n / s if s > 0 else n


def _profile(u, apex_u, height, tl, tr, crest, toe):
    """Pile surface height over the plate: straight flanks, soft-min crest, softplus toe."""
    fl = height + (u - apex_u) * tl
    fr = height - (u - apex_u) * tr
    m = np.minimum(fl, fr)
    # soft-min: rounds the crest over a few ``crest`` around the apex, exact elsewhere
    v = m - crest * np.log1p(np.exp(-np.abs(fl - fr) / crest))
    # softplus: a concave toe that runs out onto the plate
    return toe * np.logaddexp(0.0, v / toe)


def pile_photo(left_deg: float, right_deg: float | None = None, *, sand: str = "Silivri",
               kind: str = "ok", size=(1200, 800), tilt_deg: float | None = None,
               px_per_mm: float | None = None, seed: int = 0):
    """Draw a side-view photo of a sand pile on a plate with known flank angles.

    The pile's flanks are straight between about 15 % and 85 % of its height, with a
    rounded crest (soft minimum of the two flank lines) and a concave toe (softplus onto the
    plate); the surface carries grain-scale roughness (correlated over one grain, standard
    deviation 0.3 grain diameters) and a sand texture (grain-sized brightness speckle, dark
    and light grains, flank shading). Behind it: a wall under uneven light with clutter
    (boxes, discs, cables in non-sand colours); below: a white plate with a mm scale on its
    front face and a table. The whole scene is rotated by a slight camera tilt, blurred,
    noised and quantised to 8 bits.

    Parameters
    ----------
    left_deg, right_deg : float
        Flank angles to the plate, degrees (``right_deg`` defaults to ``left_deg``).
    sand : str
        Key of :data:`SAND_RGB`.
    kind : str
        One of :data:`PHOTO_KINDS`: "ok", or a bad input ("no_pile", "cut" - the pile runs
        off the right edge, "two_piles", "dark" - under-exposed to 4 %).
    size : (int, int)
        Width, height in pixels.
    tilt_deg : float, optional
        Camera roll (default: uniform in +-2 deg); positive turns the plate anticlockwise
        in the image.
    px_per_mm : float, optional
        Scale (default: the plate's 360 mm span fills the width).
    seed : int
        Random seed; the same arguments and seed give the same image.

    Returns
    -------
    image : ndarray, uint8, (H, W, 3)
        RGB image.
    truth : dict
        ``left_deg, right_deg, mean_deg, tilt_deg, px_per_mm, height_px, height_mm,
        base_row`` (plate edge row at the centre column), ``apex_col``, ``sand``, ``kind``,
        ``seed``.
    """
    import cv2

    if kind not in PHOTO_KINDS:
        raise ValueError(f"kind must be one of {PHOTO_KINDS}, got {kind!r}")
    if sand not in SAND_RGB:
        raise ValueError(f"sand must be one of {sorted(SAND_RGB)}, got {sand!r}")
    right_deg = left_deg if right_deg is None else right_deg
    rng = np.random.default_rng(seed)
    W, H = int(size[0]), int(size[1])
    tilt = float(rng.uniform(-2.0, 2.0)) if tilt_deg is None else float(tilt_deg)
    scale = W / 360.0 if px_per_mm is None else float(px_per_mm)
    tl, tr = math.tan(math.radians(left_deg)), math.tan(math.radians(right_deg))

    # world frame: u right, v up from the plate's top edge, origin below the image centre
    plate_row = H * rng.uniform(0.70, 0.78)
    cx, cy = W / 2.0, H / 2.0
    # float32 grids: 1e-4 px resolution at 2000 px, half the memory traffic of float64
    cols, rows = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    th = math.radians(tilt)
    xw, yw = cols - np.float32(cx), np.float32(cy) - rows
    u = np.float32(math.cos(th)) * xw + np.float32(math.sin(th)) * yw
    v = (np.float32(-math.sin(th)) * xw + np.float32(math.cos(th)) * yw
         - np.float32(cy - plate_row))

    # --- background wall, clutter -----------------------------------------------------
    wall_h = rng.uniform(0, 180)
    wall_hsv = np.uint8([[[wall_h / 2, rng.uniform(0, 25), rng.uniform(140, 200)]]])
    wall = cv2.cvtColor(wall_hsv, cv2.COLOR_HSV2RGB)[0, 0].astype(np.float32)
    img = np.empty((H, W, 3), np.float32)
    img[:] = wall
    img *= (1.0 + 0.04 * _smooth_noise(rng, (H, W), 25.0))[..., None]

    def clutter_colour():
        while True:
            hue = rng.uniform(0, 180)
            if not (3 <= hue <= 38):  # keep away from sand hues (OpenCV hue 0-180)
                break
        sat = rng.choice([rng.uniform(0, 30), rng.uniform(90, 255)])
        val = rng.uniform(30, 240)
        c = cv2.cvtColor(np.uint8([[[hue, sat, val]]]), cv2.COLOR_HSV2RGB)[0, 0]
        return tuple(int(t) for t in c)

    canvas = img.copy()
    for _ in range(int(rng.integers(8, 16))):
        shape = rng.choice(["rect", "disc", "cable", "poly"])
        col = clutter_colour()
        x0, y0 = int(rng.uniform(0, W)), int(rng.uniform(0, plate_row))
        if shape == "rect":
            w_, h_ = int(rng.uniform(30, 250)), int(rng.uniform(30, 250))
            cv2.rectangle(canvas, (x0, y0), (x0 + w_, y0 + h_), col, -1)
        elif shape == "disc":
            cv2.circle(canvas, (x0, y0), int(rng.uniform(10, 70)), col, -1)
        elif shape == "cable":
            pts = np.column_stack([np.linspace(x0, x0 + rng.uniform(-400, 400), 8),
                                   y0 + np.cumsum(rng.normal(0, 25, 8))]).astype(np.int32)
            cv2.polylines(canvas, [pts], False, col, int(rng.integers(3, 9)))
        else:
            pts = (np.array([x0, y0]) + rng.normal(0, 60, (5, 2))).astype(np.int32)
            cv2.fillPoly(canvas, [pts], col)
    img = cv2.GaussianBlur(canvas, (0, 0), 0.8)

    # --- pile ---------------------------------------------------------------------------
    def add_pile(apex_u, height_px, grain_px):
        crest = 0.06 * height_px
        toe = 0.05 * height_px
        uu = np.arange(math.floor(u.min()) - 2, math.ceil(u.max()) + 3, 0.5)
        rough = 0.3 * grain_px * _smooth_noise(rng, (1, uu.size), grain_px / 3.0 / 0.5)[0]
        smooth_prof = _profile(uu, apex_u, height_px, tl, tr, crest, toe)
        peak.append(float(smooth_prof.max()))
        prof = smooth_prof + rough
        # fade the roughness out where the toe meets the plate
        prof = np.where(prof > 0, prof, 0.0)
        p = np.interp(u, uu, prof)
        slope = np.interp(u, uu, np.gradient(prof, uu))
        d = (p - v) / np.sqrt(1.0 + slope ** 2)  # signed distance to the surface, px
        cover = np.clip(d + 0.5, 0.0, 1.0) * (v > -0.5)
        base = np.array(SAND_RGB[sand], np.float32) * rng.uniform(0.95, 1.05, 3).astype(
            np.float32)
        tex = 1.0 + 0.10 * _smooth_noise(rng, (H, W), max(grain_px / 2.5, 0.6))
        speck = rng.random((H, W))
        tex = np.where(speck < 0.04, 0.45, np.where(speck > 0.97, 1.25, tex))
        shade = 1.0 + 0.08 * np.tanh((apex_u - u) / (0.3 * height_px))  # light from left
        sandimg = base[None, None, :] * (tex * shade)[..., None].astype(np.float32)
        a = cover.astype(np.float32)[..., None]
        return img * (1 - a) + sandimg * a

    peak = []  # crest height of the smooth surface (below the flank lines' apex)
    grain_px = float(rng.uniform(0.6, 1.6)) * scale  # 0.6-1.6 mm grains
    mean_t = 0.5 * (tl + tr)
    if kind in ("ok", "cut", "dark"):
        base_w = rng.uniform(0.55, 0.72) * W
        height_px = min(0.5 * base_w * mean_t, 0.78 * plate_row)
        apex_u = rng.uniform(-0.06, 0.06) * W
        if kind == "cut":
            apex_u = 0.5 * W - 0.3 * height_px / tr
        img = add_pile(apex_u, height_px, grain_px)
    elif kind == "two_piles":
        height_px = min(0.12 * W * mean_t, 0.6 * plate_row)
        for apex_u in (-0.24 * W, 0.24 * W):
            img = add_pile(apex_u, height_px, grain_px)
        apex_u = float("nan")
    else:
        height_px, apex_u = 0.0, float("nan")

    # --- plate and table ---------------------------------------------------------------
    thick = rng.uniform(0.06, 0.09) * H
    plate_rgb = np.array([228, 228, 222], np.float32) * rng.uniform(0.96, 1.02)
    plate = np.clip(0.5 - v, 0.0, 1.0) * np.clip(v + thick + 0.5, 0.0, 1.0)
    a = plate.astype(np.float32)[..., None]
    img = img * (1 - a) + plate_rgb * a
    # mm scale on the front face: a tick every 10 mm, longer every 50 mm
    near = np.abs(((u + 180 * scale) % (10 * scale)) - 0.0)
    near = np.minimum(near, 10 * scale - near)
    k = np.round(u / (10 * scale)).astype(int)
    long_tick = (k % 5) == 0
    depth = np.where(long_tick, 0.55, 0.35) * thick
    tick = (near < 0.6) & (v < -0.25 * thick) & (v > -0.25 * thick - depth)
    img[tick] = img[tick] * 0.35
    table = np.clip(-(v + thick) + 0.5, 0.0, 1.0).astype(np.float32)[..., None]
    img = img * (1 - table) + np.array([70, 72, 78], np.float32) * table

    # --- light, optics, sensor ---------------------------------------------------------
    gx, gy = rng.uniform(-0.35, 0.35, 2)
    r2 = ((cols - cx) / W) ** 2 + ((rows - cy) / H) ** 2
    light = (1.0 + gx * (cols - cx) / W + gy * (rows - cy) / H) * (1.0 - 0.35 * r2)
    img = img * light.astype(np.float32)[..., None]
    if kind == "dark":
        img = img * 0.04
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    img = img + rng.normal(0.0, 2.5, img.shape).astype(np.float32)
    image = np.clip(np.round(img), 0, 255).astype(np.uint8)

    base_row = plate_row  # at the centre column (u = 0 -> col cx)
    truth = {
        "left_deg": float(left_deg), "right_deg": float(right_deg),
        "mean_deg": 0.5 * (left_deg + right_deg), "tilt_deg": tilt, "px_per_mm": scale,
        "height_px": max(peak, default=0.0), "height_mm": max(peak, default=0.0) / scale,
        "base_row": float(base_row), "apex_col": float(cx + apex_u * math.cos(th)),
        "sand": sand, "kind": kind, "seed": int(seed),
    }
    return image, truth


def write_photo_set(folder, specs, *, jpeg_quality: int = 90):
    """Write synthetic pile photos with a manifest and a separate truth table.

    Parameters
    ----------
    folder : str or Path
        Output folder; gets the photos, ``manifest.csv`` (image, sand, grading, scale) and
        ``truth.csv`` (the known angles, tilt, height and seed of each photo).
    specs : iterable of dict
        Keyword arguments of :func:`pile_photo` plus ``image`` (file name; ``.jpg`` is
        written as JPEG at ``jpeg_quality``, anything else by extension), ``grading`` and
        optionally ``scale_as`` ("px_per_mm" or "ref": a 100 mm reference length).

    Returns
    -------
    list of dict
        The truth rows.
    """
    from pathlib import Path

    import cv2
    import pandas as pd

    from labkit.fileio import atomic_path, write_csv

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    manifest, truth = [], []
    for spec in specs:
        spec = dict(spec)
        name = spec.pop("image")
        grading = spec.pop("grading", "")
        scale_as = spec.pop("scale_as", "px_per_mm")
        img, t = pile_photo(**spec)
        params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if name.lower().endswith(
            (".jpg", ".jpeg")) else []
        with atomic_path(folder / name) as tmp:
            if not cv2.imwrite(str(tmp), img[..., ::-1], params):
                raise OSError(f"could not write {folder / name}")
        row = {"image": name, "sand": t["sand"], "grading": grading}
        if scale_as == "ref":
            row.update(px_per_mm="", ref_length_px=round(100.0 * t["px_per_mm"], 3),
                       ref_length_mm=100.0)
        else:
            row.update(px_per_mm=round(t["px_per_mm"], 6), ref_length_px="",
                       ref_length_mm="")
        manifest.append(row)
        truth.append({"image": name, **{k: t[k] for k in (
            "left_deg", "right_deg", "mean_deg", "tilt_deg", "height_mm", "px_per_mm",
            "base_row", "kind", "seed")}})
    write_csv(folder / "manifest.csv", pd.DataFrame(manifest))
    write_csv(folder / "truth.csv", pd.DataFrame(truth), float_format="%.6g")
    return truth
