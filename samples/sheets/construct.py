"""Construct the raw lab sheets of this folder from the thesis's published results.

The thesis publishes G_s per sand (Table 3.4) and describes its gradings (uniform: retained
between No. 16 and No. 40; mix: 250 g each of No. 10-16, No. 16-40 and No. 40-70, Sile 375 g
each of No. 16-40 and No. 40-70; 750 g samples, Sections 3.3, 5.2, 5.3), but not the raw
weights. This script makes raw weights that reproduce those results: it is how the sheets were
made, not lab data. Rerun (from the repository root) with::

    python samples/sheets/construct.py

Pycnometer: 500 mL flasks (calibrated volume and mass below), about 100 g of oven-dry sand
(Section 3.5), three trials per sand at 20-21 deg C, target G_20 = Table 3.4 value + small
offsets whose mean is zero; masses rounded to 0.01 g (the thesis's balance). Sieve sheets: the
thesis's stack (Table 3.2: No. 4, 10, 16, 40, 70, 100, 200, pan), 750 g per sample, each
fraction's mass with a few grams carried onto the neighbouring sieves (imperfect sieving) and
a sieving loss of a few tenths of a gram (under the thesis's 1 %).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from labkit.lab.gs import water_density

HERE = Path(__file__).resolve().parent
SEED = 20091  # recorded: same seed, same sheets
SANDS = {"Sile": 2.63, "Silivri": 2.69, "Crushed": 2.84, "Meric": 2.58, "Sakarya": 2.68}
STACK = ["No. 4", "No. 10", "No. 16", "No. 40", "No. 70", "No. 100", "No. 200", "pan"]
# (flask mass g, calibrated volume mL) of the three 500 mL flasks
FLASKS = [(171.32, 500.08), (168.95, 499.91), (170.41, 500.17)]
TEMPS = [20.0, 20.5, 21.0]
OFFSETS = [-0.004, 0.003, 0.001]

NOTE_GS = ("# CONSTRUCTED sample (samples/sheets/construct.py): raw pycnometer weights made so "
           "that G_s at 20 C reproduces thesis Table 3.4 to two decimals; not lab records.")
NOTE_SIEVE = ("# CONSTRUCTED sample (samples/sheets/construct.py): raw sieve weights made to "
              "match the thesis's {what}; not lab records.")


def pycnometer(rng):
    rows = []
    for sand, gs in SANDS.items():
        for i, ((mp, vol), t, off) in enumerate(zip(FLASKS, TEMPS, OFFSETS, strict=True)):
            ws = round(100.0 + rng.uniform(-0.3, 0.3), 2)
            rho_t = water_density(t) / 1000.0
            k = water_density(t) / water_density(20.0)
            wfw = round(mp + vol * rho_t, 2)
            gt = (gs + off) / k
            wfs = round(wfw + ws - ws / gt, 2)
            rows.append([sand, i + 1, f"{ws:.2f}", f"{wfw:.2f}", f"{wfs:.2f}", f"{t:.1f}"])
    with open(HERE / "pycnometer.csv", "w", newline="") as fh:
        fh.write(NOTE_GS + "\n")
        w = csv.writer(fh)
        w.writerow(["sample", "trial", "dry_soil_g", "flask_water_g", "flask_soil_water_g",
                    "temperature_c"])
        w.writerows(rows)


def _spill(rng, fractions, total=750.0):
    """Masses per stack position for nominal fractions {index of retaining sieve: grams}."""
    m = np.zeros(len(STACK))
    for idx, grams in fractions.items():
        up = round(rng.uniform(0.3, 1.5), 1)      # grains held one sieve too high
        down = round(rng.uniform(1.0, 3.0), 1)    # grains passing one sieve too low
        m[idx] += grams - up - down
        m[idx - 1] += up
        m[idx + 1] += down
    m[-2] += round(rng.uniform(0.1, 0.4), 1)      # dust onto No. 200
    m[-1] += round(rng.uniform(0.05, 0.3), 1)     # pan
    loss = round(rng.uniform(0.2, 1.2), 1)        # lost in handling
    m = np.round(m, 1)
    biggest = int(np.argmax(m))
    m[biggest] += (total - loss) - m.sum()        # the loss comes off the largest fraction
    return [round(float(x), 1) for x in m]


def sieve_sheet(name, what, plan, rng):
    with open(HERE / name, "w", newline="") as fh:
        fh.write(NOTE_SIEVE.format(what=what) + "\n")
        w = csv.writer(fh)
        w.writerow(["sample", "sieve", "retained_g", "initial_dry_mass_g"])
        for sand, fractions in plan.items():
            for sieve, m in zip(STACK, _spill(rng, fractions), strict=True):
                w.writerow([sand, sieve, f"{m:.1f}", "750.0"])


def main():
    rng = np.random.default_rng(SEED)
    pycnometer(rng)
    # index in STACK of the sieve that retains each fraction: No.16-40 -> No. 40 (3) etc.
    uniform = {s: {3: 750.0} for s in SANDS}
    mixed = {s: {2: 250.0, 3: 250.0, 4: 250.0} for s in SANDS}
    mixed["Sile"] = {3: 375.0, 4: 375.0}
    sieve_sheet("sieve_uniform.csv", "uniform samples (750 g retained between No. 16 and "
                "No. 40, Sections 3.3 and 5.2)", uniform, rng)
    sieve_sheet("sieve_mixed.csv", "mix of 250 g each of No. 10-16, No. 16-40 and No. 40-70 "
                "(Sile: 375 g each of No. 16-40 and No. 40-70), Section 5.3", mixed, rng)


if __name__ == "__main__":
    main()
