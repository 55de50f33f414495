"""Synthetic piles with known flank angles: model piles made of disks
(:func:`model_pile_along_flanks`) and side-view pile photos (:func:`pile_photo`)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["model_pile_along_flanks"]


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
