"""Energy and momentum: conservation laws the integrator must respect."""

import numpy as np
import pytest

import dem


def _box(contact="hertz", friction=0.0, restitution=1.0, gravity=(0.0, -9.81), n=6):
    sim = dem.Simulation(contact=contact, gravity=gravity, seed=3)
    if contact == "hertz":
        m = sim.add_material("g", density=2650.0, shear_modulus=4e6, poisson=0.3)
    else:
        m = sim.add_material("g", density=2650.0, kn=2e4, ks=2e4)
    sim.set_pair(m, m, friction=friction, restitution=restitution)
    rng = np.random.default_rng(1)
    gx, gy = np.meshgrid(np.arange(n), np.arange(n))
    x = (gx.ravel() + 0.5) * 3e-3 + rng.uniform(-3e-4, 3e-4, n * n)
    y = (gy.ravel() + 0.5) * 3e-3 + rng.uniform(-3e-4, 3e-4, n * n)
    r = rng.uniform(0.8e-3, 1.2e-3, n * n)
    v = rng.normal(0.0, 0.2, (2, n * n))
    sim.add_balls(x, y, r, material=m, vx=v[0], vy=v[1])
    return sim, m


def test_energy_drift_without_damping_or_friction():
    sim, m = _box()
    L = 6 * 3e-3
    sim.add_polyline([(0, L), (0, 0), (L, 0), (L, L)], material=m)
    e0 = sim.kinetic_energy() + sim.potential_energy() + sim.strain_energy()
    sim.run(steps=10_000)
    e1 = sim.kinetic_energy() + sim.potential_energy() + sim.strain_energy()
    # balls fall and collide (elastic, frictionless): total energy drifts < 0.1 %
    assert sim.snapshot().contact_i.size > 0 or sim.rebuild_count() > 1
    assert abs(e1 - e0) / abs(e0) < 1e-3


def test_momentum_conserved_in_collisions():
    # no gravity, no walls, friction and damping on: contact forces are equal and opposite,
    # so total momentum and angular momentum (orbital + spin) stay constant to rounding
    sim, m = _box(friction=0.5, restitution=0.4, gravity=(0.0, 0.0))
    sim.set_pair(m, m, friction=0.5, restitution=0.4)

    def momenta(s):
        snap = s.snapshot()
        mass = 1.0 / s._b["inv_m"]
        inertia = 1.0 / s._b["inv_I"]
        p = np.array([np.sum(mass * snap.vx), np.sum(mass * snap.vy)])
        lz = np.sum(mass * (snap.x * snap.vy - snap.y * snap.vx) + inertia * snap.omega)
        return p, lz, np.sum(mass * np.hypot(snap.vx, snap.vy))

    p0, l0, scale = momenta(sim)
    sim.run(steps=5000)
    p1, l1, _ = momenta(sim)
    assert sim.rebuild_count() > 1
    assert np.all(np.abs(p1 - p0) < 1e-12 * scale)
    # angular momentum: leapfrog positions and velocities are half a step apart, so L is
    # conserved to O(dt) per contact event; require 1e-6 of the scale |r| m |v|
    assert abs(l1 - l0) < 1e-6 * scale * 0.02


def test_strain_energy_is_the_hertz_integral_over_the_snapshot_contacts():
    # a settled, frictional column against walls: the lean geometry the energy check uses
    # must give what the full contact list gives, 2/5 Fn_el ov + Fs^2 / (2 ks) per contact
    sim, m = _box(friction=0.5, restitution=0.3, n=5)
    L = 5 * 3e-3
    sim.add_polyline([(0, 2 * L), (0, 0), (L, 0), (L, 2 * L)], material=m)
    sim.run(steps=6_000)
    geo = sim._contact_geometry()
    assert geo["ov"].size > 10 and np.any(geo["j"] < 0)       # ball-ball and ball-wall
    kc, sc = sim._P[geo["ma"], geo["mb"], 0], sim._P[geo["ma"], geo["mb"], 1]
    a = np.sqrt(geo["reff"] * geo["ov"])
    by_hand = np.sum(0.4 * (4.0 / 3.0) * kc * a * geo["ov"] ** 2
                     + 0.5 * geo["fs"] ** 2 / (8.0 * sc * a))
    assert sim.strain_energy() == pytest.approx(by_hand, rel=1e-12)
    lean = sim._contact_geometry(full=False)
    assert sorted(lean) == ["fs", "ma", "mb", "ov", "reff"]
    for k in lean:
        assert np.array_equal(lean[k], geo[k])


def test_snapshot_without_contacts_has_the_same_state():
    sim, m = _box(friction=0.5, restitution=0.3, n=4)
    sim.add_polyline([(0, 0.03), (0, 0), (0.012, 0), (0.012, 0.03)], material=m)
    sim.run(steps=3_000)
    full, bare = sim.snapshot(), sim.snapshot(contacts=False)
    assert full.contact_i.size > 0 and bare.contact_i.size == 0 and bare.contact_fn.size == 0
    for f in ("x", "y", "r", "vx", "vy", "omega", "clump", "wall_p0"):
        assert np.array_equal(getattr(full, f), getattr(bare, f))
