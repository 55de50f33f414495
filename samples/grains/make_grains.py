"""Regenerate samples/grains: three synthetic grain photos with analytic R and S.

    python samples/grains/make_grains.py

photo_001.png  dark on light, uneven light, 5 grains (one cut by the border), one speck
photo_002.png  light on dark, 4 grains, two of them touching discs (watershed split)
photo_003.png  dark on light, 16 bit, 4 grains
Scale 120 px/mm (manifest.csv); truth.csv holds each grain's exact R and S.
"""

from pathlib import Path

import cv2
import pandas as pd

from labkit.fileio import write_csv
from labkit.shape.synth import disc, render_photo, rounded_ngon, rounded_rectangle, stadium

HERE = Path(__file__).resolve().parent
SHAPE = (560, 760)
PX_PER_MM = 120.0


def main():
    photos = {
        "photo_001.png": dict(
            grains=[rounded_rectangle(1.6, 1.0, 0.3), rounded_ngon(3, 1.0, 0.25),
                    rounded_ngon(6, 1.0, 0.5), stadium(1.7, 1.0), rounded_rectangle(1.2, 1, 0.6),
                    disc(0.12)],
            pos=[(150, 150), (420, 160), (640, 170), (220, 410), (-20, 420), (470, 420)],
            angles=[0.4, 1.1, 0.2, 2.3, 0.0, 0.0], opts=dict(light_gradient=0.35, seed=1)),
        "photo_002.png": dict(
            grains=[rounded_ngon(4, 1.0, 0.2), rounded_rectangle(2.0, 1.0, 0.45), disc(1.0),
                    disc(0.9)],
            pos=[(160, 160), (560, 210), (250, 410), (250 + 72 + 64.8 - 1.0, 410)],
            angles=[0.3, 2.0, 0, 0], opts=dict(dark_on_light=False, seed=2)),
        "photo_003.png": dict(
            grains=[rounded_ngon(5, 1.0, 0.35), rounded_rectangle(1.4, 1.0, 0.8),
                    rounded_ngon(3, 1.0, 0.6), stadium(1.3, 1.0)],
            pos=[(170, 170), (520, 180), (200, 410), (540, 410)],
            angles=[0.9, 0.5, 2.5, 1.4], opts=dict(bit_depth=16, seed=3)),
    }
    rows = []
    for name, spec in photos.items():
        grains = [g.scaled(72.0) for g in spec["grains"]]
        p = render_photo(grains, spec["pos"], SHAPE, angles=spec["angles"], noise=0.01,
                         **spec["opts"])
        cv2.imwrite(str(HERE / name), p.image)
        for t, g in zip(p.truth, grains, strict=True):
            rows.append({"image": name, **t, "speck": bool(g.inscribed_radius < 10)})
    write_csv(HERE / "truth.csv", pd.DataFrame(rows), float_format="%.6g")
    man = pd.DataFrame({"image": list(photos), "sample": "synthetic", "sand": "analytic",
                        "sieve_range": "", "px_per_mm": PX_PER_MM})
    write_csv(HERE / "manifest.csv", man)


if __name__ == "__main__":
    main()
