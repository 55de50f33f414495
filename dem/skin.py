"""The Verlet skin chosen as the run goes (``Simulation(skin="auto")``).

A wider skin lists more pairs that do not touch (each costs a distance test every step); a
narrower one rebuilds the lists more often. With the rebuild interval proportional to the skin
(the list is rebuilt once a ball has moved half of it) and the pairs listed beyond contact
proportional to it too, the cost per step is ``A / s + B s``, lowest where the two terms are
equal. :func:`skin_factor` compares them from counts the run already has (steps, rebuilds,
listed and touching pairs), never from wall time, so the choice is the same on every machine
and every run.

The skin does not change the result: a listed pair that does not touch adds no force and
keeps no history, and the lists are in key order whatever their length, so the touching
pairs are summed in the same order (``tests/dem/test_skin.py`` checks this bit for bit).
Measured on the standard funnel pour (500 four-ball clumps, Sile uniform, one core,
2026-12-18): a fixed skin of 0.15 / 0.25 / 0.35 / 0.5 / 0.7 / 1.0 grain radii took
8.7 / 8.6 / 8.2-8.5 / 8.7 / 9.7 / 11.6 s; on the quick preset's rotating drum, 0.15-0.2
radii ran 22 % faster than 0.7; on the paper pour's 200 mm stream 0.7 beat 0.4 by 42 %. No
fixed value serves all three, and within one pour the falling stream wants a wider skin than
the resting heap.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BUILD_COST_PER_BALL", "skin_factor", "touching_pairs"]

#: A list build's cost per ball, in units of one listed pair's distance test in the step
#: kernel. Measured on saved states of the standard funnel pour (``benchmarks/
#: funnel_profile.py --parts``): a build of 2,000 disks took 350-450 us, a listed pair that
#: does not touch about 6 ns, so about 30 (the paper pour's 8,000 disks: 15-20, its pairs
#: costing 20 ns out of cache). The optimum skin goes with the square root of this, so a
#: factor of 2 off moves the skin by 1.4x, where the cost is flat.
BUILD_COST_PER_BALL = 30.0

#: The most the skin changes at one update, either way: the counts are of the last few
#: thousand steps, and a pour's phases change over tens of thousands.
MAX_STEP = 1.5


def skin_factor(steps: int, rebuilds: int, n_balls: int, listed: int, touching: int) -> float:
    """Factor to multiply the skin by, from the last window's counts.

    Parameters
    ----------
    steps, rebuilds : int
        Steps run and list rebuilds in the window.
    n_balls : int
        Balls in the simulation.
    listed, touching : int
        Ball-ball pairs in the present list, and those of them in contact.

    Returns
    -------
    float
        ``sqrt(rebuild cost per step / cost of the pairs listed beyond contact)``, clipped to
        ``[1 / MAX_STEP, MAX_STEP]``: above 1 the lists are rebuilt too often for what the
        skin saves, below 1 the skin lists too many pairs.

    Examples
    --------
    One rebuild every 50 steps of 2,000 balls and 5,000 listed pairs (the rebuild
    re-lists them all) costs ``(30 * 2000 + 5000) / 50 = 1300`` pair tests a step; with
    4,100 of the 5,000 pairs apart the skin's own cost is 4,100, so the skin should shrink by
    ``sqrt(1300 / 4100) = 0.563``, clipped to 1 / 1.5:

    >>> round(skin_factor(1000, 20, 2000, 5000, 900), 4)
    0.6667
    >>> round(skin_factor(1000, 20, 2000, 1500, 900), 4)   # sqrt(1230 / 600)
    1.4318
    """
    interval = steps / max(rebuilds, 0.5)
    build = (BUILD_COST_PER_BALL * n_balls + listed) / interval
    apart = max(listed - touching, 1)
    f = math.sqrt(build / apart)
    return min(max(f, 1.0 / MAX_STEP), MAX_STEP)


def touching_pairs(x, y, r, pi, pj) -> int:
    """Listed pairs ``(pi[k], pj[k])`` whose balls overlap (centre distance < r_i + r_j)."""
    dx = x[pj] - x[pi]
    dy = y[pj] - y[pi]
    rs = r[pi] + r[pj]
    return int(np.count_nonzero(dx * dx + dy * dy < rs * rs))
