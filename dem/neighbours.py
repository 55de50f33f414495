"""Verlet neighbour lists built with a cell list (O(N)), with contact history carried over.

A ball pair (i < j, half list) is listed when the gap between the disks is below ``skin``; a
ball-wall pair when the ball's distance to the segment is below ``r + skin``. The step kernel
rebuilds the lists only when a ball has moved more than ``skin / 2`` (or a ball plus a wall more
than ``skin``) since the last build, so between builds no contact can be missed.
Both lists are sorted by key (``i * n + j`` and ``i * nw + w``) so history is merged in O(n).
"""

import numpy as np
from numba import njit


@njit(cache=True)
def build_pairs(x, y, r, clump, skin, old_i, old_j, old_h):
    """Ball-ball Verlet list with history merged from the previous list.

    Returns ``(pi, pj, ph)``: int64 arrays of the pairs and their (npairs, nh) history.
    """
    n = x.shape[0]
    nh = old_h.shape[1]
    if n < 2:
        return np.empty(0, np.int64), np.empty(0, np.int64), np.zeros((0, nh))
    xmin = x.min()
    ymin = y.min()
    xmax = x.max()
    ymax = y.max()
    rmax = r.max()
    cs = 2.0 * rmax + skin
    # cap the number of cells when a few balls are far from the rest (32 per ball: a pile
    # spread over a wide plate, with grains in the catch troughs, keeps cells of about a
    # grain; at 4 per ball the cells of a 2,000-clump pour grew 2-3 grains wide and the
    # rebuilds slowed the pour 4x)
    area = (xmax - xmin + cs) * (ymax - ymin + cs)
    if area / (cs * cs) > 32.0 * n + 64.0:
        cs = np.sqrt(area / (32.0 * n + 64.0))
    ncx = int((xmax - xmin) / cs) + 1
    ncy = int((ymax - ymin) / cs) + 1
    ncell = ncx * ncy
    cell = np.empty(n, np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        ix = int((x[i] - xmin) / cs)
        iy = int((y[i] - ymin) / cs)
        if ix >= ncx:
            ix = ncx - 1
        if iy >= ncy:
            iy = ncy - 1
        c = iy * ncx + ix
        cell[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    start = count[:-1].copy()
    order = np.empty(n, np.int64)
    fill = start.copy()
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    cap = 8 * n + 64
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        c = cell[i]
        cx = c % ncx
        cy = c // ncx
        xi = x[i]
        yi = y[i]
        ri = r[i] + skin
        ci = clump[i]
        m0 = m
        for ddy in range(-1, 2):
            yy = cy + ddy
            if yy < 0 or yy >= ncy:
                continue
            for ddx in range(-1, 2):
                xx = cx + ddx
                if xx < 0 or xx >= ncx:
                    continue
                cc = yy * ncx + xx
                for q in range(start[cc], count[cc + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    if ci >= 0 and clump[j] == ci:
                        continue
                    dx = x[j] - xi
                    dy = y[j] - yi
                    rr = ri + r[j]
                    if dx * dx + dy * dy < rr * rr:
                        if m == cap:
                            cap *= 2
                            npi = np.empty(cap, np.int64)
                            npj = np.empty(cap, np.int64)
                            npi[:m] = pi[:m]
                            npj[:m] = pj[:m]
                            pi = npi
                            pj = npj
                        pi[m] = i
                        pj[m] = j
                        m += 1
        # insertion sort of this ball's partners keeps the list ordered by key
        for a in range(m0 + 1, m):
            v = pj[a]
            b = a - 1
            while b >= m0 and pj[b] > v:
                pj[b + 1] = pj[b]
                b -= 1
            pj[b + 1] = v
    pi = pi[:m].copy()
    pj = pj[:m].copy()
    ph = np.zeros((m, nh))
    # merge history of pairs present in both lists
    a = 0
    nold = old_i.shape[0]
    for k in range(m):
        key = pi[k] * n + pj[k]
        while a < nold and old_i[a] * n + old_j[a] < key:
            a += 1
        if a < nold and old_i[a] * n + old_j[a] == key:
            for s in range(nh):
                ph[k, s] = old_h[a, s]
    return pi, pj, ph


@njit(cache=True)
def segment_point(px, py, ax, ay, bx, by):
    """Parameter t of the projection of p on segment a-b (unclamped) and |b-a|^2."""
    ex = bx - ax
    ey = by - ay
    l2 = ex * ex + ey * ey
    if l2 == 0.0:
        return 0.0, l2
    return ((px - ax) * ex + (py - ay) * ey) / l2, l2


@njit(cache=True)
def build_wall_pairs(x, y, r, wax, way, wbx, wby, wact, skin, old_i, old_w, old_h):
    """Ball-wall Verlet list with history merged from the previous list.

    Each wall tests only the balls whose centres fall in its bounding box grown by the
    largest radius and the skin (balls sorted by x, found by bisection): a drum of 72 short
    segments rebuilt every ~17 steps spent about as long here, testing every ball against
    every wall, as on the contacts. The pairs come out sorted by ``i * nw + w``, the order of
    the brute-force loop, so forces sum in the same order.
    """
    n = x.shape[0]
    nw = wax.shape[0]
    nh = old_h.shape[1]
    keys = np.empty(2 * n + 16, np.int64)
    m = 0
    if n > 0 and nw > 0:
        order = np.argsort(x)
        xs = x[order]
        grow = r.max() + skin
        for w in range(nw):
            if wact[w] == 0:
                continue
            lo = np.searchsorted(xs, min(wax[w], wbx[w]) - grow)
            hi = np.searchsorted(xs, max(wax[w], wbx[w]) + grow, side="right")
            ylo = min(way[w], wby[w]) - grow
            yhi = max(way[w], wby[w]) + grow
            for q in range(lo, hi):
                i = order[q]
                if y[i] < ylo or y[i] > yhi:
                    continue
                t, l2 = segment_point(x[i], y[i], wax[w], way[w], wbx[w], wby[w])
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
                dx = x[i] - (wax[w] + t * (wbx[w] - wax[w]))
                dy = y[i] - (way[w] + t * (wby[w] - way[w]))
                rr = r[i] + skin
                if dx * dx + dy * dy < rr * rr:
                    if m == keys.shape[0]:
                        grown = np.empty(2 * m, np.int64)
                        grown[:m] = keys[:m]
                        keys = grown
                    keys[m] = i * nw + w
                    m += 1
    keys = np.sort(keys[:m])
    qi = keys // nw if nw > 0 else keys
    qw = keys % nw if nw > 0 else keys
    qh = np.zeros((m, nh))
    a = 0
    nold = old_i.shape[0]
    for k in range(m):
        key = qi[k] * nw + qw[k]
        while a < nold and old_i[a] * nw + old_w[a] < key:
            a += 1
        if a < nold and old_i[a] * nw + old_w[a] == key:
            for s in range(nh):
                qh[k, s] = old_h[a, s]
    return qi, qw, qh
