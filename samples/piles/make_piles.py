"""Regenerate the synthetic pile photos of this folder (run from the repository root):

    python samples/piles/make_piles.py

Each good photo's mean angle is the thesis's lab value for that sand and grading (Table 5.1,
shared/reference/repose_lab.csv), with the two flanks set apart by up to 1.8 deg; the
truth is written to truth.csv, the measurement inputs to manifest.csv. bad/ holds two
photos the command must refuse (two piles; too dark).
"""

from pathlib import Path

from labkit.repose.synth import write_photo_set

HERE = Path(__file__).resolve().parent

GOOD = [
    dict(image="sile_uniform.jpg", sand="Sile", grading="uniform", left_deg=31.6,
         right_deg=30.4, seed=101),
    dict(image="silivri_well.jpg", sand="Silivri", grading="well", left_deg=35.8,
         right_deg=34.2, seed=102),
    dict(image="crushed_uniform.jpg", sand="Crushed", grading="uniform", left_deg=36.0,
         right_deg=37.0, seed=103, scale_as="ref"),
    dict(image="meric_uniform.jpg", sand="Meric", grading="uniform", left_deg=36.9,
         right_deg=35.1, seed=104),
    dict(image="sakarya_well.jpg", sand="Sakarya", grading="well", left_deg=34.5,
         right_deg=34.5, seed=105, scale_as="ref"),
]
BAD = [
    dict(image="two_piles.jpg", sand="Sile", grading="uniform", left_deg=31.0, seed=201,
         kind="two_piles"),
    dict(image="dark.jpg", sand="Meric", grading="well", left_deg=35.0, seed=202,
         kind="dark"),
]

if __name__ == "__main__":
    write_photo_set(HERE, GOOD, jpeg_quality=88)
    write_photo_set(HERE / "bad", BAD, jpeg_quality=88)
