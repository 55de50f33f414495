"""New-user checks of the photo measurement on photos unlike the project generator's:
grey, white and black sands (no hue to segment on), a plate darker than the background,
grey-scale, 12-bit TIFF and JPEG files. The photos come from the small renderer below,
written for these tests (not labkit.repose.synth): a straight-flanked pile with grain
roughness and texture on a plain background. Truth: the flank angles the renderer drew."""

import math

import cv2
import numpy as np
import pytest

from labkit.errors import InputError
from labkit.repose.baseline import find_plate_edges
from labkit.repose.pipeline import measure_photo, read_image, to_rgb8
from labkit.repose.segment import NoPileError


def render(left_deg, right_deg, *, size=(800, 540), sand=(205, 205, 200), bg=(55, 55, 60),
           plate=(160, 160, 160), table=(30, 30, 30), base_frac=0.6, seed=0, pile=True):
    """Pile on a plate (top edge at 72 % of the height, 7 % thick) above a table.

    The flanks are the lines ``v = h + u tan(left)`` and ``v = h - u tan(right)`` (u, v
    px from the apex column on the plate edge), ``h`` chosen so the footprint is
    ``base_frac`` of the width; grain roughness 0.3 grain (grain 0.4 % of the width),
    +-36 % texture and 3 % dark / light specks; blur 0.7 px, noise 2 grey levels.
    """
    rng = np.random.default_rng(seed)
    W, H = size
    plate_row = 0.72 * H
    tl, tr = math.tan(math.radians(left_deg)), math.tan(math.radians(right_deg))
    h = min(base_frac * W / (1 / tl + 1 / tr), 0.85 * plate_row)
    cols, rows = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    u, v = cols - W / 2, plate_row - rows
    grain = max(1.0, 0.004 * W)
    n = cv2.GaussianBlur(rng.standard_normal((1, 2 * W)).astype(np.float32), (0, 0), grain)[0]
    surf = np.minimum(h + u * tl, h - u * tr) + np.interp(u, np.arange(-W, W), 0.3 * grain
                                                          * n / n.std())
    cover = np.clip(surf - v + 0.5, 0, 1) * (v > -0.5) * float(pile)
    tex = 1 + 0.36 * cv2.GaussianBlur(rng.standard_normal((H, W)).astype(np.float32), (0, 0),
                                      max(grain / 2, 0.7))
    sp = rng.random((H, W))
    tex = np.where(sp < 0.03, 0.6, np.where(sp > 0.97, 1.2, tex))
    img = np.empty((H, W, 3))
    img[:] = bg
    img = img * (1 - cover[..., None]) + np.array(sand, float) * tex[..., None] * cover[..., None]
    pl = (np.clip(0.5 - v, 0, 1) * np.clip(v + 0.07 * H + 0.5, 0, 1))[..., None]
    img = img * (1 - pl) + np.array(plate, float) * pl
    tb = np.clip(-(v + 0.07 * H) + 0.5, 0, 1)[..., None]
    img = img * (1 - tb) + np.array(table, float) * tb
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.7) + rng.normal(0, 2, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


GREY = dict(sand=(205, 205, 200), bg=(55, 55, 60), plate=(160, 160, 160))
CASES = {
    # pale grey sand on a dark wall, the plate darker than the sand (the edge under the
    # pile is dark-below, beside it bright-below)
    "grey_on_dark": (GREY, 33.0, 29.0),
    "white_on_grey": (dict(sand=(235, 235, 232), bg=(120, 120, 125), plate=(200, 200, 200),
                           table=(60, 60, 60)), 38.0, 34.0),
    "black_on_light": (dict(sand=(70, 65, 60), bg=(215, 215, 210), plate=(240, 240, 240),
                            table=(100, 100, 100)), 25.0, 30.0),
    # yellow sand, but the plate darker than the wall and a light table: the strongest
    # bright-below edge is the plate's lower edge
    "yellow_dark_plate": (dict(sand=(198, 158, 102), bg=(170, 170, 175), plate=(60, 60, 60),
                               table=(200, 200, 200)), 36.0, 40.0),
    # the grey-scale version of a yellow sand on a grey wall (no colour at all)
    "yellow_greyscale": (dict(sand=(198, 158, 102), bg=(170, 170, 175),
                              plate=(228, 228, 222), table=(70, 72, 78)), 33.0, 29.0),
}


def _measured(name, seed):
    kw, left, right = CASES[name]
    img = render(left, right, seed=seed, **kw)
    if name == "yellow_greyscale":
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)  # (H, W) array
    m = measure_photo(img, source=name)
    return left, right, m


