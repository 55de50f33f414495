"""Issue 17: the clean-up of a chosen colour-free mask
(:func:`labkit.repose.segment._drop_unlike`). Clutter joined to a pile at the sand's
brightness is dropped where it has another chroma or none of the sand's speckle; a bite out
of a flank that holds the specks is filled; a mask that follows the sand is left alone."""

import cv2
import numpy as np

from labkit.repose.baseline import Baseline
from labkit.repose.segment import _drop_unlike

H, W = 300, 520
PLATE = 250  # the plate's top edge row
APEX_COL, HEIGHT, SLOPE_DEG = 260, 150, 30.0
SAND, WALL = (70.0, 68.0, 66.0), (165.0, 165.0, 160.0)  # a black sand on a light wall


def _top(c):
    """Top row of the pile in column ``c`` (straight 30-degree flanks)."""
    h = HEIGHT - np.tan(np.radians(SLOPE_DEG)) * np.abs(np.asarray(c, float) - APEX_COL)
    return PLATE - np.clip(h, 0.0, None)


def _scene(clutter=None, sand_rgb=SAND, wall_rgb=WALL):
    """(rgb, raw luminance, above-plate mask, true sand mask, clutter mask)."""
    rng = np.random.default_rng(7)
    rows = np.arange(H, dtype=np.float32)[:, None]
    sand = (rows >= _top(np.arange(W))[None, :]) & (rows < PLATE)
    img = np.empty((H, W, 3), np.float32)
    img[:] = wall_rgb
    box = np.zeros((H, W), bool)
    if clutter is not None:
        colour, (r0, r1, c0, c1) = clutter
        box[r0:r1, c0:c1] = True
        img[box] = colour
    # the renderer's grain texture: a fine multiplicative speckle with dark and light grains
    tex = 1.0 + 0.1 * cv2.GaussianBlur(rng.standard_normal((H, W)).astype(np.float32),
                                       (0, 0), 0.8) / 0.33
    sp = rng.random((H, W))
    tex = np.where(sp < 0.04, 0.45, np.where(sp > 0.97, 1.25, tex))
    img[sand] = np.asarray(sand_rgb, np.float32) * tex[sand][:, None]
    img[rows[:, 0] >= PLATE] = (228.0, 228.0, 222.0)
    img = cv2.GaussianBlur(img, (0, 0), 0.7) + rng.normal(0, 2.5, img.shape).astype(
        np.float32)
    rgb = np.clip(np.round(img), 0, 255).astype(np.uint8)
    raw = rgb.astype(np.float32).mean(axis=2)
    above = np.broadcast_to(rows < PLATE - 0.5, (H, W)).copy()
    return rgb, raw, above, sand, box & ~sand & above


def _outline_error(mask, cols):
    """Median height (px) of a mask's top above the sand's, over ``cols``."""
    return float(np.median(_top(cols) - np.argmax(mask[:, cols], axis=0)))


BASE = Baseline(row0=float(PLATE), slope=0.0)
# a box straddling the lower right flank, columns 400-440 (the flank's top rows 181-204)
BOX = (170, 250, 400, 440)
COLS = np.arange(405, 436)


def test_smooth_box_as_dark_as_the_sand_is_dropped():
    # a colourless box of the sand's brightness: only its missing speckle tells it apart
    rgb, raw, above, sand, box = _scene(((70.0, 68.0, 66.0), BOX))
    mask = sand | box
    assert _outline_error(mask, COLS) >= 15.0  # the box's top stands 11-34 px above
    out, dropped = _drop_unlike(mask, rgb, raw, above, BASE)
    err = _outline_error(out, COLS)
    assert abs(err) <= 2.0, err
    assert dropped.sum() >= 0.8 * box.sum()
    # the sand itself stays: under 1 % of it dropped
    assert (dropped & sand).sum() <= 0.01 * sand.sum()


def test_maroon_box_as_dark_as_the_sand_is_dropped_on_its_chroma():
    rgb, raw, above, sand, box = _scene(((120.0, 30.0, 50.0), BOX))
    mask = sand | box
    out, _ = _drop_unlike(mask, rgb, raw, above, BASE)
    err = _outline_error(out, COLS)
    assert abs(err) <= 2.0, err


def test_bite_out_of_a_flank_that_holds_the_specks_is_filled():
    # a grey sand on a wall of its own brightness: only the specks tell the bite is sand
    rgb, raw, above, sand, _ = _scene(sand_rgb=(150.0,) * 3, wall_rgb=(150.0,) * 3)
    mask = sand.copy()
    cols = np.arange(120, 150)
    for c in cols:  # a notch 12 px deep, 30 columns wide
        mask[int(np.ceil(_top(c))):int(np.ceil(_top(c))) + 12, c] = False
    assert _outline_error(mask, cols) <= -10.0
    out, _ = _drop_unlike(mask, rgb, raw, above, BASE)
    err = _outline_error(out, cols)
    assert abs(err) <= 2.0, err


def test_mask_that_follows_the_sand_is_left_alone():
    rgb, raw, above, sand, _ = _scene()
    res = _drop_unlike(sand, rgb, raw, above, BASE)
    if res is not None:  # a few rim pixels may move, the outline does not
        assert (res[0] ^ sand).sum() <= 0.005 * sand.sum()
        for cols in (np.arange(60, 240), np.arange(280, 460)):
            assert abs(_outline_error(res[0], cols) - _outline_error(sand, cols)) <= 0.5
