"""The top of a colour-free pile mask re-read on the grain speckle (labkit.repose.rim)."""

import numpy as np
import pytest

from labkit.repose.rim import (
    STRIP_HALF_WIDTH_PX,
    cut_smooth_strips,
    smooth_strip_depths,
    speckle_llr,
)

H, W, TOP = 160, 240, 80


def _scene(seed, speck_rate=0.15, strip=(90, 150, 10)):
    """A flat "sand" below row TOP (sensor noise sd 1 plus specks of +-20 grey levels at
    ``speck_rate``), smooth wall above (noise only), and a mask that also holds a smooth
    strip ``depth`` rows deep over columns ``c0:c1`` (clutter joined to the flank)."""
    g = np.random.default_rng(seed)
    raw = 100.0 + g.normal(0.0, 1.0, (H, W))
    specks = g.random((H, W)) < speck_rate
    sand = np.zeros((H, W), bool)
    sand[TOP:] = True
    raw[sand & specks] += g.choice([-20.0, 20.0], size=int((sand & specks).sum()))
    mask = sand.copy()
    c0, c1, depth = strip
    mask[TOP - depth:TOP, c0:c1] = True
    return raw, mask


def _regions(mask):
    """(inner, ring, valid) as the segmentation hands them over: the mask eroded by 6 px,
    the 6 px ring outside it grown by 6, and every pixel countable (no plate here)."""
    import cv2

    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (13, 13))
    m8 = mask.astype(np.uint8)
    inner = cv2.erode(m8, disc) > 0
    grown = cv2.dilate(m8, disc)
    ring = (cv2.dilate(grown, disc) > 0) & (grown == 0)
    return inner, ring, np.ones_like(mask)


def _resid(raw):
    import cv2

    r = raw.astype(np.float32)
    d = np.abs(r - cv2.medianBlur(r, 3))
    return d


def _cut(raw, mask):
    # residual from a 3 x 3 median; specks above five times the ring's noise, as in
    # labkit.repose.segment._specks
    inner, ring, valid = _regions(mask)
    d = _resid(raw)
    dr = d[ring]
    specks = d > 5.0 * dr[dr <= np.percentile(dr, 75)].mean()
    return cut_smooth_strips(mask, d, specks, valid, inner, ring)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_smooth_strip_on_the_sand_is_cut_back_to_where_the_specks_begin(seed):
    raw, mask = _scene(seed)
    out = _cut(raw, mask)
    assert out is not None
    top = np.argmax(out, axis=0)
    # inside the strip, clear of its ends by a window, the top is back on the sand
    # (row 80) within 3 rows, where it was 10 rows above. The change point of the
    # evidence overshoots: below it the sand's rows add evidence at a small mean rate
    # (most of a sand row's 21 pixels are no specks), a random walk that can fall for a
    # row or three (seeds 0 and 2: 3 rows over ten columns)
    inner_cols = slice(90 + STRIP_HALF_WIDTH_PX, 150 - STRIP_HALF_WIDTH_PX)
    assert np.all(np.abs(top[inner_cols] - TOP) <= 3)
    assert np.median(top[inner_cols]) == TOP
    # away from the strip nothing moves
    assert np.all(top[:70] == TOP) and np.all(top[170:] == TOP)


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_a_correct_outline_is_left_alone(seed):
    raw, mask = _scene(seed, strip=(0, 0, 0))
    assert _cut(raw, mask) is None


def test_no_speckle_no_cut():
    # an out-of-focus photo: the sand is as smooth as the wall, so the speckle says
    # nothing and the strip (which the test cannot see) stays
    raw, mask = _scene(6, speck_rate=0.0)
    assert _cut(raw, mask) is None


def test_the_strip_depth_is_the_change_point_of_the_evidence():
    # a per-pixel ratio of -1 nat (background) over the top 7 rows, +1 (sand) below:
    # the evidence for "background" peaks at depth 7 with 7 rows x 21 columns = 147 nats
    mask = np.zeros((40, 60), bool)
    mask[10:] = True
    llr = np.where(np.arange(40)[:, None] < 17, -1.0, 1.0) * np.ones((1, 60))
    depth, strength = smooth_strip_depths(mask, llr, np.ones_like(mask))
    c = 30
    assert depth[c] == 7
    assert strength[c] == pytest.approx(7 * (2 * STRIP_HALF_WIDTH_PX + 1))


def test_speckle_llr_favours_the_sand_where_its_specks_are():
    raw, mask = _scene(7, strip=(0, 0, 0))
    inner, ring, _ = _regions(mask)
    d = _resid(raw)
    llr = speckle_llr(d, inner, ring)
    assert llr[inner].mean() > 0 > llr[ring].mean()
