"""Issue 17: the speckle check of the texture outline's brightness snap
(:func:`labkit.repose.segment._snap_to_levels`). A strip of smooth wall as bright as the
sand, left between a flank and the edge of a dark box behind it, is not sand; on a plain
wall the check does nothing."""

import cv2
import numpy as np

from labkit.repose.segment import _snap_to_levels

H, W = 160, 240
BOX_BOTTOM = 60  # a dark box fills rows 20-60, all columns
STRIP_PX = 6  # the texture outline stands this far above the sand (not into the box)


def _flank_top(c):
    """Top row of the sand in column ``c``: a 22-degree flank, rising to the left."""
    return 40.0 + np.tan(np.radians(22.0)) * c


def _scene(box):
    rng = np.random.default_rng(4)
    rows = np.arange(H, dtype=np.float32)[:, None]
    top = _flank_top(np.arange(W, dtype=np.float32))[None, :]
    img = np.full((H, W), 150.0, np.float32)  # wall, as bright as the sand
    if box:
        img[20:BOX_BOTTOM, :] = 60.0
    tex = 1.0 + 0.2 * cv2.GaussianBlur(rng.standard_normal((H, W)).astype(np.float32),
                                       (0, 0), 0.7) / 0.38
    sp = rng.random((H, W))
    tex = np.where(sp < 0.04, 0.45, np.where(sp > 0.97, 1.25, tex))
    sand = rows >= top
    img = np.where(sand, 150.0 * tex, img).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), 0.7) + rng.normal(0, 2.5, img.shape).astype(
        np.float32)
    above = np.ones((H, W), bool)
    resid = np.abs(img - cv2.medianBlur(img, 3))
    lum = cv2.GaussianBlur(img, (0, 0), 1.5)
    mask = rows >= np.maximum(top - STRIP_PX, BOX_BOTTOM if box else 0)
    return mask, lum, above, resid


def _strip_error(mask):
    """Median height (px) of the outline above the sand, over the columns where the box's
    edge is 3-12 px above the sand (the strip 3-6 px wide; further right the ring outside
    the outline is all wall, as bright as the sand, and the texture outline stays)."""
    c = np.arange(W)
    top = _flank_top(c)
    sel = (top - BOX_BOTTOM >= 3) & (top - BOX_BOTTOM <= 12)
    return float(np.median(top[sel] - np.argmax(mask[:, sel], axis=0)))


def test_smooth_strip_between_a_flank_and_a_dark_box_is_dropped():
    mask, lum, above, resid = _scene(box=True)
    # the brightness alone keeps the strip (nearer the sand's level than the ring's, which
    # the box darkens) and grows the outline into the box's blurred edge: measured 7.5 px
    assert _strip_error(_snap_to_levels(mask, lum, above)) >= 5.0
    # with the speckle check 1.5 px: a smoothed step crosses a quarter of the way 0.67
    # sigma (1.3 px) outside the sand's edge
    err = _strip_error(_snap_to_levels(mask, lum, above, resid=resid))
    assert abs(err) <= 2.0, err


def test_plain_wall_outline_is_left_to_the_brightness():
    # a uniform ring (one background level): the speckle check does not act, whatever
    # the sand's speckle
    mask, lum, above, resid = _scene(box=False)
    a = _snap_to_levels(mask, lum, above)
    b = _snap_to_levels(mask, lum, above, resid=resid)
    assert np.array_equal(a, b)
