"""Run loop: determinism, checkpoint/resume, instability detection, settled column, output."""

import math
import warnings

import numpy as np
import pytest

import dem


def _bed(threads=1, n=80, seed=5):
    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), threads=threads, seed=seed,
                         tangential_damping=1.0)
    m = sim.add_material("sand", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.set_pair(m, m, friction=0.6, restitution=0.5)
    rng = np.random.default_rng(seed)
    ncol = 10
    k = np.arange(n)
    x = (k % ncol + 0.5) * 2.5e-3 + rng.uniform(-1e-4, 1e-4, n)
    y = (k // ncol + 0.5) * 2.5e-3 + rng.uniform(-1e-4, 1e-4, n)
    r = rng.uniform(0.42e-3, 1.19e-3, n)
    sim.add_balls(x, y, r, material=m)
    W = ncol * 2.5e-3
    sim.add_polyline([(0.0, 0.1), (0.0, 0.0), (W, 0.0), (W, 0.1)], material=m)
    return sim


def _state(sim):
    s = sim.snapshot()
    return np.concatenate([s.x, s.y, s.vx, s.vy, s.omega, s.theta])


def test_same_inputs_give_bit_identical_results():
    a, b = _bed(), _bed()
    a.run(steps=8000)
    b.run(steps=8000, check_every=700)     # block size must not matter
    assert np.array_equal(_state(a), _state(b))
    assert a.snapshot().contact_i.size > 3 and a.rebuild_count() > 10


def test_checkpoint_resume_is_bit_identical(tmp_path):
    a = _bed()
    a.run(steps=4000)
    b = _bed()
    b.run(steps=1500)
    p = tmp_path / "state.npz"
    b.save_checkpoint(p)
    c = dem.Simulation.load_checkpoint(p)
    c.run(steps=2500)
    assert c.step == a.step == 4000
    assert np.array_equal(_state(a), _state(c))
    sa, sc = a.snapshot(), c.snapshot()
    assert np.array_equal(sa.contact_fs, sc.contact_fs)


def test_instability_names_step_and_cause():
    sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0), dt=1e-3)
    m = sim.add_material("g", density=2650.0, kn=1e6, ks=1e6)
    sim.add_balls([0.0, 2.1e-3], [0.0, 0.0], [1e-3, 1e-3], material=m, vx=[1.0, -1.0])
    with pytest.raises(dem.InstabilityError, match=r"step \d+: overlap .* time step") as exc:
        sim.run(steps=100)
    assert exc.value.cause == "overlap" and exc.value.step >= 1