@pytest.fixture(scope="module")
def measured():
    return {(name, seed): _measured(name, seed) for name in CASES for seed in (5, 6)}


@pytest.fixture(scope="module")
def errors(measured):
    return {name: m for (name, seed), m in measured.items() if seed == 5}


def test_colourless_and_dark_plate_photos_within_targets(measured):
    err, mean_err = [], []
    for name, (left, right, m) in measured.items():
        e = (m.result.left_deg - left, m.result.right_deg - right)
        # one flank of 60-120 px height band carries +-1 px grain roughness: the colour
        # segmentation on such a photo is off by up to 0.8 deg too, hence 1.1 per flank
        assert max(abs(e[0]), abs(e[1])) <= 1.1, (name, e)
        err += e
        mean_err.append(m.result.mean_deg - 0.5 * (left + right))
    # the targets (mean |error| <= 0.3 deg, max <= 0.8 deg on the mean angle)
    assert np.abs(err).mean() <= 0.3
    assert np.abs(mean_err).max() <= 0.8


def test_fallback_named_in_the_result(errors):
    for name in ("grey_on_dark", "white_on_grey", "black_on_light", "yellow_greyscale"):
        assert errors[name][2].result.inputs["segmentation"] != "colour"
    # the colour segmentation still does the yellow sand, on the dark plate's top edge
    m = errors["yellow_dark_plate"][2]
    assert m.result.inputs["segmentation"] == "colour"
    # plate top edge at 0.72 * 540 = 388.8 rows, less the 0.5 px of pixel-centre offset
    assert m.baseline.row0 == pytest.approx(388.8 - 0.5, abs=1.0)


def test_colour_only_segmentation_still_rejects_grey_sand():
    img = render(33.0, 29.0, seed=5, **GREY)
    with pytest.raises(NoPileError, match="nothing sand-coloured"):
        measure_photo(img, segmentation="colour", source="grey.png")


def test_empty_plate_without_colour_is_no_pile():
    img = render(33.0, 29.0, seed=6, pile=False, **GREY)
    with pytest.raises(InputError, match="no pile found") as e:
        measure_photo(img, source="empty.png")
    assert str(e.value).startswith("empty.png: ")


def test_jpeg_and_12_bit_tiff_files(tmp_path):
    img = render(33.0, 29.0, seed=5, **GREY)
    cv2.imwrite(str(tmp_path / "a.jpg"), img[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 50])
    # 12-bit camera data in a 16-bit TIFF: x 16 (4095 is full scale, not 65535)
    cv2.imwrite(str(tmp_path / "b.tif"), img[..., ::-1].astype(np.uint16) * 16)
    back = read_image(tmp_path / "b.tif")
    # (v * 16) * 255 / 4095 = v * 0.99634: within 1 grey level of the 8-bit photo
    assert back.dtype == np.uint8 and np.abs(back.astype(int) - img).max() <= 1
    for f in ("a.jpg", "b.tif"):
        m = measure_photo(tmp_path / f)
        assert abs(m.result.left_deg - 33.0) <= 0.8 and abs(m.result.right_deg - 29.0) <= 0.8


def test_to_rgb8_scales_by_bit_depth():
    # 16-bit full range: 65535 -> 255, 32768 -> 32768 * 255 / 65535 = 127.50 -> 128
    a = np.array([[0, 32768, 65535]], np.uint16)
    assert to_rgb8(a)[0, :, 0].tolist() == [0, 128, 255]
    # 10-bit data (max 1023 -> 2**10 - 1): 512 * 255 / 1023 = 127.6 -> 128
    assert to_rgb8(np.array([[0, 512, 1023]], np.uint16))[0, :, 1].tolist() == [0, 128, 255]
    # float 0-1: 0.5 * 255 = 127.5 -> 128 (round half to even gives 128)
    assert to_rgb8(np.array([[0.0, 0.5, 1.0]]))[0, :, 2].tolist() == [0, 128, 255]


def test_plate_edges_of_either_sign_top_to_bottom():
    # dark wall (50) / grey plate (150) from row 100.5 / black table (20) from row 140.5
    lum = np.full((200, 300), 50.0)
    lum[101:] = 150.0
    lum[141:] = 20.0
    lum[100] = lum[140] = np.nan  # placeholder, set below as half-way pixels
    lum[100], lum[140] = 100.0, 85.0
    rows = [b.row_at(150.0) for b in find_plate_edges(lum)]
    # edges half-way between the pixel rows 100/101 and 140/141 (a 2-px ramp, centred on
    # rows 100 and 140)
    assert len(rows) == 2
    assert rows[0] == pytest.approx(100.0, abs=0.3) and rows[1] == pytest.approx(140.0, abs=0.3)
