"""Issue 17, session 20: where the outline is a rounded polygon at order k (a low harmonic
far above the others) but fewer than k corners were found, the corners are sought again
with the departure halved (``corners.POLYGON_REFITS``), on a rim smooth against that
harmonic (``corners.POLYGON_CONTRAST``). Texture near a rim makes it wavy, widens the
tolerance and lets an arc grow round a smooth rounded hexagon's corners."""

import numpy as np

from labkit.shape.measure import measure_image
from labkit.shape.synth import random_photo


def _nearest(res, t):
    return min(res.grains, key=lambda g: np.hypot(g.centroid_x_px - t["x_px"],
                                                  g.centroid_y_px - t["y_px"]))


def test_a_textured_rounded_hexagon_keeps_its_corners():
    # the benchmark's textured photo (benchmarks/shape_real_photos.py, seed set 9500):
    # grain 6 is a rounded hexagon of R 0.660; it read 1.00 (two arcs of 1.02-1.03 r_in
    # within a 1.03 px tolerance), its order-6 power 632 medians; now six corners
    p = random_photo(9707, inscribed_px=70.0, shape=(1000, 1400), dark_on_light=False,
                     texture=0.2, highlights=8)
    t = next(t for t in p.truth if t["grain"] == 6)
    assert t["kind"] == "rounded_ngon" and abs(t["roundness"] - 0.660) < 0.001
    g = _nearest(measure_image(p.image, 10.0), t)
    assert g.corners >= 6
    assert abs(g.roundness - t["roundness"]) < 0.05
