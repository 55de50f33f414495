"""Pycnometer G_s: hand computations, water table, Table 3.4 from the shipped sheet."""

import csv
from pathlib import Path

import pytest

from labkit.errors import InputError
from labkit.lab import (
    PycnometerTrial,
    analyse_pycnometer_sheet,
    gs_at_test_temperature,
    particle_density,
    rules,
    specific_gravity,
    temperature_coefficient,
    water_density,
)

ROOT = Path(__file__).resolve().parents[3]
# Thesis Table 3.4 (also shared/reference/specific_gravity.csv).
TABLE_3_4 = {"Sile": 2.63, "Silivri": 2.69, "Crushed": 2.84, "Meric": 2.58, "Sakarya": 2.68}


def kell_1975(t):
    """Kell (1975) density of water, kg/m^3, written out independently of the data file."""
    num = (999.83952 + 16.945176 * t - 7.9870401e-3 * t ** 2 - 46.170461e-6 * t ** 3
           + 105.56302e-9 * t ** 4 - 280.54253e-12 * t ** 5)
    return num / (1.0 + 16.879850e-3 * t)


@pytest.mark.parametrize("t", [15.0, 17.3, 20.0, 22.45, 25.0, 30.0])
def test_water_table_is_kell_1975(t):
    # table rows rounded to 0.001 kg/m3; between rows linear (curvature < 1e-4 kg/m3 per 0.1 C)
    assert water_density(t) == pytest.approx(kell_1975(t), abs=1.5e-3)


@pytest.mark.parametrize("t, handbook", [(15.0, 999.10), (20.0, 998.20), (25.0, 997.05),
                                         (30.0, 995.65)])
def test_water_table_against_handbook(t, handbook):
    # CRC Handbook, density of water at 1 atm (kg/m3, to 0.01).
    assert water_density(t) == pytest.approx(handbook, abs=0.01)


def test_temperature_coefficient_25c():
    # K(25) = rho(25) / rho(20) = 997.045 / 998.204 = 0.99884 (ASTM D854 Table 2 gives 0.99884)
    assert temperature_coefficient(25.0) == pytest.approx(997.045 / 998.204, abs=2e-6)


def test_hand_example_with_temperature_correction():
    # W_s 100.00, W_fw 670.00, W_fs 732.50 at 25 C: displaced water 100 + 670 - 732.5 = 37.5 g,
    # G_25 = 100 / 37.5 = 2.66667; G_20 = K G_25 with K = rho(25)/rho(20).
    g_t = 100.0 / 37.5
    k = kell_1975(25.0) / kell_1975(20.0)
    assert gs_at_test_temperature(100.0, 670.0, 732.5) == pytest.approx(g_t)
    r = specific_gravity([PycnometerTrial("1", 100.0, 670.0, 732.5, 25.0),
                          PycnometerTrial("2", 100.0, 670.0, 732.5, 25.0)], sample="X")
    assert r.gs_20c == pytest.approx(g_t * k, abs=1e-5)        # 2.66357
    assert r.trials[0].gs_t == pytest.approx(g_t)
    assert r.spread_percent == 0.0 and r.accepted


def test_spread_rules_thesis_and_astm():
    # G_s 2.65 and 2.70 at 20 C: W_fs = W_fw + W_s (1 - 1/G).
    def trial(name, g):
        return PycnometerTrial(name, 100.0, 650.0, 650.0 + 100.0 * (1 - 1 / g), 20.0)

    # spread (2.70 - 2.65) / 2.675 = 1.87 % <= 2 % (thesis ok) but range 0.05 > 0.02 (ASTM).
    r = specific_gravity([trial("1", 2.65), trial("2", 2.70)])
    assert r.spread_percent == pytest.approx(100 * 0.05 / 2.675)
    assert r.checks["thesis_spread_2_percent"] is True
    assert r.checks["astm_d854_range"] is False and not r.accepted
    # Without the ASTM range the thesis rule alone accepts.
    assert specific_gravity([trial("1", 2.65), trial("2", 2.70)], range_limit=None).accepted
    # 2.60 and 2.70: 3.85 % > 2 %: rejected by the thesis rule too.
    r = specific_gravity([trial("1", 2.60), trial("2", 2.70)])
    assert r.checks["thesis_spread_2_percent"] is False
    assert rules.GS_SPREAD_LIMIT_PERCENT_THESIS == 2.0


def test_single_trial_is_not_accepted():
    r = specific_gravity([PycnometerTrial("1", 100.0, 650.0, 712.264, 20.0)])
    assert not r.accepted and r.checks["two_or_more_trials"] is False


@pytest.mark.parametrize("w_fs, fragment", [
    (760.0, "<= 0: the soil displaces no water"),   # 100 + 650 - 760 = -10 g
    (750.0, "<= 0: the soil displaces no water"),   # displaced 0 g
    (640.0, "expected 1 < G_s <= 6"),               # G = 100 / 110 = 0.91
    (740.0, "expected 1 < G_s <= 6"),               # G = 100 / 10 = 10
])
def test_non_physical_w_fs(w_fs, fragment):
    t = PycnometerTrial("1", 100.0, 650.0, w_fs, 20.0, source="p.csv", row=3)
    with pytest.raises(InputError) as info:
        specific_gravity([t])
    assert fragment in str(info.value)
    assert str(info.value).startswith("p.csv: row 3, column 'flask_soil_water_g':")


@pytest.mark.parametrize("temp", [14.9, 30.1, 4.0, 60.0])
def test_temperature_outside_table(temp):
    t = PycnometerTrial("1", 100.0, 650.0, 712.0, temp, source="p.csv", row=2)
    with pytest.raises(InputError, match=r"row 2, column 'temperature_c': temperature .* is "
                                         r"outside the water-density table \(15-30 deg C"):
        specific_gravity([t])


def test_shipped_sheet_reproduces_thesis_table_3_4():
    results = analyse_pycnometer_sheet(ROOT / "samples" / "sheets" / "pycnometer.csv")
    got = {r.sample: round(r.gs_20c, 2) for r in results}
    assert got == TABLE_3_4
    assert all(r.accepted and len(r.trials) == 3 for r in results)


def test_table_3_4_copy_matches_shared_reference():
    ref = ROOT.parent / "shared" / "reference" / "specific_gravity.csv"
    if not ref.exists():
        pytest.skip("shared reference folder not present (fresh checkout)")
    with open(ref) as fh:
        assert {r["sand"]: float(r["specific_gravity"]) for r in csv.DictReader(fh)} == TABLE_3_4


def test_particle_density_conversion():
    # rho_s = G_s rho_w(20 C) = 2.65 * 998.204 = 2645.24 kg/m3
    assert particle_density(2.65) == pytest.approx(2.65 * 998.204, abs=1e-3)
