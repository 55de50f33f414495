"""Renumbering the bodies along space, so that a thread's share of the contacts is also the
share of the bodies it advances.

Balls are numbered in the order they were added; in a funnel pour that is the hopper's rows,
so after the pour a pile's neighbours carry unrelated numbers. On two threads each step's
contacts (split by the list's first index) then read and write balls that the other thread
has just moved, and the step ran 1.24x faster than on one thread. The same state with its
clumps numbered row by row in space ran 1.5-1.6x faster (the paper pour at step 200,000,
``benchmarks/README.md``, "Threads and the numbering of the balls").
"""

from __future__ import annotations

import numpy as np

from dem.errors import DEMInputError

#: Height of the rows bodies are numbered along, in largest ball radii.
ROW_RADII = 8.0


def spatial_order(x, y, row):
    """Order of bodies at ``(x, y)`` (m) row by row of height ``row`` (m), then along x.

    >>> spatial_order(np.array([0.5, 0.1, 0.3]), np.array([0.0, 2.0, 0.1]), 1.0).tolist()
    [2, 0, 1]
    """
    y = np.asarray(y, float)
    band = np.floor((y - y.min()) / row) if y.size else y
    return np.lexsort((np.asarray(x, float), band))


def renumber(sim) -> np.ndarray:
    """Renumber ``sim``'s balls and clumps along space (:func:`spatial_order` of the clumps'
    centroids and the free balls' centres; a clump's members stay together, in their order).

    The state, the neighbour lists and their contact history are carried over, so the run
    goes on as it would have with each ball's forces summed in another order. Returns the
    new index of every old ball.
    """
    b, c = sim._b, sim._c
    nb, nc = sim.n_balls, sim.n_clumps
    if nb < 2:
        return np.arange(nb)
    signs = _swap_signs(sim)
    clump = b["clump"]
    free = np.flatnonzero(clump < 0)
    bx = np.concatenate([c["cx"], b["x"][free]])
    by = np.concatenate([c["cy"], b["y"][free]])
    order = spatial_order(bx, by, ROW_RADII * float(b["r"].max()))
    # each body's balls, in body order: a clump's members, or the free ball itself
    start = np.concatenate([c["c_start"], np.zeros(free.size, np.int64)])
    count = np.concatenate([c["c_count"], np.ones(free.size, np.int64)])
    balls = np.concatenate([c["c_members"], free]).astype(np.int64)
    offset = np.concatenate([np.zeros(nc, np.int64), np.arange(free.size) + c["c_members"].size])
    first = np.where(order < nc, start[order], offset[order])
    cnt = count[order]
    pos = np.repeat(first - np.concatenate([[0], np.cumsum(cnt)[:-1]]), cnt) + np.arange(nb)
    border = balls[pos]                              # new ball q is old ball border[q]
    newb = np.empty(nb, np.int64)
    newb[border] = np.arange(nb)
    corder = order[order < nc]                       # new clump k is old clump corder[k]
    newc = np.empty(nc, np.int64)
    newc[corder] = np.arange(nc)

    for key in list(b):
        b[key] = b[key][border]
    if nc:
        mem = b["clump"] >= 0
        b["clump"][mem] = newc[b["clump"][mem]]
        for key in list(c):
            if key not in ("c_start", "c_members"):
                c[key] = c[key][corder]
        # the new numbering holds each clump's members one after the other, clumps in their
        # new order: the member list is the members' ids in order
        c["c_members"] = np.flatnonzero(mem).astype(np.int64)
        c["c_start"] = np.concatenate([[0], np.cumsum(c["c_count"])[:-1]]).astype(np.int64)

    L = sim._lists
    pi, pj, ph = newb[L[0]], newb[L[1]], L[2].copy()
    swap = pi > pj
    if swap.any():
        pi[swap], pj[swap] = pj[swap], pi[swap]
        ph[swap] *= signs[None, :]
    k = np.argsort(pi * nb + pj, kind="stable")
    qi = newb[L[3]]
    q = np.lexsort((L[4], qi))
    sim._lists = [pi[k], pj[k], ph[k], qi[q], L[4][q], L[5][q]]
    if getattr(sim, "_pbounds", None) is not None:
        from dem.neighbours import pair_chunks

        pair_chunks(sim._lists[2], sim.threads, sim._pbounds)
    return newb


def _swap_signs(sim) -> np.ndarray:
    """Per history slot, the factor a slot takes when a pair's balls trade places."""
    from dem.simulation import _CORE_HIST

    # the core slots: the tangential force and the normal force, both the same seen from
    # either ball (the tangential velocity of j relative to i is symmetric in the two)
    signs = [1.0] * _CORE_HIST
    for e in sim._effects:
        if e.kind != "contact" or not e.n_history:
            continue
        if e.history_swap is None or len(e.history_swap) != e.n_history:
            raise DEMInputError(f"renumber: effect {e.name!r} does not say how its contact "
                                "history changes when a pair's balls trade places "
                                "(Effect.history_swap)")
        signs += [float(v) for v in e.history_swap]
    signs += [1.0] * (sim._nh - len(signs))
    return np.asarray(signs[:sim._nh])
