"""Clump generation: a disc is one disk, fidelity grows with N, fidelity targets, bad input."""

import math

import numpy as np
import pytest

from labkit.clumps.disks import union_area_centroid
from labkit.clumps.generate import ClumpPacker, generate_clump, silhouette_iou
from labkit.errors import InputError
from labkit.shape.synth import grain_outline_for, rounded_ngon


def disc(r=2.5, n=360):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[r * np.cos(t) + 7.0, r * np.sin(t) - 3.0]


def two_disk_outline(n=400):
    """Boundary of the union of disks (0,0,1) and (1.2,0,0.8), traced along its arcs."""
    # circles meet where x = (1 + 1.44 - 0.64) / 2.4 = 0.75, y = +-sqrt(1 - 0.5625)
    ya = math.sqrt(1 - 0.75**2)
    a1 = math.atan2(ya, 0.75)               # on the big circle
    a2 = math.atan2(ya, 0.75 - 1.2)         # on the small circle
    t1 = np.linspace(a1, 2 * np.pi - a1, n // 2, endpoint=False)
    t2 = np.linspace(-a2, a2, n // 2, endpoint=False)
    big = np.c_[np.cos(t1), np.sin(t1)]
    small = np.c_[1.2 + 0.8 * np.cos(t2), 0.8 * np.sin(t2)]
    return np.vstack([big, small])


def test_disc_is_one_disk_of_unit_area_iou_one():
    c = generate_clump(disc(), n_balls=1)
    assert c.n_balls == 1
    assert c.iou > 0.995
    # unit area: r = 1/sqrt(pi) = 0.5642; centroid at the origin
    assert c.disks[0, 2] == pytest.approx(1 / math.sqrt(math.pi), rel=2e-3)
    assert np.abs(c.disks[0, :2]).max() < 1e-9
    # the scale maps the input (r = 2.5) onto the unit-area frame: 0.5642 / 2.5
    assert c.scale == pytest.approx(1 / math.sqrt(math.pi) / 2.5, rel=2e-3)


def test_union_of_two_disks_is_recovered_with_two():
    c = generate_clump(two_disk_outline(), n_balls=2)
    assert c.iou > 0.99
    # radii ratio 0.8 / 1.0 survives the normalisation
    r = np.sort(c.disks[:, 2])
    assert r[0] / r[1] == pytest.approx(0.8, rel=0.02)


@pytest.mark.parametrize("shape", ["rectangle", "hexagon", "angular"])
def test_fidelity_never_falls_and_improves_with_n(shape):
    outline = {"rectangle": grain_outline_for(0.3, 0.6).outline,
               "hexagon": rounded_ngon(6, 1.0, 0.15).outline,
               "angular": grain_outline_for(0.1, 0.45).outline}[shape]
    packer = ClumpPacker(outline)
    curve = packer.curve([1, 2, 4, 8, 16])
    ious = [iou for _, iou in curve]
    assert len(curve) == 5
    assert all(b >= a - 1e-9 for a, b in zip(ious, ious[1:], strict=False))
    # sixteen disks remove at least three quarters of what one disk misses
    assert 1 - ious[-1] < 0.25 * (1 - ious[0])
    assert ious[-1] > 0.97


def test_refinement_beats_greedy_inscribed_disks():
    # inscribed disks never leave the grain, so their IoU is coverage only; the fit moves the
    # boundary onto the outline
    packer = ClumpPacker(grain_outline_for(0.3, 0.6).outline)
    assert packer.fit(4, refine=True)[1] > packer.fit(4, refine=False)[1]


def test_reported_iou_matches_an_independent_raster():
    c = generate_clump(grain_outline_for(0.5, 0.7).outline, n_balls=4)
    assert silhouette_iou(c.outline, c.disks, px_per_unit=800.0) == pytest.approx(c.iou, abs=3e-3)
    area, cen = union_area_centroid(c.disks)
    assert area == pytest.approx(1.0, rel=1e-9)


def test_fidelity_target_picks_the_fewest_disks():
    outline = grain_outline_for(0.3, 0.6).outline
    c = generate_clump(outline, fidelity=0.95)
    assert c.iou >= 0.95
    n = c.n_balls
    assert n > 1
    assert ClumpPacker(outline).fit(n - 1)[1] < 0.95
    assert [k for k, _ in c.curve] == list(range(1, n + 1))


def test_bad_requests():
    with pytest.raises(InputError, match="too small for 400 disks"):
        generate_clump(disc(), n_balls=400)
    with pytest.raises(InputError, match="exactly one"):
        generate_clump(disc())
    with pytest.raises(InputError, match="not reached"):
        generate_clump(grain_outline_for(0.3, 0.6).outline, fidelity=0.999, max_balls=3)
    t = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    with pytest.raises(InputError, match="self-intersecting"):
        generate_clump(np.c_[np.sin(t), np.sin(t) * np.cos(t)], n_balls=2)


def test_same_outline_gives_the_same_clump():
    # skimage's medial_axis breaks ties between equally thin pixels in a random order; a
    # rounded hexagon has such ties: tie orders drawn with seeds 1-5 gave 2 different clumps
    from unittest import mock

    import skimage.morphology

    hexagon = rounded_ngon(6, 1.0, 0.15).outline
    orig = skimage.morphology.medial_axis
    seen = []

    def spy(image, **kw):
        seen.append(kw.get("rng"))
        return orig(image, **kw)

    with mock.patch("skimage.morphology.medial_axis", spy):
        a = generate_clump(hexagon, n_balls=4)
        b = generate_clump(hexagon, n_balls=4)
    assert seen and all(r is not None for r in seen)
    assert np.array_equal(a.disks, b.disks)
