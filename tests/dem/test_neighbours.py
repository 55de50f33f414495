"""The Verlet list against a brute-force scan, and its history carry-over."""

import numpy as np
import pytest

from dem.neighbours import build_pairs


def brute_pairs(x, y, r, clump, skin):
    """Every i < j (not of one clump) whose gap is below ``skin``: the list's definition."""
    out = []
    n = len(x)
    for i in range(n):
        for j in range(i + 1, n):
            if clump[i] >= 0 and clump[i] == clump[j]:
                continue
            if (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 < (r[i] + r[j] + skin) ** 2:
                out.append((i, j))
    return out


@pytest.mark.parametrize("ratio", [1.0, 3.5, 13.0])
def test_polydisperse_list_equals_brute_force(ratio):
    # radii spread as in the funnel samples: uniform 3.5x, well graded 13x (fines and
    # coarse grains in one list: each pair is found from its larger ball, see build_pairs)
    rng = np.random.default_rng(3)
    n = 600
    r = 1e-4 * np.exp(rng.uniform(0.0, np.log(ratio), n))
    x = rng.uniform(0.0, 0.01, n)
    y = rng.uniform(0.0, 0.006, n)
    # pairs of consecutive balls form clumps (their own pairs are never listed); ties of
    # equal radius included
    clump = np.where(np.arange(n) < 200, np.arange(n) // 2, -1).astype(np.int64)
    r[300:320] = r[300]
    skin = 0.5e-4
    empty = np.zeros((0, 2))
    pi, pj, ph = build_pairs(x, y, r, clump, skin, np.empty(0, np.int64),
                             np.empty(0, np.int64), empty)
    assert list(zip(pi.tolist(), pj.tolist(), strict=True)) == brute_pairs(x, y, r, clump, skin)
    assert ph.shape == (len(pi), 2) and not ph.any()


@pytest.mark.parametrize("threads,skin_radii", [(2, 0.5), (3, 0.5), (2, 6.0), (5, 6.0)])
def test_parallel_build_gives_the_serial_list(threads, skin_radii):
    # the threaded builder's list and history equal the serial one's pair for pair; a skin
    # of 6 radii lists more pairs than the threads' slices hold (8 a ball), so a slice
    # fills up and the list is built on one thread instead
    from dem.neighbours import SCAN_BLOCK, build_pairs_parallel

    rng = np.random.default_rng(11)
    n = 3 * SCAN_BLOCK + 17  # blocks dealt out unevenly, the last one short
    r = 1e-4 * np.exp(rng.uniform(0.0, np.log(3.5), n))
    x = rng.uniform(0.0, 0.012, n)
    y = rng.uniform(0.0, 0.008, n)
    clump = np.where(np.arange(n) < 300, np.arange(n) // 3, -1).astype(np.int64)
    skin = skin_radii * 1e-4
    none_i = np.empty(0, np.int64)
    old = build_pairs(x, y, r, clump, 0.3e-4, none_i, none_i, np.zeros((0, 2)))
    old[2][:] = rng.random(old[2].shape)  # history to carry over
    serial = build_pairs(x, y, r, clump, skin, *old)
    par = build_pairs_parallel(x, y, r, clump, skin, *old, threads)
    # the slices hold C * (8 ceil(n / C) + 64 (blocks // C + 1)) <= 6,672 pairs in all: a
    # longer list cannot have fitted
    assert len(serial[0]) > (6_672 if skin_radii > 1 else 1_000)
    for a, b in zip(serial, par, strict=True):
        assert np.array_equal(a, b)
    assert list(zip(par[0].tolist(), par[1].tolist(), strict=True)) == brute_pairs(
        x, y, r, clump, skin)


def test_history_follows_its_pair():
    # three balls in a row; the middle pair's history survives a rebuild in which the
    # far pair (0, 2) joins the list
    x = np.array([0.0, 1.9e-3, 3.8e-3])
    y = np.zeros(3)
    r = np.full(3, 1e-3)
    clump = np.full(3, -1, np.int64)
    pi, pj, ph = build_pairs(x, y, r, clump, 0.0, np.empty(0, np.int64),
                             np.empty(0, np.int64), np.zeros((0, 2)))
    assert list(zip(pi.tolist(), pj.tolist(), strict=True)) == [(0, 1), (1, 2)]
    ph[1] = [7.0, 8.0]
    pi2, pj2, ph2 = build_pairs(x, y, r, clump, 2.0e-3, pi, pj, ph)
    assert list(zip(pi2.tolist(), pj2.tolist(), strict=True)) == [(0, 1), (0, 2), (1, 2)]
    assert ph2[2].tolist() == [7.0, 8.0] and not ph2[:2].any()


def test_list_builder_helpers_match_numpy():
    # the builders' own median and counting sort (they replace numpy's inside the kernels
    # to cut the cold compile) give numpy's results, ties included
    from dem.neighbours import _buckets, _median

    g = np.random.default_rng(0)
    for n in (1, 2, 3, 4, 5, 10, 101, 1000):
        a = g.random(n)
        a[::3] = a[0]  # ties
        assert _median(a) == np.median(a)
        v = g.integers(0, 50, n)
        start, order = _buckets(v, n, 50)
        assert np.array_equal(order, np.argsort(v, kind="stable"))
        assert np.array_equal(start, np.concatenate([[0], np.cumsum(np.bincount(v, minlength=50))]))


def _wall_pairs_brute(x, y, r, wax, way, wbx, wby, wact, skin):
    keys = []
    for i in range(len(x)):
        for w in range(len(wax)):
            if not wact[w]:
                continue
            ex, ey = wbx[w] - wax[w], wby[w] - way[w]
            l2 = ex * ex + ey * ey
            t = 0.0 if l2 == 0 else ((x[i] - wax[w]) * ex + (y[i] - way[w]) * ey) / l2
            t = min(max(t, 0.0), 1.0)
            dx, dy = x[i] - (wax[w] + t * ex), y[i] - (way[w] + t * ey)
            if dx * dx + dy * dy < (r[i] + skin) ** 2:
                keys.append(i * len(wax) + w)
    return sorted(keys)


@pytest.mark.parametrize("case", ["spread", "one column", "walls outside"])
def test_wall_list_equals_brute_force(case):
    # the x-binned search finds exactly the pairs a scan of every ball against every
    # active wall finds, in key order
    from dem.neighbours import build_wall_pairs

    g = np.random.default_rng(3)
    n, nw = 400, 40
    x = g.random(n) * 0.1
    if case == "one column":
        x[:] = 0.05  # every ball in one bin
    y = g.random(n) * 0.05
    r = 1e-3 * (0.5 + g.random(n))
    wax, way = g.random(nw) * 0.1, g.random(nw) * 0.05
    if case == "walls outside":
        wax[::2] += 0.5  # right of every ball
        wax[1::4] -= 0.5
    wbx, wby = wax + g.normal(0, 0.01, nw), way + g.normal(0, 0.01, nw)
    wbx[0], wby[0] = wax[0], way[0]  # a zero-length wall
    wact = (g.random(nw) < 0.8).astype(np.int64)
    skin = 2e-4
    none_i, none_h = np.empty(0, np.int64), np.zeros((0, 2))
    qi, qw, qh = build_wall_pairs(x, y, r, wax, way, wbx, wby, wact, skin, none_i, none_i,
                                  none_h)
    want = _wall_pairs_brute(x, y, r, wax, way, wbx, wby, wact, skin)
    assert len(want) > 20
    assert list(qi * nw + qw) == want
