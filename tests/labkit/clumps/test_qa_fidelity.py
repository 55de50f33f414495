"""QA: clump silhouettes are measured from an anti-aliased (coverage) raster, so the photo
code reads them at photo accuracy rather than with the boolean staircase's ~0.4 px bias."""

import math

import numpy as np
import pytest

from labkit.clumps.disks import coverage_disks
from labkit.clumps.fidelity import measure_clump, silhouette_mask


def test_single_disk_clump_is_exactly_a_disc():
    # a disc: r_in = r_circ = r, so S = 1; its whole outline is one corner of radius r_in,
    # so R = 1 (Wadell). The boolean raster gave S = 0.9968 (0.4 px / 100 px low).
    m = measure_clump([[0.3, -0.2, 0.5]])
    assert m.sphericity == pytest.approx(1.0, abs=0.003)
    assert m.roundness == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("d", [0.5, 1.2])
def test_two_equal_disks_sphericity_is_analytic(d):
    # two disks of radius r, centres d apart (d < 2r):
    # * no circle wider than r fits: the union's width across the axis is 2r, and each disk
    #   itself is inscribed, so r_in = r;
    # * the smallest enclosing circle is centred at the midpoint, radius d/2 + r;
    # so S = r / (r + d/2) = 2r / (2r + d): d = 0.5 -> 0.8, d = 1.2 -> 0.625.
    r = 1.0
    s_true = r / (r + d / 2)
    m = measure_clump([[0.0, 0.0, r], [d, 0.0, r]])
    assert m.sphericity == pytest.approx(s_true, abs=0.002)
    assert m.inscribed_radius_mm == pytest.approx(r, rel=0.002)
    assert m.circumscribed_radius_mm == pytest.approx(r + d / 2, rel=0.002)


def test_coverage_raster_integrates_to_union_area():
    # two unit disks 1 apart: area 2 pi - (2 pi / 3 - sqrt(3) / 2) (lens of half-angle 60 deg)
    area = 2 * math.pi - (2 * math.pi / 3 - math.sqrt(3) / 2)
    ppu = 40.0
    cov = coverage_disks([[0, 0, 1], [1, 0, 1]], ppu, (-1.5, -1.5), (120, 160))
    assert cov.min() >= 0 and cov.max() <= 1
    assert cov.sum() / ppu**2 == pytest.approx(area, rel=2e-4)
    mask, _ = silhouette_mask([[0, 0, 1]])
    assert np.issubdtype(mask.dtype, np.floating)
