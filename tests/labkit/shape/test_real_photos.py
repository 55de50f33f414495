"""Issue 17: a real photograph that ships with scikit-image (``skimage.data.coins()``, 24
round coins, front lit, uneven light), where a property is known without drawing: a
coin's outline is close to a circle, so R reads near-round, and the same photo at 3x
agrees with the native one."""

import cv2
import numpy as np
import pytest
from scipy import ndimage

from labkit.shape.measure import measure_image, measure_mask
from labkit.shape.reference import coin_masks

skdata = pytest.importorskip("skimage.data")


@pytest.fixture(scope="module")
def masks():
    m = coin_masks()
    assert len(m) == 24
    return m


def test_clean_coin_masks_read_round_at_1x_and_3x(masks):
    R1, R3 = [], []
    for m in masks:
        R1.append(measure_mask(m, 2.5)[0].roundness)
        big = cv2.resize(m.astype(np.float32), None, fx=3, fy=3, interpolation=cv2.INTER_LINEAR)
        R3.append(measure_mask(big, 7.5)[0].roundness)
    # measured 0.946 and 0.934 (round 1: 0.925 and 0.930; before issue 17: 0.936 and 0.187)
    assert np.mean(R1) >= 0.9
    assert np.mean(R3) >= 0.9
    assert abs(np.mean(R1) - np.mean(R3)) <= 0.03


def _found_whole(res, masks, factor):
    n = 0
    for m in masks:
        cy, cx = ndimage.center_of_mass(m)
        r = np.sqrt(m.sum() / np.pi)
        hits = [g for g in res.grains
                if np.hypot(g.centroid_x_px / factor - cx, g.centroid_y_px / factor - cy) < 0.3 * r]
        n += len(hits) == 1 and abs(hits[0].equivalent_diameter_mm * 2.5 / 2 - r) < 0.15 * r
    return n


def test_coin_photo_at_1x_and_3x(masks):
    img = skdata.coins()
    R, whole = {}, {}
    for f in (1, 3):
        im = img if f == 1 else cv2.resize(img, None, fx=f, fy=f, interpolation=cv2.INTER_CUBIC)
        res = measure_image(im, 2.5 * f)
        whole[f] = _found_whole(res, masks, f)
        R[f] = np.mean([g.roundness for g in res.grains if g.sphericity > 0.8])
    # measured 24 of 24 whole at both sizes, R 0.90 and 0.88 (round 1: 0.82 and 0.86; before
    # issue 17: 16 whole at 1x; R 0.76 and 0.55 in the benchmark)
    assert whole[1] == 24 and whole[3] == 24
    assert R[1] >= 0.85 and R[3] >= 0.85
    assert abs(R[1] - R[3]) <= 0.03
