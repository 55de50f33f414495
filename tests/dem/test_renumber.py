"""Renumbering the bodies along space: the same run under other ids."""

import math

import numpy as np
import pytest

import dem
from dem.errors import DEMInputError
from dem.renumber import spatial_order


def _box(n=60, seed=3, threads=1, rolling=False):
    """Balls and two-ball clumps dropped into a box, with sliding and rolling contacts."""
    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), seed=seed, skin=0.3e-3,
                         tangential_damping=1.0, threads=threads)
    m = sim.add_material("sand", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.set_pair(m, m, friction=0.5, restitution=0.4)
    if rolling:
        sim.add_effect("rolling_resistance", mu_r=0.3)
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    x = (k % 8 + 0.5) * 3e-3 + rng.uniform(-2e-4, 2e-4, n)
    y = 5e-3 + (k // 8) * 3e-3
    r = rng.uniform(0.5e-3, 1.0e-3, n)
    ball = k % 2 == 0
    sim.add_balls(x[ball], y[ball], r[ball], material=m)
    pair = np.array([[-0.4, 0.0, 0.6], [0.4, 0.0, 0.6]])
    sim.add_clumps([pair], np.zeros((~ball).sum(), np.int64), x[~ball], y[~ball],
                   angle=rng.uniform(0, math.pi, (~ball).sum()), scale=r[~ball] * 1.2,
                   material=m)
    sim.add_polyline([(0.0, 0.2), (0.0, 0.0), (24e-3, 0.0), (24e-3, 0.2)], material=m)
    return sim


def _state(sim, new=None):
    """Positions, velocities and spins in the old ids (``new[old]`` is a ball's new id)."""
    s = sim.snapshot()
    a = np.stack([s.x, s.y, s.vx, s.vy, s.omega])
    return a if new is None else a[:, new]


def test_spatial_order_is_rows_then_x():
    # rows 1 m high: (0.5, 0) and (0.3, 0.1) share the first, (0.1, 2) is in the third
    assert spatial_order(np.array([0.5, 0.1, 0.3]), np.array([0.0, 2.0, 0.1]),
                         1.0).tolist() == [2, 0, 1]


@pytest.mark.parametrize("rolling,threads", [(False, 1), (True, 1), (True, 2)])
def test_renumbered_run_is_the_same_run(rolling, threads):
    # a bed at rest with its sliding (and rolling) springs loaded, then 2,000 more steps:
    # with the renumbering the forces sum in another order, so the runs agree to rounding
    # (measured 6e-18 m against 1e-3 m grains), not to the bit; the history goes with the
    # pairs (carried with the wrong sign, the rolling spring moves the bed by 4e-6 m)
    a, b = _box(rolling=rolling, threads=threads), _box(rolling=rolling, threads=threads)
    for sim in (a, b):
        sim.run(steps=30000)
    assert np.array_equal(_state(a), _state(b))
    old_members = [b.clump_members(k) for k in range(b.n_clumps)]
    new = b.renumber()
    assert sorted(new.tolist()) == list(range(b.n_balls))
    # every clump keeps its members, now numbered one after the other
    got = sorted(tuple(b.clump_members(k)) for k in range(b.n_clumps))
    assert got == sorted(tuple(new[m]) for m in old_members)
    assert all(np.all(np.diff(b.clump_members(k)) == 1) for k in range(b.n_clumps))
    assert np.array_equal(_state(b, new), _state(a))
    for sim in (a, b):
        sim.run(steps=2000)
    d = np.abs(_state(b, new) - _state(a))
    assert d[:2].max() < 1e-12
    assert d[2:4].max() < 1e-9


def test_rolling_history_changes_sign_when_a_pair_swaps():
    # the same check with the rolling spring carried over unchanged (+1): the renumbered
    # run leaves the other one (the check above can fail)
    a, b = _box(rolling=True), _box(rolling=True)
    for sim in (a, b):
        sim.run(steps=30000)
    eff = type(b._effects[0])
    saved = eff.history_swap
    try:
        eff.history_swap = (1.0,)
        new = b.renumber()
    finally:
        eff.history_swap = saved
    for sim in (a, b):
        sim.run(steps=2000)
    assert np.abs(_state(b, new) - _state(a))[:2].max() > 1e-7   # measured 3.7e-6 m


def test_effect_without_a_swap_rule_is_refused():
    sim = _box(rolling=True)
    sim.run(steps=10)
    eff = type(sim._effects[0])
    saved = eff.history_swap
    try:
        eff.history_swap = None
        with pytest.raises(DEMInputError, match="history_swap"):
            sim.renumber()
    finally:
        eff.history_swap = saved


def test_free_balls_only_are_ordered_along_x_in_a_row():
    # three balls in one row (rows are 8 largest radii high), added right to left
    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81))
    m = sim.add_material("sand", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.add_balls(np.array([3e-3, 1e-3, 2e-3]), np.full(3, 1e-3), np.full(3, 0.4e-3),
                  material=m)
    sim.add_wall((0.0, 0.0), (1e-2, 0.0), material=m)
    sim.run(steps=10)
    assert sim.renumber().tolist() == [2, 0, 1]
    assert np.all(np.diff(sim.snapshot().x) > 0)
