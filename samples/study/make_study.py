"""Rebuild ``samples/study``: a small complete study of the thesis's five sands.

Everything here is **constructed** (the thesis publishes results, not raw records):

- ``sheets/<sand>_sieve.csv``: a sieve sheet per sand with a sample per grading (uniform
  No.16-40 and the thesis's mix of equal masses of No.10-16, No.16-40, No.40-70; Sile's mix
  is No.16-40 + No.40-70, sec. 5.3), 750 g samples (the repose test's mass), retained
  masses spread over the sieves inside each fraction, a little undersize and a sieving
  loss < 1 %;
- ``sheets/<sand>_pycnometer.csv``: three 500 mL pycnometer trials per sand at 20 C whose G_s
  (W_s / (W_s + W_fw - W_fs), ASTM D854) rounds to thesis Table 3.4;
- ``grains/<sand>/<range>/*.jpg``: synthetic grain photos (``labkit.shape.synth``), grains of
  analytically known R and S drawn around the thesis's means (Tables 4.1-4.3), 30 grains for
  No.16-40 and 12 for the other ranges; ``truth.csv`` beside them;
- ``piles/<sand>/*.jpg``: synthetic side-view pile photos (``labkit.repose.synth``) whose
  flank angles are the thesis's lab angles (Table 5.1) plus a small per-photo scatter;
  ``truth.csv`` beside them;
- ``repose_lab.csv``: the thesis's lab angles (Table 5.1), the measurement table;
- ``reference/``: the thesis's published tables, shown beside ours in the report.

Run ``python samples/study/make_study.py`` (about a minute); the output is deterministic.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import shutil
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SEED = 20261213

SANDS = ("Sile", "Silivri", "Crushed", "Meric", "Sakarya")

#: Thesis Table 3.4.
GS = {"Sile": 2.63, "Silivri": 2.69, "Crushed": 2.84, "Meric": 2.58, "Sakarya": 2.68}

#: Thesis Tables 4.1-4.3: (roundness, sphericity) means per sand and sieve range.
SHAPE = {
    ("Silivri", "No.10-No.16"): (0.58, 0.72), ("Crushed", "No.10-No.16"): (0.39, 0.71),
    ("Meric", "No.10-No.16"): (0.53, 0.75), ("Sakarya", "No.10-No.16"): (0.51, 0.71),
    ("Sile", "No.16-No.40"): (0.46, 0.65), ("Silivri", "No.16-No.40"): (0.41, 0.76),
    ("Crushed", "No.16-No.40"): (0.39, 0.62), ("Meric", "No.16-No.40"): (0.54, 0.78),
    ("Sakarya", "No.16-No.40"): (0.58, 0.76), ("Sile", "No.40-No.70"): (0.54, 0.69),
    ("Silivri", "No.40-No.70"): (0.43, 0.70), ("Crushed", "No.40-No.70"): (0.43, 0.68),
    ("Meric", "No.40-No.70"): (0.41, 0.69), ("Sakarya", "No.40-No.70"): (0.45, 0.76),
}

#: Thesis Table 5.1: lab angle of repose, degrees.
REPOSE = {("Sile", "uniform"): 31.0, ("Silivri", "uniform"): 31.5,
          ("Crushed", "uniform"): 36.5, ("Meric", "uniform"): 36.0,
          ("Sakarya", "uniform"): 34.5, ("Sile", "well"): 32.0, ("Silivri", "well"): 35.0,
          ("Crushed", "well"): 36.5, ("Meric", "well"): 35.0, ("Sakarya", "well"): 34.5}

#: Photo scale per sieve range (a stereomicroscope zooms per range), pixels per mm, chosen so
#: that grains have an inscribed radius of about 30 px.
PX_PER_MM = {"No.10-No.16": 50.0, "No.16-No.40": 100.0, "No.40-No.70": 250.0}
#: Mean grain size of each range (mm): the geometric mean of the bounding openings.
RANGE_MM = {"No.10-No.16": (2.00, 1.18), "No.16-No.40": (1.18, 0.425),
            "No.40-No.70": (0.425, 0.212)}

#: The sieve stack of the constructed sheets (designation, opening mm), coarsest first.
STACK = [("No. 8", 2.36), ("No. 10", 2.00), ("No. 14", 1.40), ("No. 16", 1.18),
         ("No. 20", 0.85), ("No. 30", 0.60), ("No. 40", 0.425), ("No. 50", 0.30),
         ("No. 60", 0.25), ("No. 70", 0.212), ("No. 100", 0.15), ("No. 200", 0.075)]

#: Pile photos: width, height (px) and scale (the plate's 360 mm span fills the width).
PILE_SIZE = (900, 600)
PILE_PX_PER_MM = 2.5

REFERENCE_FILES = ("specific_gravity.csv", "shape_parameters.csv", "repose_lab.csv",
                   "repose_pfc2d_clumps.csv", "calibrated_friction_pfc2d.csv",
                   "clumps_thesis.csv")


# ----------------------------------------------------------------------------- sheets
def _fraction_split(rng, coarse_mm, fine_mm, mass):
    """Spread ``mass`` (g) of a fraction passing ``coarse_mm`` and retained on ``fine_mm``
    over the stack's sieves inside it (uneven, as sieving gives)."""
    inside = [i for i, (_, o) in enumerate(STACK) if fine_mm - 1e-9 <= o < coarse_mm - 1e-9]
    w = rng.uniform(0.7, 1.3, len(inside))
    w /= w.sum()
    return {i: mass * wi for i, wi in zip(inside, w, strict=True)}


