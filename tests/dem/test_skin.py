"""The automatic Verlet skin: its cost model, and a result that does not depend on the skin."""

import math

import numpy as np
import pytest
from beds import bed_in_box

import dem
from dem.errors import DEMInputError
from dem.skin import BUILD_COST_PER_BALL, MAX_STEP, skin_factor, touching_pairs


def _box(skin, n=60, seed=3, threads=1):
    return bed_in_box(skin, n=n, seed=seed, threads=threads)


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


def test_each_ball_takes_the_skin_its_speed_needs():
    from dem.neighbours import SKIN_CAP, SKIN_STEPS, ball_skins

    # half skin 1e-4 m, dt 1e-6 s: a ball at rest keeps 1e-4; at 2 m/s it would travel
    # 2 * 1e-6 * SKIN_STEPS = 2e-4 m in SKIN_STEPS steps; at 20 m/s 2e-3, capped at
    # SKIN_CAP * 1e-4 = 4e-4
    vx = np.array([0.0, 2.0, 0.0, 20.0])
    vy = np.array([0.0, 0.0, -0.1, 0.0])
    r = np.full(4, 5e-4)
    e, reach, ih2 = np.empty(4), np.empty(4), np.empty(4)
    top = ball_skins(vx, vy, r, 1e-4, 1e-6, e, reach, ih2)
    h = np.array([1e-4, 2e-6 * SKIN_STEPS, 1e-4, SKIN_CAP * 1e-4])
    assert SKIN_STEPS * 2e-6 > 1e-4 and SKIN_CAP * 1e-4 < 2e-5 * SKIN_STEPS
    np.testing.assert_allclose(e, r + h, rtol=1e-15)
    np.testing.assert_allclose(reach, r + 2 * h, rtol=1e-15)
    np.testing.assert_allclose(ih2, 1 / h**2, rtol=1e-14)
    assert top == pytest.approx(SKIN_CAP * 1e-4, rel=1e-15)   # the largest share
    # a zero skin: any move rebuilds (a huge finite 1/h^2, so that 0 * it is 0, not NaN)
    ball_skins(np.zeros(4), np.zeros(4), r, 0.0, 1e-6, e, reach, ih2)
    assert np.all(ih2 == 1e300) and np.array_equal(e, r)


def test_reach_list_equals_brute_force():
    from dem.neighbours import build_pairs_eff, build_wall_pairs, build_wall_pairs_eff

    # per-ball reaches: the pair (i, j) is listed when the centres are closer than
    # e_i + e_j, whatever ball has the larger radius or the larger reach
    rng = np.random.default_rng(5)
    n = 500
    r = 1e-4 * np.exp(rng.uniform(0.0, np.log(3.5), n))
    h = np.where(rng.random(n) < 0.1, rng.uniform(1e-4, 4e-4, n), 0.25e-4)
    e = r + h
    x = rng.uniform(0.0, 0.01, n)
    y = rng.uniform(0.0, 0.006, n)
    clump = np.where(np.arange(n) < 100, np.arange(n) // 2, -1).astype(np.int64)
    none = np.empty(0, np.int64)
    pi, pj, _ = build_pairs_eff(x, y, e, clump, none, none, np.zeros((0, 2)))
    want = [(i, j) for i in range(n) for j in range(i + 1, n)
            if not (clump[i] >= 0 and clump[i] == clump[j])
            and (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 < (e[i] + e[j]) ** 2]
    assert list(zip(pi.tolist(), pj.tolist(), strict=True)) == want
    assert sum(h[i] > 0.25e-4 or h[j] > 0.25e-4 for i, j in want) > 0
    # walls: a reach of r + skin for all is the classic list
    wax, way = np.array([0.0, 0.01]), np.array([0.0, 0.0])
    wbx, wby = np.array([0.01, 0.01]), np.array([0.0, 0.006])
    act = np.ones(2, np.int64)
    a = build_wall_pairs(x, y, r, wax, way, wbx, wby, act, 0.5e-4, none, none,
                         np.zeros((0, 2)))
    b = build_wall_pairs_eff(x, y, r + 0.5e-4, wax, way, wbx, wby, act, none, none,
                             np.zeros((0, 2)))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and len(a[0]) > 0


def test_a_fast_stream_no_longer_sets_every_rebuild():
    # 40 balls moving at 7 m/s, far apart (no contacts), skin 2e-4 m, dt 1e-6 s. Each
    # ball's share of the skin: 7 m/s * 1e-6 s * SKIN_STEPS = 7e-4 m, capped at
    # SKIN_CAP * 1e-4 = 4e-4 m, used up after 4e-4 / 7e-6 = 57.1 steps, so a build every
    # 58 steps: at steps 0, 58, ..., 2958 of 3,000, 52 builds. With one skin for all
    # (half of it, 1e-4 m, used up after 14.3 steps) it was one every 15: 200
    from dem.neighbours import SKIN_CAP, SKIN_STEPS

    assert 7e-6 * SKIN_STEPS > SKIN_CAP * 1e-4
    sim = dem.Simulation(contact="hertz", gravity=(0.0, 0.0), skin=2e-4, dt=1e-6)
    m = sim.add_material("sand", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.set_pair(m, m, friction=0.5, restitution=0.4)
    k = np.arange(40)
    sim.add_balls(k * 5e-3, np.zeros(40), np.full(40, 5e-4), material=m,
                  vy=np.full(40, -7.0))
    sim.run(steps=3000)
    per = math.floor(SKIN_CAP * 1e-4 / 7e-6) + 1
    assert per == 58
    assert sim.rebuild_count() == 1 + 2999 // per == 52
