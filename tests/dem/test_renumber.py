"""Renumbering the bodies along space: the same run under other ids."""


import numpy as np
import pytest
from beds import bed_in_box

import dem
from dem.errors import DEMInputError
from dem.renumber import spatial_order


def _box(threads=1, rolling=False):
    """The shared bed (sliding and rolling contacts), with a fixed skin."""
    return bed_in_box(0.3e-3, threads=threads, rolling=rolling)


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