def sieve_rows(rng, sand, grading):
    """Rows of one 750 g sample: (sample, sieve, retained_g, initial_dry_mass_g)."""
    if grading == "uniform":
        parts = [((1.18, 0.425), 750.0)]
    elif sand == "Sile":
        parts = [((1.18, 0.425), 375.0), ((0.425, 0.212), 375.0)]
    else:
        parts = [((2.00, 1.18), 250.0), ((1.18, 0.425), 250.0), ((0.425, 0.212), 250.0)]
    retained = np.zeros(len(STACK) + 1)  # + pan
    for (c, f), m in parts:
        # 0.6 % of each fraction is undersize that stayed in it (lands one sieve finer, or
        # in the pan below No. 200), as imperfect separation leaves
        under = 0.006 * m
        for i, v in _fraction_split(rng, c, f, m - under).items():
            retained[i] += v
        finer = [i for i, (_, o) in enumerate(STACK) if o < f - 1e-9]
        retained[finer[0] if finer else len(STACK)] += under
    retained[len(STACK)] += 0.4  # a little dust in the pan
    initial = 750.0
    loss = rng.uniform(0.1, 0.6) / 100 * initial  # sieving loss well inside the 1 % rule
    retained *= (initial - loss) / retained.sum()
    name = f"{sand} {grading}"
    rows = [(name, d, f"{r:.1f}", f"{initial:.1f}")
            for (d, _), r in zip(STACK, retained[:-1], strict=True)]
    rows.append((name, "pan", f"{retained[-1]:.1f}", f"{initial:.1f}"))
    return rows


def write_sieve_sheet(path, rng, sand):
    buf = io.StringIO()
    buf.write("# Constructed sieve sheet (samples/study): 750 g samples of the thesis's gradings\n"
              "# (uniform No.16-40; mix of equal masses of No.10-16, No.16-40, No.40-70, Sile:\n"
              "# No.16-40 + No.40-70). Raw masses are constructed, not lab records.\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["sample", "sieve", "retained_g", "initial_dry_mass_g"])
    for grading in ("uniform", "well"):
        w.writerows(sieve_rows(rng, sand, grading))
    path.write_text(buf.getvalue())


def write_pycnometer_sheet(path, rng, sand):
    """Three trials per sand at 20 C (K = 1): W_fs = W_s + W_fw - W_s / G_trial."""
    buf = io.StringIO()
    buf.write("# Constructed pycnometer sheet (samples/study): 500 mL flasks, 100 g oven-dry\n"
              "# sand at 20 C; weights constructed so that G_s reproduces thesis Table 3.4.\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["sample", "trial", "dry_soil_g", "flask_water_g", "flask_soil_water_g",
                "temperature_c"])
    g = GS[sand]
    # trial scatter +-0.2 %, mean exactly g (within the 2 % rule)
    dev = np.array([-0.002, 0.0007, 0.0013]) * g
    for k, dg in enumerate(rng.permutation(dev), 1):
        ws = round(100.0 + rng.uniform(-0.3, 0.3), 2)
        wfw = round(655.0 + rng.uniform(-2, 2), 2)
        wfs = round(ws + wfw - ws / (g + dg), 2)
        w.writerow([sand, k, f"{ws:.2f}", f"{wfw:.2f}", f"{wfs:.2f}", "20.0"])
    path.write_text(buf.getvalue())


