"""QA (independent renderer, not labkit.shape.synth): touching discs split by the watershed
keep R = 1. A disc's one corner is its whole round side, which reaches the cut at both
ends; it used to be excluded as a "cut corner", leaving no corner and R = NaN for discs of
60 px radius and more."""

import numpy as np
import pytest

from labkit.shape.measure import measure_image


def _disc_pair_photo(r1, r2, overlap_px, ss=4, seed=9):
    """Dark discs (gray 60) on a light background (200), centres on one row, touching with
    ``overlap_px``; each pixel's gray is its covered area fraction (ss x ss sub-samples)."""
    h, w = int(2 * max(r1, r2) + 60), int(2 * (r1 + r2) + 60)
    c1 = (30 + r1, h / 2)
    c2 = (30 + 2 * r1 + r2 - overlap_px, h / 2)
    off = (np.arange(ss) + 0.5) / ss - 0.5
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    cov = np.zeros((h, w))
    for oy in off:
        for ox in off:
            x, y = xx + ox, yy + oy
            inside = ((x - c1[0]) ** 2 + (y - c1[1]) ** 2 <= r1 * r1) | (
                (x - c2[0]) ** 2 + (y - c2[1]) ** 2 <= r2 * r2)
            cov += inside
    cov /= ss * ss
    img = 200 - 140 * cov + np.random.default_rng(seed).normal(0, 3, cov.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("r1,r2", [(60, 60), (80, 80), (60, 45)])
def test_split_discs_keep_roundness_one(r1, r2):
    res = measure_image(_disc_pair_photo(r1, r2, 1.0), 1.0)
    assert len(res.grains) == 2 and all(g.split for g in res.grains)
    # a disc: its corner circle is the disc itself, radius = r_inscribed, so R = 1 (Wadell);
    # the cut's own corners are still excluded
    assert [g.roundness for g in res.grains] == pytest.approx([1.0, 1.0], abs=0.01)
    assert all(g.corners_excluded >= 1 for g in res.grains)
    # sizes: equivalent diameters 2 r (the 1 px cut removes < 0.3 % of the area)
    assert sorted(g.equivalent_diameter_mm for g in res.grains) == pytest.approx(
        sorted([2.0 * r1, 2.0 * r2]), rel=0.01)