def test_settled_column_carries_its_weight_to_the_floor():
    # frictionless side walls cannot carry vertical load, so at rest the floor carries the
    # whole weight sum(m) g (viscous damping e = 0.2 settles it)
    sim = dem.Simulation(contact="linear", gravity=(0.0, -9.81))
    m = sim.add_material("g", density=2650.0, kn=2e5, ks=2e5)
    side = sim.add_material("side", density=2650.0, kn=2e5, ks=2e5)
    sim.set_pair(m, m, friction=0.5, restitution=0.2)
    sim.set_pair(m, side, friction=0.0, restitution=0.2)
    rng = np.random.default_rng(2)
    n = 30
    r = rng.uniform(0.8e-3, 1.2e-3, n)
    x = 1.3e-3 + (np.arange(n) % 3) * 2.45e-3 + rng.uniform(-1e-4, 1e-4, n)
    y = 1.25e-3 + (np.arange(n) // 3) * 2.45e-3
    sim.add_balls(x, y, r, material=m)
    floor = sim.add_wall((0.0, 0.0), (8e-3, 0.0), material=m)
    sim.add_wall((0.0, 0.0), (0.0, 0.2), material=side)
    sim.add_wall((8e-3, 0.0), (8e-3, 0.2), material=side)
    sim.run(steps=400_000, until=lambda s: s.kinetic_energy() < 1e-11, check_every=5000)
    weight = np.sum(2650.0 * 4 / 3 * math.pi * r**3) * 9.81
    assert sim.kinetic_energy() < 1e-10
    assert -sim.wall_forces()[floor][1] == pytest.approx(weight, rel=0.01)


def test_two_threads_match_one_thread_closely():
    a, b, c = _bed(threads=1), _bed(threads=2), _bed(threads=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # busy-machine warning
        for s in (a, b, c):
            s.run(steps=2000)
    assert np.array_equal(_state(b), _state(c))   # fixed chunks: deterministic
    assert np.allclose(_state(a)[: 2 * 80], _state(b)[: 2 * 80], atol=1e-9)


def test_snapshot_vtk_png_outputs(tmp_path):
    sim = _bed(n=30)
    tpl = np.array([[-5e-4, 0, 6e-4], [5e-4, 0, 6e-4]])
    sim.add_clumps([tpl], [0], [5e-3], [0.05], angle=[0.4], material=0)
    sim.run(steps=500)
    snap = sim.snapshot()
    assert snap.x.shape == (32,) and snap.clump[-1] == 0 and snap.clump_x.shape == (1,)
    p = tmp_path / "snap.npz"
    snap.to_npz(p)
    back = dem.Snapshot.from_npz(p)
    assert np.array_equal(back.x, snap.x) and back.step == 500
    files = dem.write_vtk(snap, tmp_path / "vtk" / "state")
    assert len(files) == 2 and all(open(f, "rb").read(5) == b"<?xml" for f in files)
    png = dem.render_png(snap, tmp_path / "state.png")
    assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_bad_input_is_named():
    sim = dem.Simulation()
    with pytest.raises(ValueError, match="shear_modulus"):
        sim.add_material("x", density=2650.0)
    m = sim.add_material("x", density=2650.0, shear_modulus=1e7)
    with pytest.raises(ValueError, match="r: radii"):
        sim.add_balls([0.0], [0.0], [-1.0], material=m)
    with pytest.raises(ValueError, match="steps, until"):
        sim.run()


def test_remove_balls_and_clumps_keeps_the_rest_running():
    sim = _bed(n=30)
    tpl = np.array([[-5e-4, 0, 6e-4], [5e-4, 0, 6e-4]])
    sim.add_clumps([tpl, tpl], [0, 1], [5e-3, 1.5e-2], [0.05, 0.05], material=0)
    sim.run(steps=2000)
    keep_r = sim.snapshot().r[[0, 2, 29]]
    assert sim.remove_balls([1, 3]) == 2
    assert sim.n_balls == 32 and sim.n_clumps == 2
    assert np.array_equal(sim.snapshot().r[[0, 1, 27]], keep_r)
    assert sim.remove_clumps([0]) == 1
    assert sim.n_balls == 30 and sim.n_clumps == 1
    assert np.array_equal(sim.clump_members(0), [28, 29])
    nb, nc = sim.remove_outside(-1.0, -1.0, 1.0, 0.04)   # only the clump is above 0.04 m
    assert (nb, nc) == (0, 1) and sim.n_balls == 28
    sim.run(steps=2000)
    assert np.all(np.isfinite(sim.snapshot().y))


def test_remove_outside_works_without_clumps():
    # plain disks only: the clump renumbering has no clumps to index (used to raise IndexError)
    sim = _bed(n=30)
    sim.add_balls([0.5], [0.01], [1e-3], material=0)   # one disk far to the right
    assert sim.remove_outside(-0.1, -0.1, 0.1, 0.1) == (1, 0)
    assert sim.n_balls == 30 and sim.n_clumps == 0
    sim.run(steps=200)
    assert np.all(np.isfinite(sim.snapshot().x))


def test_progress_bar_reports_simulated_time(capsys):
    sim = dem.Simulation(contact="linear", gravity=(0.0, -9.81), dt=1e-5)
    m = sim.add_material("g", density=2650.0, kn=1e5, ks=1e5)
    sim.add_balls([0.0], [0.0], [1e-3], material=m)
    sim.run(steps=3000, check_every=1000, progress=True)
    err = capsys.readouterr().err
    assert "3000/3000" in err and "t=0.03 s" in err and "steps/s" in err


def test_energy_blow_up_is_detected_when_overlap_check_is_off():
    # two touching balls, time step 3x the linear stability limit 2 sqrt(m*/k): the contact
    # oscillation grows exponentially; with the overlap check disabled the energy check (or
    # the NaN check) must stop the run
    sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0), max_overlap=1e9)
    m = sim.add_material("g", density=2650.0, kn=2e5, ks=2e5)
    sim.add_balls([0.0, 1.999e-3], [0.0, 0.0], [1e-3, 1e-3], material=m)
    mass = 2650.0 * 4 / 3 * math.pi * 1e-9
    sim.set_dt(3 * 2 * math.sqrt(mass / 2 / 1e5))
    with pytest.raises(dem.InstabilityError, match="step") as exc:
        sim.run(steps=100_000, check_every=10)
    assert exc.value.cause in ("energy", "nan")


def test_overlap_check_measures_a_clump_member_against_its_clump():
    # clump: a 1 mm disk at the origin and a 0.2 mm disk at x = 0.9 mm, buried in it
    # (0.9 + 0.2 = 1.1 mm, 0.1 mm beyond the big disk). A free 1 mm ball at x = 1.95 mm
    # overlaps the small member by 0.2 + 1.0 - (1.95 - 0.9) = 0.15 mm = 0.75 of its own
    # radius, but only 0.15 of the clump's largest member (1 mm): not an instability.
    def sim_with(ball_x):
        sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0), dt=1e-7)
        m = sim.add_material("g", density=2650.0, kn=1e3, ks=1e3)
        tpl = np.array([[0.0, 0.0, 1e-3], [0.9e-3, 0.0, 0.2e-3]])
        cen = dem.clump_mass_properties(tpl, 2650.0)[1]
        sim.add_clumps([tpl], [0], [cen[0]], [cen[1]], material=m)
        sim.add_balls([ball_x], [0.0], [1e-3], material=m)
        return sim

    sim_with(1.95e-3).run(steps=5)
    # the same overlap between two free 1 mm balls (0.75 of the radius) is still refused
    sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0), dt=1e-7)
    m = sim.add_material("g", density=2650.0, kn=1e3, ks=1e3)
    sim.add_balls([0.0, 1.25e-3], [0.0, 0.0], [1e-3, 1e-3], material=m)
    with pytest.raises(dem.InstabilityError, match="0.75 of the smaller body radius"):
        sim.run(steps=5)
