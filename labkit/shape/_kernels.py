"""Numba kernels of the shape package: circle fit with its residual, and the smallest
enclosing circle. Small, typed, no Python objects; the public wrappers validate."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["fit_circle_kernel", "fit_circle_rms_kernel", "mec_kernel", "window_fit_kernel"]


@njit(cache=True)
def _solve3(a, b):
    # Cramer's rule for a 3 x 3 system (well conditioned here: centred coordinates)
    det = (a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
           - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
           + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]))
    out = np.zeros(3)
    if det == 0.0:
        return out, False
    for k in range(3):
        m = a.copy()
        for i in range(3):
            m[i, k] = b[i]
        out[k] = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
                  - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                  + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])) / det
    return out, True


@njit(cache=True)
def fit_circle_kernel(x, y, iterations, window):
    """Kasa fit refined by Gauss-Newton; returns (cx, cy, r, max |running-mean residual|)."""
    cx, cy, r, worst, _ = fit_circle_rms_kernel(x, y, iterations, window)
    return cx, cy, r, worst


@njit(cache=True)
def fit_circle_rms_kernel(x, y, iterations, window):
    """:func:`fit_circle_kernel` and the RMS of the residuals: (cx, cy, r, max |running-mean
    residual|, RMS residual)."""
    n = x.shape[0]
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += x[i]
        my += y[i]
    mx /= n
    my /= n
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for i in range(n):
        u = x[i] - mx
        v = y[i] - my
        row = (u, v, 1.0)
        rhs = u * u + v * v
        for p in range(3):
            b[p] += row[p] * rhs
            for q in range(3):
                A[p, q] += row[p] * row[q]
    sol, ok = _solve3(A, b)
    a0 = sol[0] / 2
    b0 = sol[1] / 2
    r = np.sqrt(max(sol[2] + a0 * a0 + b0 * b0, 1e-300))
    for _ in range(iterations):
        JtJ = np.zeros((3, 3))
        Jtr = np.zeros(3)
        for i in range(n):
            dx = x[i] - mx - a0
            dy = y[i] - my - b0
            d = max(np.sqrt(dx * dx + dy * dy), 1e-300)
            res = d - r
            j = (-dx / d, -dy / d, -1.0)
            for p in range(3):
                Jtr[p] -= j[p] * res
                for q in range(3):
                    JtJ[p, q] += j[p] * j[q]
        step, ok = _solve3(JtJ, Jtr)
        if not ok:
            break
        a0 += step[0]
        b0 += step[1]
        r += step[2]
        if abs(step[0]) + abs(step[1]) + abs(step[2]) < 1e-12 * max(abs(r), 1.0):
            break
    r = abs(r)
    worst = 0.0
    acc = 0.0
    w = max(window, 1)
    res = np.empty(n)
    ss = 0.0
    for i in range(n):
        dx = x[i] - mx - a0
        dy = y[i] - my - b0
        res[i] = np.sqrt(dx * dx + dy * dy) - r
        ss += res[i] * res[i]
    if n <= w:
        w = 1
    for i in range(n):
        acc += res[i]
        if i >= w:
            acc -= res[i - w]
        if i >= w - 1:
            m = abs(acc / w)
            if m > worst:
                worst = m
    return a0 + mx, b0 + my, r, worst, np.sqrt(ss / n)


@njit(cache=True)
def window_fit_kernel(x, y, half, stride):
    """Largest and RMS distance from its fitted circle of each window of ``2 half + 1``
    consecutive points of a closed curve, windows centred every ``stride`` points: an
    array (windows, 2)."""
    n = x.shape[0]
    m = 2 * half + 1
    tx = np.empty(m)
    ty = np.empty(m)
    out = np.empty(((n + stride - 1) // stride, 2))
    k = 0
    for c in range(0, n, stride):
        for j in range(m):
            q = (c - half + j) % n
            tx[j] = x[q]
            ty[j] = y[q]
        fit = fit_circle_rms_kernel(tx, ty, 3, 1)
        out[k, 0] = fit[3]
        out[k, 1] = fit[4]
        k += 1
    return out


@njit(cache=True)
def _c2(ax, ay, bx, by):
    cx = 0.5 * (ax + bx)
    cy = 0.5 * (ay + by)
    return cx, cy, np.sqrt((ax - cx) ** 2 + (ay - cy) ** 2)


@njit(cache=True)
def _c3(ax, ay, bx, by, cx, cy):
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if d == 0.0:
        x1, y1, r1 = _c2(ax, ay, bx, by)
        x2, y2, r2 = _c2(ax, ay, cx, cy)
        x3, y3, r3 = _c2(bx, by, cx, cy)
        if r1 >= r2 and r1 >= r3:
            return x1, y1, r1
        if r2 >= r3:
            return x2, y2, r2
        return x3, y3, r3
    a2 = ax * ax + ay * ay
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    return ux, uy, np.sqrt((ax - ux) ** 2 + (ay - uy) ** 2)


@njit(cache=True)
def mec_kernel(x, y):
    """Welzl's smallest enclosing circle, iterative form, points in the given order
    (shuffle them first for expected linear time). Returns (cx, cy, r)."""
    n = x.shape[0]
    cx, cy, r = _c2(x[0], y[0], x[1], y[1])
    eps = 1e-12
    for i in range(2, n):
        if np.sqrt((x[i] - cx) ** 2 + (y[i] - cy) ** 2) <= r * (1 + eps) + eps:
            continue
        cx, cy, r = x[i], y[i], 0.0
        for j in range(i):
            if np.sqrt((x[j] - cx) ** 2 + (y[j] - cy) ** 2) <= r * (1 + eps) + eps:
                continue
            cx, cy, r = _c2(x[i], y[i], x[j], y[j])
            for k in range(j):
                if np.sqrt((x[k] - cx) ** 2 + (y[k] - cy) ** 2) > r * (1 + eps) + eps:
                    cx, cy, r = _c3(x[i], y[i], x[j], y[j], x[k], y[k])
    return cx, cy, r


@njit(cache=True)
def _signed_dist_to_polygon(px, py, ax, ay, bx, by):
    """Distance from (px, py) to the closed polygon's edges, negative outside it (even-odd
    rule, a ray towards +x), in one pass over the edges."""
    best = 1e300
    inside = False
    for k in range(ax.shape[0]):
        ex = bx[k] - ax[k]
        ey = by[k] - ay[k]
        L2 = ex * ex + ey * ey
        t = 0.0
        if L2 > 0:
            t = ((px - ax[k]) * ex + (py - ay[k]) * ey) / L2
            if t < 0.0:
                t = 0.0
            elif t > 1.0:
                t = 1.0
        dx = px - ax[k] - t * ex
        dy = py - ay[k] - t * ey
        d = dx * dx + dy * dy
        if d < best:
            best = d
        if (ay[k] > py) != (by[k] > py):
            if px < ax[k] + (py - ay[k]) * ex / ey:
                inside = not inside
    return np.sqrt(best) if inside else -np.sqrt(best)


@njit(cache=True)
def inscribed_kernel(x, y, sx, sy, step, tol):
    """Pattern search for the point inside the closed polygon (x, y) farthest from its edges,
    starting at (sx, sy): 8 neighbours at distance h, h halves when none improves. Returns
    (cx, cy, d).

    The search climbs the signed distance (negative outside), so it cannot leave the
    polygon, and a start outside it climbs in first: on the unsigned distance a start
    outside (a segmentation seed off a small outline) walked away for ever."""
    n = x.shape[0]
    ax = x
    ay = y
    bx = np.empty(n)
    by = np.empty(n)
    for i in range(n):
        bx[i] = x[(i + 1) % n]
        by[i] = y[(i + 1) % n]
    px = sx
    py = sy
    best = _signed_dist_to_polygon(px, py, ax, ay, bx, by)
    h = step
    while h > tol:
        moved = False
        bi = 0.0
        bj = 0.0
        for i in (-1.0, 0.0, 1.0):
            for j in (-1.0, 0.0, 1.0):
                if i == 0.0 and j == 0.0:
                    continue
                d = _signed_dist_to_polygon(px + h * i, py + h * j, ax, ay, bx, by)
                if d > best + 1e-15:
                    best = d
                    bi = i
                    bj = j
                    moved = True
        if moved:
            px += h * bi
            py += h * bj
        else:
            h *= 0.5
    return px, py, best
