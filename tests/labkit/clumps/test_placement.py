"""Balls replaced by clumps of equal mass, without initial overlaps beyond the tolerance."""

import math

import numpy as np
import pytest

from labkit.clumps.disks import normalise_disks
from labkit.clumps.placement import place_clumps
from labkit.errors import ComputationError


def two_ball_template():
    # two equal disks, centres 1 radius apart, normalised to unit silhouette area
    d, _, _ = normalise_disks([[-0.5, 0, 1.0], [0.5, 0, 1.0]])
    return d


def two_sphere_volume(r, dist):
    """Union of two equal spheres: 2 (4/3 pi r^3) - lens, lens = pi (4r + d)(2r - d)^2 / 12."""
    return 2 * 4 / 3 * math.pi * r**3 - math.pi * (4 * r + dist) * (2 * r - dist) ** 2 / 12


def grid(n, spacing, seed=0):
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n)))
    k = np.arange(n)
    r = rng.uniform(0.42e-3, 1.19e-3, n)  # the thesis's No.16-40 radii, m
    return (k % side) * spacing, (k // side) * spacing, r


def test_clump_volume_equals_ball_volume_analytically():
    t = two_ball_template()
    r_member, dist = t[0, 2], abs(t[1, 0] - t[0, 0])
    x, y, r = grid(9, 5e-3)
    p = place_clumps(x, y, r, [t], seed=0)
    for k in range(9):
        s = p.scale[k]
        # analytic volume of the scaled two-sphere union = the ball's 4/3 pi r^3
        v = two_sphere_volume(r_member * s, dist * s)
        assert v == pytest.approx(4 / 3 * math.pi * r[k] ** 3, rel=2e-3)


def test_disk_convention_matches_areas():
    t = two_ball_template()
    x, y, r = grid(4, 5e-3)
    p = place_clumps(x, y, r, [t], inertia="disk")
    # the template has unit area, so its area at scale s is s^2 = pi r^2
    np.testing.assert_allclose(p.scale**2, math.pi * r**2, rtol=1e-9)


def test_dem_mass_of_placed_clumps_equals_ball_mass():
    dem = pytest.importorskip("dem")
    t = two_ball_template()
    x, y, r = grid(16, 4e-3, seed=2)
    p = place_clumps(x, y, r, [t], seed=1)
    rho = 2650.0
    for k in range(16):
        world = t.copy()
        world[:, :2] *= p.scale[k]
        world[:, 2] *= p.scale[k]
        mass, _, _ = dem.clump_mass_properties(world, rho, inertia="sphere")
        assert mass == pytest.approx(rho * 4 / 3 * math.pi * r[k] ** 3, rel=2e-3)


def member_overlap(p):
    disks, owner = p.member_disks()
    dx = disks[:, None, 0] - disks[None, :, 0]
    dy = disks[:, None, 1] - disks[None, :, 1]
    depth = disks[:, None, 2] + disks[None, :, 2] - np.hypot(dx, dy)
    rel = depth / np.minimum(disks[:, None, 2], disks[None, :, 2])
    rel[owner[:, None] == owner[None, :]] = -np.inf
    return rel.max()


def test_dense_assembly_has_no_overlap_beyond_tolerance():
    # spacing 2.4 mm between centres with radii up to 1.19 mm: balls do not touch, but the
    # elongated clumps (half-length ~1.5 r) would if oriented at random
    t = two_ball_template()
    x, y, r = grid(100, 2.4e-3, seed=3)
    p = place_clumps(x, y, r, [t], seed=5, tolerance=0.02)
    assert p.n_overlapping == 0
    assert member_overlap(p) <= 0.02 + 1e-9
    assert p.max_overlap == pytest.approx(max(member_overlap(p), 0.0), abs=1e-9)


def test_impossible_packing_raises_or_reports():
    t = two_ball_template()
    x = np.array([0.0, 0.6e-3])  # centres closer than one radius
    r = np.array([1e-3, 1e-3])
    with pytest.raises(ComputationError, match="overlap"):
        place_clumps(x, [0, 0], r, [t])
    p = place_clumps(x, [0, 0], r, [t], on_overlap="report")
    assert p.n_overlapping == 1 and p.max_overlap > 0.05


def test_same_seed_same_placement_and_template_weights():
    a = two_ball_template()
    b, _, _ = normalise_disks([[0, 0, 1.0]])
    x, y, r = grid(400, 5e-3)
    p1 = place_clumps(x, y, r, [a, b], weights=[0.8, 0.2], seed=7)
    p2 = place_clumps(x, y, r, [a, b], weights=[0.8, 0.2], seed=7)
    np.testing.assert_array_equal(p1.angle, p2.angle)
    np.testing.assert_array_equal(p1.template_index, p2.template_index)
    share = np.mean(p1.template_index == 0)
    assert abs(share - 0.8) < 3 * math.sqrt(0.8 * 0.2 / 400)  # within 3 binomial sigmas


def test_dem_puts_members_where_placement_says():
    dem = pytest.importorskip("dem")
    t, _, _ = normalise_disks([[0, 0, 1.0], [1.1, 0.3, 0.6], [0.2, 0.9, 0.5]])
    x, y, r = grid(6, 5e-3)
    p = place_clumps(x, y, r, [t], seed=2)
    sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0))
    sand = sim.add_material("sand", density=2650.0, kn=1e5, ks=1e5)
    sim.add_clumps(material=sand, **p.add_clumps_kwargs())
    snap = sim.snapshot()
    mine, _ = p.member_disks()
    theirs = np.c_[snap.x, snap.y, snap.r]
    np.testing.assert_allclose(theirs, mine, atol=1e-12)
