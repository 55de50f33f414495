"""The automatic Verlet skin: its cost model, and a result that does not depend on the skin."""

import math

import numpy as np
import pytest

import dem
from dem.errors import DEMInputError
from dem.skin import BUILD_COST_PER_BALL, MAX_STEP, skin_factor, touching_pairs


def _box(skin, n=60, seed=3, threads=1):
    """Balls and two-ball clumps dropped into a box: a stream, impacts, then a resting bed."""
    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), seed=seed, skin=skin,
                         tangential_damping=1.0, threads=threads)
    m = sim.add_material("sand", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.set_pair(m, m, friction=0.5, restitution=0.4)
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


def _state(sim):
    s = sim.snapshot()
    return np.concatenate([s.x, s.y, s.vx, s.vy, s.omega, s.theta])


def test_result_is_bit_identical_whatever_the_skin():
    auto, thin, wide = _box("auto"), _box(0.1e-3), _box(1.0e-3)
    for sim in (auto, thin, wide):
        sim.run(steps=30000)
    assert np.array_equal(_state(auto), _state(thin))
    assert np.array_equal(_state(auto), _state(wide))
    # the skin moved from where it started (half the median radius) and stayed in range
    r_med = float(np.median(auto.snapshot().r))
    assert auto._skin != pytest.approx(0.5 * r_med)
    assert 0.05 * r_med <= auto._skin <= 2.0 * r_med
    # a thin skin rebuilds the most; the automatic one fewer than it
    assert thin.rebuild_count() > auto.rebuild_count()


def test_factor_balances_rebuilds_against_pairs_listed_apart():
    # rebuild every 10 steps of 1,000 balls with 3,000 pairs listed, 1,000 touching:
    # (30 * 1000 + 3000) / 10 = 3300 pair tests a step against 2000 apart: sqrt(1.65)
    assert skin_factor(1000, 100, 1000, 3000, 1000) == pytest.approx(
        math.sqrt((BUILD_COST_PER_BALL * 1000 + 3000) / 10 / 2000))
    # no rebuild in the window (a resting bed): the skin shrinks, by at most MAX_STEP
    assert skin_factor(3000, 0, 1000, 3000, 1000) == pytest.approx(1.0 / MAX_STEP)
    # rebuilding every step: it grows, by at most MAX_STEP
    assert skin_factor(1000, 1000, 1000, 1100, 1000) == pytest.approx(MAX_STEP)


def test_touching_pairs_counts_overlaps_only():
    x = np.array([0.0, 1.9, 5.0])
    y = np.zeros(3)
    r = np.ones(3)
    # (0, 1) overlap by 0.1; (1, 2) are 1.1 apart
    assert touching_pairs(x, y, r, np.array([0, 1]), np.array([1, 2])) == 1


@pytest.mark.parametrize("bad", [0.0, -1e-3, "wide"])
def test_bad_skin_is_refused(bad):
    with pytest.raises(DEMInputError, match="skin"):
        dem.Simulation(skin=bad)


def test_automatic_skin_survives_a_checkpoint(tmp_path):
    a = _box("auto")
    a.run(steps=12000)
    b = _box("auto")
    b.run(steps=5000)
    p = tmp_path / "state.npz"
    b.save_checkpoint(p)
    c = dem.Simulation.load_checkpoint(p)
    c.run(steps=7000)
    assert np.array_equal(_state(a), _state(c))


def test_two_threads_do_not_depend_on_how_the_run_is_cut(tmp_path):
    # force chunks and the automatic skin change only at list builds, from the state then
    a = _box("auto", threads=2)
    b = _box("auto", threads=2)
    a.run(steps=12000)
    b.run(steps=5000, check_every=700)
    p = tmp_path / "state.npz"
    b.save_checkpoint(p)
    c = dem.Simulation.load_checkpoint(p)
    c.run(steps=7000, check_every=900)
    assert np.array_equal(_state(a), _state(c))


def test_pair_chunks_weigh_touching_pairs():
    from dem.neighbours import TOUCHING_WEIGHT, pair_chunks

    # 10 pairs: the first 4 touching (last normal force set), 6 apart
    ph = np.zeros((10, 2))
    ph[:4, 1] = 1e-3
    out = np.zeros(3, np.int64)
    pair_chunks(ph, 2, out)
    # total weight 4 * 5 + 6 = 26: the first chunk ends once 13 is reached, after 3 pairs
    assert TOUCHING_WEIGHT == 5.0
    assert out.tolist() == [0, 3, 10]
    pair_chunks(ph, 1, out[:2])
    assert out[:2].tolist() == [0, 10]
