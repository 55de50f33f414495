"""Verlet neighbour lists built with a cell list (O(N)), with contact history carried over.

Each ball has its own share ``h_i`` of the skin (:func:`ball_skins`: half the skin, more for a
fast ball). A ball pair (i < j, half list) is listed when the gap between the disks is below
``h_i + h_j``; a ball-wall pair when the ball's distance to the segment is below
``r_i + 2 h_i``. The step kernel rebuilds the lists only when a ball has moved more than its
``h_i`` (or, while walls move, a ball plus a wall more than the skin) since the last build, so
between builds no contact can be missed. With every ``h_i`` half the skin this is the classic
Verlet list (:func:`build_pairs`, :func:`build_wall_pairs`).
Both lists are sorted by key (``i * n + j`` and ``i * nw + w``) so history is merged in O(n).
"""

import math

import numpy as np
from numba import njit, prange

# The helpers below (and the x-bins of build_wall_pairs) replace np.median, np.argsort,
# np.sort, np.searchsorted, array reductions and slice copies inside the list builders:
# numba compiles each of those from its generic library implementation (quicksort and
# partition factories, the shape-checked slice assignment with its formatted error
# message), which cost about 13 of the 33 s of the engine's cold first call
# (benchmarks/README.md, cold compile); these loops compile in a fraction of that.