# ----------------------------------------------------------------------------- grains
def write_grain_photos(folder, rng, sand, rng_name, n_grains, shape=(450, 700)):
    """Photos of 6 grains each (2 x 3 grid) with R, S drawn around the thesis's mean."""
    import cv2

    from labkit.shape import synth

    mean_r, mean_s = SHAPE[(sand, rng_name)]
    folder.mkdir(parents=True, exist_ok=True)
    truth = []
    n_photos = math.ceil(n_grains / 6)
    for p in range(n_photos):
        k = min(6, n_grains - 6 * p)
        grains, pos = [], []
        for i in range(k):
            R = float(np.clip(rng.normal(mean_r, 0.07), 0.15, 0.95))
            S = float(np.clip(rng.normal(mean_s, 0.05), 0.45, 0.95))
            r_in = float(rng.uniform(26, 34))
            grains.append(synth.grain_outline_for(R, S, inscribed_radius=r_in))
            pos.append((120 + 230 * (i % 3) + rng.uniform(-12, 12),
                        115 + 220 * (i // 3) + rng.uniform(-12, 12)))
        photo = synth.render_photo(grains, pos, shape=shape,
                                   angles=rng.uniform(0, 2 * np.pi, k), blur_px=1.0,
                                   noise=0.01, light_gradient=0.2,
                                   seed=int(rng.integers(2**31)))
        name = f"{sand}_{rng_name.replace('.', '')}_{p + 1:02d}.jpg"
        cv2.imwrite(str(folder / name), photo.image, [cv2.IMWRITE_JPEG_QUALITY, 92])
        for t in photo.truth:
            truth.append({"image": name, "grain": t["grain"],
                          "roundness": round(t["roundness"], 4),
                          "sphericity": round(t["sphericity"], 4),
                          "inscribed_radius_px": round(t["inscribed_radius_px"], 2)})
    with open(folder.parent / f"truth_{rng_name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(truth[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(truth)


# ----------------------------------------------------------------------------- piles
def write_pile_photos(folder, rng, sand, photos_per_grading=2):
    """Side-view pile photos whose flanks are the lab angle plus a small scatter."""
    import cv2

    from labkit.repose import synth as pile_synth

    folder.mkdir(parents=True, exist_ok=True)
    truth = []
    for grading in ("uniform", "well"):
        for k in range(photos_per_grading):
            mean = REPOSE[(sand, grading)]
            left = mean + float(rng.normal(0, 0.6))
            right = 2 * mean - left + float(rng.normal(0, 0.3))
            look = sand if sand in pile_synth.SAND_RGB else "Silivri"
            img, _ = pile_synth.pile_photo(left, right, sand=look, size=PILE_SIZE,
                                           px_per_mm=PILE_PX_PER_MM,
                                           seed=int(rng.integers(2**31)))
            name = f"{sand}_{grading}_{k + 1}.jpg"
            img = img[..., ::-1]  # RGB -> BGR for OpenCV
            cv2.imwrite(str(folder / name), img, [cv2.IMWRITE_JPEG_QUALITY, 90])
            truth.append({"image": name, "grading": grading, "left_deg": round(left, 3),
                          "right_deg": round(right, 3)})
    with open(folder / "truth.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(truth[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(truth)
    return [t["image"] for t in truth]


# ----------------------------------------------------------------------------- study file
def study_toml(sands, ranges_of, with_piles=True, name="Five sands of the thesis "
               "(constructed data)", templates=3) -> str:
    lines = ["# A small complete study, constructed from the thesis's published values",
             "# (samples/study/make_study.py rebuilds it). Paths are relative to this file.",
             "[study]", f'name = "{name}"', "seed = 1", 'preset = "quick"',
             'reference = "reference"', "", "[measurements]", 'file = "repose_lab.csv"',
             "repeatability_deg = 0.5", "", "[model]", 'calibrate = "friction"',
             'per = "sand"', "bounds = [0.3, 1.0]", "balls_per_clump = 4",
             f"templates = {templates}",
             "# sieve openings as grain radii, as the thesis's model did (sec. 7.4)",
             'size_convention = "radius"',
             'candidates = ["rolling_resistance", "base_friction", "cohesion"]', ""]
    for sand in sands:
        photos = ", ".join(f'"{r}" = "grains/{sand}/{r}"' for r in ranges_of[sand])
        scales = ", ".join(f'"{r}" = {PX_PER_MM[r]}' for r in ranges_of[sand])
        lines += ["[[sand]]", f'name = "{sand}"', f'sieve_sheet = "sheets/{sand}_sieve.csv"',
                  f'sieve_samples = {{ uniform = "{sand} uniform", well = "{sand} well" }}',
                  f'gs_sheet = "sheets/{sand}_pycnometer.csv"', f'gs_sample = "{sand}"',
                  f"grain_photos = {{ {photos} }}", f"px_per_mm = {{ {scales} }}"]
        if with_piles:
            lines += [f'pile_photos = "piles/{sand}"', f"pile_px_per_mm = {PILE_PX_PER_MM}"]
        lines.append("")
    return "\n".join(lines)


def build(out: Path, sands=SANDS, grains_main=30, grains_other=12, piles=True,
          reference=None, piles_per_grading=2, templates=3) -> Path:
    """Write the study into ``out`` (emptied first) and return the study file's path.

    ``sands``, ``grains_main`` and ``grains_other`` let tests build a trimmed study.
    """
    rng = np.random.default_rng(SEED)
    if out.exists():
        for sub in ("sheets", "grains", "piles", "reference"):
            shutil.rmtree(out / sub, ignore_errors=True)
    (out / "sheets").mkdir(parents=True, exist_ok=True)
    for k, sand in enumerate(SANDS):
        if sand in sands:
            # one sheet per sand and test, as a lab files them: a bad sheet fails its sand only
            write_sieve_sheet(out / "sheets" / f"{sand}_sieve.csv",
                              np.random.default_rng(SEED + 10 + k), sand)
            write_pycnometer_sheet(out / "sheets" / f"{sand}_pycnometer.csv",
                                   np.random.default_rng(SEED + 20 + k), sand)
    ranges_of = {}
    for sand in sands:
        ranges_of[sand] = [r for (s, r) in SHAPE if s == sand]
        for r in ranges_of[sand]:
            n = grains_main if r == "No.16-No.40" else grains_other
            if n:
                write_grain_photos(out / "grains" / sand / r, rng, sand, r, n)
        ranges_of[sand] = [r for r in ranges_of[sand]
                           if (grains_main if r == "No.16-No.40" else grains_other)]
        if piles:
            write_pile_photos(out / "piles" / sand, rng, sand, piles_per_grading)
    with open(out / "repose_lab.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["sand", "grading", "sieve_range", "repose_deg"])
        for (sand, grading), v in REPOSE.items():
            if sand in sands:
                rngtxt = "No.16-No.40" if grading == "uniform" else (
                    "No.16-No.70" if sand == "Sile" else "No.10-No.70")
                w.writerow([sand, grading, rngtxt, v])
    ref_src = Path(reference) if reference else None
    (out / "reference").mkdir(exist_ok=True)
    for f in REFERENCE_FILES:
        if ref_src is not None and (ref_src / f).is_file():
            shutil.copyfile(ref_src / f, out / "reference" / f)
    (out / "study.toml").write_text(study_toml(sands, ranges_of, with_piles=piles,
                                               templates=templates))
    return out / "study.toml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(HERE), help="folder to write (default: here)")
    ap.add_argument("--reference", default=str(HERE / "reference"),
                    help="folder of the thesis's reference CSVs to copy (default: keep ours)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    ref = Path(args.reference)
    keep = None
    if ref.resolve().is_relative_to(out.resolve()) and ref.is_dir():
        # rebuilding in place: keep the shipped reference copies
        keep = {f: (ref / f).read_bytes() for f in REFERENCE_FILES if (ref / f).is_file()}
    path = build(out, reference=None if keep is not None else ref)
    if keep:
        for f, data in keep.items():
            (out / "reference" / f).write_bytes(data)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
