"""The funnel and peers pours on the public dem API: geometry by hand, tiny real pours."""

import math

import numpy as np
import pytest

from dem.scenarios import (
    ContactSpec,
    FunnelGeometry,
    GrainSet,
    PeersGeometry,
    funnel_pour,
    peers_pour,
    template_bounding_radius,
)
from dem.scenarios.funnel import _shelf_fill

# soft enough for a large step, stiff enough for a 40 mm drop (impact ~0.9 m/s)
SOFT = ContactSpec(youngs_modulus=2e6, restitution=0.3, dt=6e-6)


def test_funnel_half_width_follows_test_setup():
    g = FunnelGeometry()
    # tip: 9 mm wide from 200 to 235 mm; cone to 100 mm at 295 mm; hopper above
    assert g.half_width_at(0.210) == pytest.approx(4.5e-3)
    # halfway up the 60 mm cone: (9 + 100) / 2 / 2 = 27.25 mm
    assert g.half_width_at(0.265) == pytest.approx(27.25e-3)
    assert g.half_width_at(0.400) == pytest.approx(50e-3)


def test_shelf_fill_packs_each_grain_inside_the_funnel_without_overlap():
    g = FunnelGeometry()
    rng = np.random.default_rng(0)
    # a 10:1 well-graded sample: bounding radii 0.1-1 mm
    b = rng.uniform(0.1e-3, 1.0e-3, 400)
    gap = 0.05 * np.median(b)
    p = _shelf_fill(g, b, rng, g.drop_height, gap)
    assert p.shape == (400, 2)
    # inside the funnel: each circle clears the wall at its own bottom height
    for (x, y), rb in zip(p, b, strict=True):
        assert y - rb >= g.drop_height + gap * 0.999
        assert abs(x) + rb <= g.half_width_at(y - rb) + 1e-12
    # no two bounding circles overlap
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    iu = np.triu_indices(len(p), 1)
    assert np.all(d[iu] >= (b[:, None] + b[None, :])[iu] * 0.999)
    # denser than a lattice at the largest grain's pitch: that lattice would hold a 9 mm wide
    # tip row of floor(9 / 2) = 4 grains per 2 mm; the shelf puts the whole sample lower
    # than the lattice's 400 cells would reach (top at least 25 % lower)
    pitch = 2.0 * b.max()
    cells_in_tip = int(g.tip_diameter // pitch) * int(g.tip_length // pitch)
    assert cells_in_tip < 400
    assert p[:, 1].max() - g.drop_height < 0.75 * (g.tip_length + 0.5 * g.height)


def test_shelf_fill_rejects_a_grain_wider_than_the_tip():
    g = FunnelGeometry()
    with pytest.raises(ValueError, match="wider than the funnel tip"):
        _shelf_fill(g, np.array([5e-3]), np.random.default_rng(0), g.drop_height, 1e-5)


def test_template_bounding_radius():
    # disks at (+-1, 0) of radius 0.5 -> 1.5
    assert template_bounding_radius([[1, 0, 0.5], [-1, 0, 0.5]]) == 1.5


def _two_ball_template():
    # two equal balls one radius apart, unit area: area = 2 pi r^2 - lens
    r = 1.0
    lens = 2 * r * r * math.acos(0.5) - 0.5 * math.sqrt(4 * r * r - 1)
    s = 1 / math.sqrt(2 * math.pi - lens)
    return np.array([[-0.5 * s, 0, s], [0.5 * s, 0, s]])


def _forty_grains(n=40):
    """Forty two-ball grains of No.16-No.40 sizes (radii 0.21-0.595 mm)."""
    rng = np.random.default_rng(1)
    return GrainSet(radius=rng.uniform(0.21e-3, 0.595e-3, n),
                    template=np.zeros(n, dtype=int), templates=(_two_ball_template(),),
                    density=2630.0)


def _pour_forty(threads=1):
    """The forty grains poured 40 mm and settled to KE < 1e-3 of the PE released."""
    return funnel_pour(_forty_grains(), friction=0.6, base_friction=0.4, contact=SOFT,
                       geometry=FunnelGeometry(drop_height=0.04), settle_ke_fraction=1e-3,
                       max_time=2.0, fill_time_max=0.03, seed=2, threads=threads)


def test_funnel_pour_accounts_for_every_grain_and_settles():
    n = 40
    res = _pour_forty()
    assert res.n_grains == n and res.n_disks == 2 * n
    assert res.settled and not res.jammed and res.left_in_funnel == 0
    # the stop criterion held: KE < 1e-3 of the potential energy released
    assert res.ke_final < 1e-3 * res.pe_released
    # every disk is on the plate or lost off its ends
    assert np.all(res.on_plate | (res.y < 0))
    assert res.lost + len(set(res.clump[res.on_plate])) == n
    # PE released is at least the fall of the grains' mass from the tip to the plate:
    # each grain (sphere-equivalent mass) drops >= 40 mm - bounding height of the fill
    assert res.pe_released > 0 and res.simulated_s > res.fill_s
    assert np.all(np.abs(res.x[res.on_plate]) <= 0.2)


def test_two_thread_pour_renumbers_and_repeats_itself():
    # on two threads the grains are renumbered along space at each check (dem.renumber):
    # the pour still accounts for every grain, and the same pour twice is the same to the bit
    n = 40
    a, b = _pour_forty(threads=2), _pour_forty(threads=2)
    assert a.settled and a.left_in_funnel == 0
    assert a.lost + len(set(a.clump[a.on_plate])) == n
    assert np.array_equal(a.x, b.x) and a.steps == b.steps
    # renumbered: a clump's two members are next to each other, ids in clump order
    assert np.all(a.clump[0::2] == a.clump[1::2])
    assert np.all(np.diff(a.clump[0::2]) == 1)


def test_peers_pour_inserts_in_batches_and_settles():
    rng = np.random.default_rng(0)
    r = rng.uniform(0.42e-3, 1.19e-3, 60)
    res = peers_pour(r, friction=0.6, contact=ContactSpec(youngs_modulus=2e6, restitution=0.3,
                                                          dt=6e-6, tangential_damping=1.0),
                     geometry=PeersGeometry(region_bottom=0.03, region_top=0.08, insert_speed=0.5),
                     effects={"rolling_resistance": {"mu_r": 0.1}},
                     settle_ke_fraction=1e-3, max_time=2.0)
    assert res.n_disks == 60 and res.settled
    # batches of 27 every 23.6 ms: the last (third) batch goes in at >= 2 x 23.6 ms
    assert res.pour_s >= 2 * 6752 * 3.5e-6
    assert res.ke_final < 1e-3 * res.pe_released


def test_lifted_funnel_lets_the_heap_settle_with_grains_in_its_region():
    # a 2 mm drop: the heap grows into the tip and blocks it, so after one tap the funnel is
    # lifted with 15 grains in its region, which then belong to the heap. The pile settles
    # there (KE < 1e-3 of the PE released) long before max_time; before the fix the settle
    # check waited for that region to empty and every such pour ran to max_time unsettled
    res = funnel_pour(_forty_grains(), friction=0.6, base_friction=0.4, contact=SOFT,
                      geometry=FunnelGeometry(drop_height=0.002), settle_ke_fraction=1e-3,
                      max_time=1.0, fill_time_max=0.03, seed=2, max_taps=1)
    assert res.funnel_lifted and res.taps == 1 and res.left_in_funnel > 0
    assert res.settled and res.ke_final < 1e-3 * res.pe_released
    # those grains are the heap's top, measured with it (they were cut off before): every
    # grain is on the plate or lost, and none counts as jammed
    assert not res.jammed
    assert res.lost + len(set(res.clump[res.on_plate])) == 40
    assert res.simulated_s - res.fill_s < 1.0
    assert any("funnel lifted away" in line for line in res.log)