@njit(cache=True, error_model="numpy")
def _median(a):
    """Median of a float array (mean of the two middle values when even): quickselect
    on a copy."""
    n = a.shape[0]
    w = np.empty(n, np.float64)
    for i in range(n):
        w[i] = a[i]
    hi_v = _select(w, n // 2)
    if n % 2 == 1:
        return hi_v
    lo_v = w[0]
    for i in range(1, n // 2):
        if w[i] > lo_v:
            lo_v = w[i]
    return 0.5 * (lo_v + hi_v)


@njit(cache=True, error_model="numpy")
def _select(w, k):
    """Rearrange ``w`` so that ``w[k]`` holds its k-th smallest value, everything before it
    is <= and everything after >= (Hoare's selection, median-of-three pivot)."""
    lo = 0
    hi = w.shape[0] - 1
    while hi > lo:
        mid = (lo + hi) // 2
        a, b, c = w[lo], w[mid], w[hi]
        piv = max(min(a, b), min(max(a, b), c))
        i = lo
        j = hi
        while i <= j:
            while w[i] < piv:
                i += 1
            while w[j] > piv:
                j -= 1
            if i <= j:
                t = w[i]
                w[i] = w[j]
                w[j] = t
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return w[k]


@njit(cache=True, error_model="numpy")
def _extent(a):
    """(min, max) of a non-empty float array."""
    lo = a[0]
    hi = a[0]
    for i in range(1, a.shape[0]):
        lo = min(lo, a[i])
        hi = max(hi, a[i])
    return lo, hi


@njit(cache=True, error_model="numpy")
def _buckets(key, m, nb):
    """Counting sort of ``key[:m]`` (ints in 0..nb-1): ``start`` (nb + 1; bucket b is
    ``order[start[b]:start[b + 1]]``) and ``order``, the indices in key order, stable."""
    start = np.empty(nb + 1, np.int64)
    for b in range(nb + 1):
        start[b] = 0
    for k in range(m):
        start[key[k] + 1] += 1
    for b in range(nb):
        start[b + 1] += start[b]
    fill = np.empty(nb, np.int64)
    for b in range(nb):
        fill[b] = start[b]
    order = np.empty(m, np.int64)
    for k in range(m):
        b = key[k]
        order[fill[b]] = k
        fill[b] += 1
    return start, order


#: A ball's share of the skin covers what it travels in this many steps at its speed at the
#: list build (at least half the skin, at most :data:`SKIN_CAP` times that). With one skin
#: for all, a 200 mm stream falling at up to 2 m/s set the rebuilds of the whole paper pour
#: (one every 26 steps, a sixth of its time) while the heap and the hopper, most of the
#: balls, had barely moved; a wider share for the fast balls lists a few more pairs in a
#: sparse stream instead.
SKIN_STEPS = 100.0
SKIN_CAP = 4.0


@njit(cache=True, error_model="numpy")
def ball_skins(vx, vy, r, half_skin, dt, e, reach, ih2):
    """Each ball's share of the skin ``h`` at a list build: ``e = r + h`` (its reach for
    :func:`build_pairs_eff`), ``reach = r + 2 h`` (for :func:`build_wall_pairs_eff`) and
    ``ih2 = 1 / h^2`` (the kernel rebuilds once ``|x - x_ref|^2 ih2 > 1`` for a ball).

    ``h = clip(|v| dt SKIN_STEPS, half_skin, SKIN_CAP half_skin)``, m. Returns the largest
    ``h``, m.
    """
    hmax = SKIN_CAP * half_skin
    top = half_skin
    for i in range(r.shape[0]):
        h = math.sqrt(vx[i] * vx[i] + vy[i] * vy[i]) * dt * SKIN_STEPS
        if not h > half_skin:   # also a NaN speed: the kernel's checks report it
            h = half_skin
        elif h > hmax:
            h = hmax
        top = max(top, h)
        e[i] = r[i] + h
        reach[i] = r[i] + 2.0 * h
        # a zero skin (a user's) rebuilds after any move, as it did with one skin for all
        ih2[i] = 1.0 / (h * h) if h > 0.0 else 1e300
    return top


@njit(cache=True, error_model="numpy")
def _plus(r, c):
    """``r + c`` for a float array, as a loop (see the note on the helpers above)."""
    out = np.empty(r.shape[0], np.float64)
    for i in range(r.shape[0]):
        out[i] = r[i] + c
    return out


@njit(cache=True, error_model="numpy")
def _grow(a, m, cap):
    """A copy of ``a[:m]`` in a new int64 array of length ``cap``."""
    out = np.empty(cap, np.int64)
    for k in range(m):
        out[k] = a[k]
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _grid(x, y, e, clump):
    """Cells for :func:`build_pairs_eff`: ``(xmin, ymin, cs, ncx, ncy, head, order, xs, ys,
    es, cl)``.

    ``e`` is each ball's reach: its radius plus its share of the skin. Cells are sized for
    a median reach (each pair is found from the ball of larger reach, which searches as
    many cells as its own ``2 e`` needs). ``order`` lists the balls cell by cell,
    ``head[c + 1]:head[c + 2]`` is cell c's slice of it, and ``xs, ys, es`` are the balls'
    coordinates and reaches copied in that order, so a row of cells is read contiguously.
    """
    n = x.shape[0]
    xmin, xmax = _extent(x)
    ymin, ymax = _extent(y)
    cs = 2.0 * _median(e)
    area = (xmax - xmin + cs) * (ymax - ymin + cs)
    if area / (cs * cs) > 32.0 * n + 64.0:
        cs = np.sqrt(area / (32.0 * n + 64.0))
    ncx = int((xmax - xmin) / cs) + 1
    ncy = int((ymax - ymin) / cs) + 1
    ncell = ncx * ncy
    cell = np.empty(n, np.int64)
    # head[c + 1] counts cell c's balls, becomes (prefix sums) the end of its slice of the
    # cell order, and (filled from the last ball) its start: one array, no copies; a pour's
    # grid has 100,000s of cells, mostly empty
    head = np.empty(ncell + 2, np.int64)
    for c in range(ncell + 2):
        head[c] = 0
    for i in range(n):
        ix = int((x[i] - xmin) / cs)
        iy = int((y[i] - ymin) / cs)
        if ix >= ncx:
            ix = ncx - 1
        if iy >= ncy:
            iy = ncy - 1
        c = iy * ncx + ix
        cell[i] = c
        head[c + 1] += 1
    for c in range(ncell):
        head[c + 1] += head[c]
    head[ncell + 1] = n
    order = np.empty(n, np.int64)
    for i in range(n - 1, -1, -1):
        c = cell[i]
        head[c + 1] -= 1
        order[head[c + 1]] = i
    xs = np.empty(n, np.float64)
    ys = np.empty(n, np.float64)
    es = np.empty(n, np.float64)
    cl = np.empty(n, np.int64)
    for q in range(n):
        i = order[q]
        xs[q] = x[i]
        ys[q] = y[i]
        es[q] = e[i]
        cl[q] = clump[i]
    return xmin, ymin, cs, ncx, ncy, head, order, xs, ys, es, cl


@njit(cache=True, error_model="numpy", inline="always")
def _scan(i0, i1, x, y, e, clump, xmin, ymin, cs, ncx, ncy, head, order, xs, ys, es,
          cl, pa, pb, m, cap):
    """Pairs found from balls ``i0`` to ``i1 - 1``, written to ``pa, pb`` from ``m`` on;
    stops before a ball whose candidates could pass ``cap``.

    Returns ``(m, i)``: the end of what was written and the ball to go on from (``i >= i1``
    when every ball was scanned).
    """
    i = i0
    while i < i1:
        ei = e[i]
        reach = 2.0 * ei
        # cells whose balls can lie within reach of ball i's centre
        x0 = max(int((x[i] - reach - xmin) / cs), 0)
        x1 = min(int((x[i] + reach - xmin) / cs), ncx - 1)
        y0 = max(int((y[i] - reach - ymin) / cs), 0)
        y1 = min(int((y[i] + reach - ymin) / cs), ncy - 1)
        bound = 0
        for yy in range(y0, y1 + 1):
            bound += head[yy * ncx + x1 + 2] - head[yy * ncx + x0 + 1]
        if m + bound > cap:
            return m, i
        xi = x[i]
        yi = y[i]
        ci = clump[i]
        for yy in range(y0, y1 + 1):
            for q in range(head[yy * ncx + x0 + 1], head[yy * ncx + x1 + 2]):
                j = order[q]
                ej = es[q]
                dx = xs[q] - xi
                dy = ys[q] - yi
                rr = ei + ej
                mine = (ej < ei) | ((ej == ei) & (j > i))
                hit = mine & (dx * dx + dy * dy < rr * rr) & ((ci < 0) | (cl[q] != ci))
                pa[m] = min(i, j)
                pb[m] = max(i, j)
                m += np.int64(hit)
        i += 1
    return m, i


@njit(cache=True, error_model="numpy", inline="always")
def _scan_growing(i0, i1, x, y, e, clump, G, pa, pb, m):
    """:func:`_scan` over balls ``i0`` to ``i1 - 1``, growing ``pa, pb`` as needed; returns
    ``(pa, pb, m)``."""
    xmin, ymin, cs, ncx, ncy, head, order, xs, ys, es, cl = G
    i = i0
    while i < i1:
        m, i = _scan(i, i1, x, y, e, clump, xmin, ymin, cs, ncx, ncy, head, order, xs,
                     ys, es, cl, pa, pb, m, pa.shape[0])
        if i < i1:
            cap = 2 * pa.shape[0] + 64
            pa = _grow(pa, m, cap)
            pb = _grow(pb, m, cap)
    return pa, pb, m


@njit(cache=True, error_model="numpy", inline="always")
def _finish(pa, pb, m, n, old_i, old_j, old_h):
    """The found pairs in key order ``i * n + j`` (whatever order they were found in) with
    the history of the pairs also in the old list: ``(pi, pj, ph)``."""
    nh = old_h.shape[1]
    # counting sort by the first index, then each ball's partners in increasing order
    first, by_first = _buckets(pa, m, n)
    pi = np.empty(m, np.int64)
    pj = np.empty(m, np.int64)
    for q in range(m):
        pi[q] = pa[by_first[q]]
        pj[q] = pb[by_first[q]]
    for i in range(n):
        m0 = first[i]
        for a in range(m0 + 1, first[i + 1]):
            v = pj[a]
            b = a - 1
            while b >= m0 and pj[b] > v:
                pj[b + 1] = pj[b]
                b -= 1
            pj[b + 1] = v
    ph = np.empty((m, nh), np.float64)
    for k in range(m):
        for s_ in range(nh):
            ph[k, s_] = 0.0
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


@njit(cache=True, error_model="numpy")
def build_pairs(x, y, r, clump, skin, old_i, old_j, old_h):
    """Ball-ball Verlet list with history merged from the previous list: the pairs whose
    gap is below ``skin`` (:func:`build_pairs_eff` with every reach ``r + skin / 2``)."""
    return build_pairs_eff(x, y, _plus(r, 0.5 * skin), clump, old_i, old_j, old_h)


@njit(cache=True, error_model="numpy")
def build_pairs_eff(x, y, e, clump, old_i, old_j, old_h):
    """Ball-ball Verlet list with history merged from the previous list: the pairs whose
    centres are closer than ``e_i + e_j``, ``e`` each ball's reach (its radius plus its
    share of the skin, :func:`ball_skins`).

    Returns ``(pi, pj, ph)``: int64 arrays of the pairs and their (npairs, nh) history,
    sorted by ``i * n + j``. The cells are sized for a median reach, and each pair is found
    from its ball of larger reach (the higher index among equals), which scans the cells
    its own ``2 e`` needs: with one cell size for the largest ball, a well-graded
    sample's cells held dozens of fines each. The balls are copied in cell order so a row of
    cells is read contiguously, with a branch-free test per candidate; a counting sort by
    the first index puts the pairs in key order. The list is the one a scan of every
    candidate within ``r_i + r_j + skin`` gives (funnel pours, benchmarks/funnel_profile.py:
    2,000 four-ball clumps 750-1,010 us a build before, 340-440 us after; 1,000 well-graded
    clumps 2.3-2.9 ms before, 0.9-1.0 ms after; the paper pour's 8,000 disks under a funnel
    200 mm up, 158,000 cells: 6.4 ms before, 2.0 ms after).
    """
    n = x.shape[0]
    if n < 2:
        ni = np.empty(0, np.int64)
        nj = np.empty(0, np.int64)
        return ni, nj, np.empty((0, old_h.shape[1]), np.float64)
    G = _grid(x, y, e, clump)
    cap = 8 * n + 64
    # np.int64(0), not 0: a literal count makes numba compile _grow and _buckets twice,
    # once for Literal[int](0) while the loop's types are still propagating
    pa, pb, m = _scan_growing(0, n, x, y, e, clump, G, np.empty(cap, np.int64),
                              np.empty(cap, np.int64), np.int64(0))
    return _finish(pa, pb, m, n, old_i, old_j, old_h)


#: Balls a thread scans at a time in :func:`build_pairs_parallel` (blocks dealt out in
#: turn, so a thread's share mixes the stream's balls and the heap's).
SCAN_BLOCK = 256


@njit(cache=True, error_model="numpy", parallel=True)
def _scan_blocks(C, per, x, y, e, clump, xmin, ymin, cs, ncx, ncy, head, order, xs,
                 ys, es, cl, pa, pb):
    """The candidate scan of :func:`build_pairs_parallel_eff` on ``C`` threads: thread c scans
    the blocks ``c, c + C, ...`` of :data:`SCAN_BLOCK` balls into ``pa, pb`` from ``c * per``
    on. Returns, per thread, the end of what it wrote, or -1 where its slice filled up.

    Only this loop is compiled ``parallel=True``: in a parallel function, numba also turns
    the array allocations and loops of the list's other stages into parallel regions.
    """
    n = x.shape[0]
    nblk = (n + SCAN_BLOCK - 1) // SCAN_BLOCK
    end = np.empty(C, np.int64)
    for c in range(C):
        end[c] = 0
    for c in prange(C):
        m = c * per
        cap = m + per
        for t in range((nblk - c + C - 1) // C):
            i0 = (c + t * C) * SCAN_BLOCK
            i1 = min(i0 + SCAN_BLOCK, n)
            m, i = _scan(i0, i1, x, y, e, clump, xmin, ymin, cs, ncx, ncy, head, order,
                         xs, ys, es, cl, pa, pb, m, cap)
            if i < i1:
                m = -1
                break
        end[c] = m
    return end


@njit(cache=True, error_model="numpy")
def build_pairs_parallel(x, y, r, clump, skin, old_i, old_j, old_h, C):
    """:func:`build_pairs` with the candidate scan on ``C`` threads
    (:func:`build_pairs_parallel_eff` with every reach ``r + skin / 2``)."""
    return build_pairs_parallel_eff(x, y, _plus(r, 0.5 * skin), clump, old_i, old_j, old_h,
                                    C)


@njit(cache=True, error_model="numpy")
def build_pairs_parallel_eff(x, y, e, clump, old_i, old_j, old_h, C):
    """:func:`build_pairs_eff` with the candidate scan (two thirds of a build: 1.07 of 1.6 ms
    in the paper pour, benchmarks/README.md) split over ``C`` threads.

    Thread c scans the blocks of :data:`SCAN_BLOCK` balls ``c, c + C, ...`` into its own
    slice of one buffer (8 pairs a ball, where a 2D pour lists 1.5-4); should one fill up,
    the list is built on one thread instead. The pairs are then sorted into key order as in
    :func:`build_pairs_eff`, so the list is the same pair for pair, whatever ``C``.
    """
    n = x.shape[0]
    if n < 2:
        ni = np.empty(0, np.int64)
        nj = np.empty(0, np.int64)
        return ni, nj, np.empty((0, old_h.shape[1]), np.float64)
    xmin, ymin, cs, ncx, ncy, head, order, xs, ys, es, cl = _grid(x, y, e, clump)
    nblk = (n + SCAN_BLOCK - 1) // SCAN_BLOCK
    per = 8 * ((n + C - 1) // C) + 64 * (nblk // C + 1)
    pa = np.empty(C * per, np.int64)
    pb = np.empty(C * per, np.int64)
    end = _scan_blocks(C, per, x, y, e, clump, xmin, ymin, cs, ncx, ncy, head, order,
                       xs, ys, es, cl, pa, pb)
    total = 0
    for c in range(C):
        if end[c] < 0:
            return build_pairs_eff(x, y, e, clump, old_i, old_j, old_h)
        total += end[c] - c * per
    # the slices end to end, then into key order
    qa = np.empty(total, np.int64)
    qb = np.empty(total, np.int64)
    m = 0
    for c in range(C):
        for k in range(c * per, end[c]):
            qa[m] = pa[k]
            qb[m] = pb[k]
            m += 1
    return _finish(qa, qb, m, n, old_i, old_j, old_h)


#: A touching pair costs the step kernel about five times a listed pair apart (30 against
#: 6 ns, benchmarks/README.md "The funnel pour's time").
TOUCHING_WEIGHT = 5.0


@njit(cache=True, error_model="numpy")
def pair_chunks(ph, C, out):
    """Split the pair list into ``C`` chunks of about equal force-loop cost, in ``out``
    (C + 1 boundaries).

    A pair that touched at the last step (its last normal force ``ph[k, 1]`` is not zero)
    weighs :data:`TOUCHING_WEIGHT`, one apart 1. Equal counts of pairs left one thread
    with most of the contacts: in a funnel pour the grains of the heap and the hopper, all
    touching, sit at one end of the ball numbering (two threads ran a paper pour at 0.9x
    of one). Computed at each list build only, from the state then, so a run's chunks (and
    its sums) do not depend on how it is cut into calls.
    """
    m = ph.shape[0]
    out[0] = 0
    for c in range(1, C + 1):
        out[c] = m
    if C == 1 or m == 0:
        return
    total = 0.0
    for k in range(m):
        total += TOUCHING_WEIGHT if ph[k, 1] != 0.0 else 1.0
    acc = 0.0
    c = 1
    for k in range(m):
        acc += TOUCHING_WEIGHT if ph[k, 1] != 0.0 else 1.0
        while c < C and acc >= total * c / C:
            out[c] = k + 1
            c += 1


@njit(cache=True, error_model="numpy")
def segment_point(px, py, ax, ay, bx, by):
    """Parameter t of the projection of p on segment a-b (unclamped) and |b-a|^2."""
    ex = bx - ax
    ey = by - ay
    l2 = ex * ex + ey * ey
    if l2 == 0.0:
        return 0.0, l2
    return ((px - ax) * ex + (py - ay) * ey) / l2, l2


@njit(cache=True, error_model="numpy")
def build_wall_pairs(x, y, r, wax, way, wbx, wby, wact, skin, old_i, old_w, old_h):
    """Ball-wall Verlet list with history merged from the previous list: the pairs whose
    distance is below ``r + skin`` (:func:`build_wall_pairs_eff`)."""
    return build_wall_pairs_eff(x, y, _plus(r, skin), wax, way, wbx, wby, wact, old_i, old_w,
                                old_h)


@njit(cache=True, error_model="numpy")
def build_wall_pairs_eff(x, y, reach, wax, way, wbx, wby, wact, old_i, old_w, old_h):
    """Ball-wall Verlet list with history merged from the previous list: the pairs whose
    ball centre lies within ``reach`` (radius plus twice the ball's skin share) of the
    wall.

    Each wall tests only the balls whose centres fall in its bounding box grown by the
    largest radius and the skin (balls binned by x, in bins of that margin): a drum of 72 short
    segments rebuilt every ~17 steps spent about as long here, testing every ball against
    every wall, as on the contacts. The pairs come out sorted by ``i * nw + w``, the order of
    the brute-force loop, so forces sum in the same order.
    """
    n = x.shape[0]
    nw = wax.shape[0]
    nh = old_h.shape[1]
    keys = np.empty(2 * n + 16, np.int64)
    m = np.int64(0)  # not a literal 0 (see build_pairs_eff)
    if n > 0 and nw > 0:
        # balls binned by x (a counting sort into bins of about the search margin): each
        # wall scans the bins its grown x-range overlaps; the distance test decides
        xmin, xmax = _extent(x)
        grow = _extent(reach)[1]
        nb = min(int((xmax - xmin) / grow) + 1, n)
        bw = (xmax - xmin) / nb + 1e-300
        bin_of = np.empty(n, np.int64)
        for i in range(n):
            fb = (x[i] - xmin) / bw
            b = nb - 1  # also where x is not finite: an index stays inside the bins
            if fb < nb - 1:
                b = int(fb) if fb > 0.0 else 0
            bin_of[i] = b
        start, order = _buckets(bin_of, n, nb)
        for w in range(nw):
            if wact[w] == 0:
                continue
            blo = (min(wax[w], wbx[w]) - grow - xmin) / bw
            bhi = (max(wax[w], wbx[w]) + grow - xmin) / bw
            if bhi < 0.0 or blo >= nb:
                continue
            lo = start[int(max(blo, 0.0))]
            hi = start[int(min(bhi, nb - 1.0)) + 1]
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
                rr = reach[i]
                if dx * dx + dy * dy < rr * rr:
                    if m == keys.shape[0]:
                        keys = _grow(keys, m, 2 * m)
                    keys[m] = i * nw + w
                    m += 1
    # keys were found wall by wall, so a stable counting sort by ball puts them in key
    # order i * nw + w
    qi = np.empty(m, np.int64)
    qw = np.empty(m, np.int64)
    for k in range(m):
        qi[k] = keys[k] // nw
    _, by_ball = _buckets(qi, m, n)
    for k in range(m):
        q = keys[by_ball[k]]
        qi[k] = q // nw
        qw[k] = q % nw
    qh = np.empty((m, nh), np.float64)
    for k in range(m):
        for s_ in range(nh):
            qh[k, s_] = 0.0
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
