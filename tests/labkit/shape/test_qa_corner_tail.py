"""QA (independent renderer, not labkit.shape.synth): a rounded rectangle's 90-degree
corner must be read as one corner circle. With light noise, the arc of a corner could end
early and its tail (where it eases into the straight side) came back as a fifth corner of
radius ~0.73 r_in, lifting R of a 2:1 rectangle with rc = b/2 from 0.50 to 0.545-0.586 in
one pose of eight at 60 px."""

import math

import numpy as np
import pytest

from labkit.shape.measure import measure_image


def _rounded_rectangle_photo(a, b, rc, angle, shift, seed, ss=4):
    """Dark rounded rectangle (half sides a, b, corner radius rc, px) on a light ground;
    gray = covered area fraction from ss x ss sub-samples of the signed-distance shape."""
    size = int(2 * math.hypot(a, b) + 40)
    cx, cy = size / 2 + shift[0], size / 2 + shift[1]
    off = (np.arange(ss) + 0.5) / ss - 0.5
    yy, xx = np.mgrid[0:size, 0:size].astype(float)
    c, s = math.cos(angle), math.sin(angle)
    cov = np.zeros((size, size))
    for oy in off:
        for ox in off:
            dx, dy = xx + ox - cx, yy + oy - cy
            u, v = np.abs(c * dx + s * dy) - (a - rc), np.abs(-s * dx + c * dy) - (b - rc)
            sd = np.hypot(np.maximum(u, 0), np.maximum(v, 0)) + np.minimum(
                np.maximum(u, v), 0) - rc
            cov += sd <= 0
    cov /= ss * ss
    img = 200 - 140 * cov + np.random.default_rng(seed).normal(0, 3, cov.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("k", range(8))
def test_rounded_rectangle_corners_are_whole(k):
    # half sides 2 b x b, corner radius b / 2, b = 60 px: r_in = b, so R = rc / b = 0.5
    # (four corners of radius b / 2), S = b / (hypot(a - rc, b - rc) + rc)
    # = 1 / (hypot(1.5, 0.5) + 0.5) = 0.4805
    b = 60.0
    img = _rounded_rectangle_photo(2 * b, b, 0.5 * b, 0.3 + 0.7 * k, (0.2 * k, -0.1 * k), k)
    g = measure_image(img, 1.0).grains[0]
    assert g.roundness == pytest.approx(0.5, abs=0.02)
    assert g.corners == 4
    assert g.sphericity == pytest.approx(1 / (math.hypot(1.5, 0.5) + 0.5), abs=0.004)
