"""New-user checks of the sieve analysis on soils the authors' samples do not cover
(gravels, silty and clayey sands, a gravel sheet without a No. 200 sieve), an XLSX sheet
with odd header capitalisation and mixed sieve designations. Expected values by hand."""

import math

import pandas as pd
import pytest

from labkit.errors import InputError
from labkit.lab import read_sieve_sheet, sieve_analysis


def _loglin(d_lo, p_lo, d_hi, p_hi, p):
    """Size at percent finer p between (d_lo, p_lo) and (d_hi, p_hi), log-linear."""
    return d_lo * (d_hi / d_lo) ** ((p - p_lo) / (p_hi - p_lo))


def test_well_graded_gravel_with_sand():
    # 5000 g: 2 in 0, 1 1/2 in 350, 1 in 600, 3/4 in 500, 3/8 in 900, No. 4 800, No. 10 600,
    # No. 40 600, No. 200 450, pan 195 (5 g lost).
    # percent finer: 100, 93, 81, 71, 53, 37, 25, 13, 4.
    r = sieve_analysis(["2 in", "1 1/2 in", "1 in", "3/4 in", "3/8 in", "No. 4", "No. 10",
                        "No. 40", "No. 200", "pan"],
                       [0, 350, 600, 500, 900, 800, 600, 600, 450, 195],
                       initial_dry_mass_g=5000.0)
    d10 = _loglin(0.075, 4.0, 0.425, 13.0, 10.0)   # 0.2384 mm
    d30 = _loglin(2.0, 25.0, 4.75, 37.0, 30.0)     # 2.868 mm
    d60 = _loglin(9.5, 53.0, 19.0, 71.0, 60.0)     # 12.44 mm
    assert (r.d10_mm, r.d30_mm, r.d60_mm) == pytest.approx((d10, d30, d60), rel=1e-9)
    # Cu = 12.44 / 0.2384 = 52.2 >= 4, Cc = 2.868^2 / (0.2384 * 12.44) = 2.77 in [1, 3]
    assert r.cu == pytest.approx(d60 / d10) and 1 <= r.cc <= 3
    # gravel 100 - 37 = 63 %, sand 37 - 4 = 33 % (>= 15 %: "with sand"), fines 4 % < 5 %
    assert (r.gravel_percent, r.sand_percent, r.fines_percent) == pytest.approx((63, 33, 4))
    assert r.uscs.symbol == "GW" and r.uscs.name == "Well-graded gravel with sand"
    # loss 5 / 5000 = 0.1 % <= 1 %
    assert r.sieving_loss_percent == pytest.approx(0.1) and r.accepted


@pytest.mark.parametrize("fines_type,symbol,name", [
    ("ML", "SM", "Silty sand"), ("CL", "SC", "Clayey sand"),
    ("CL-ML", "SC-SM", "Silty, clayey sand")])
def test_sands_with_more_than_12_percent_fines(fines_type, symbol, name):
    # 500 g: No. 4 0, No. 10 20, No. 40 150, No. 100 140, No. 200 90, pan 100:
    # percent finer 100, 96, 66, 38, 20 -> fines 20 % > 12 %, gravel 0 %
    r = sieve_analysis(["No. 4", "No. 10", "No. 40", "No. 100", "No. 200", "pan"],
                       [0, 20, 150, 140, 90, 100], initial_dry_mass_g=500.0,
                       fines_type=fines_type)
    assert r.fines_percent == pytest.approx(20.0) and r.gravel_percent == 0.0
    assert r.d10_mm is None and "below the finest sieve" in r.null_reasons["d10_mm"]
    assert r.uscs.symbol == symbol and r.uscs.name == name


def test_xlsx_with_odd_headers_and_mixed_designations(tmp_path):
    # the same grading as the hand example of test_lab_sieve_analysis, sieves written as
    # '4.75 mm', '#10', 'No.40', '75 um' and 'PAN', headers in mixed case
    df = pd.DataFrame({"Sample": ["Q"] * 5,
                       "SIEVE": ["4.75 mm", "#10", "No.40", "75 um", "PAN"],
                       "Retained_G": [0.0, 100.0, 150.0, 200.0, 50.0],
                       "Initial_Dry_Mass_G": [500.0] * 5})
    path = tmp_path / "odd.xlsx"
    df.to_excel(path, index=False)
    (t,) = read_sieve_sheet(path)
    r = sieve_analysis(t, fines_type="ML")
    # percent finer 100, 80, 50, 10 (see the hand example): D10 = 0.075, D50 = 0.425
    assert [row.percent_finer for row in r.rows] == [100.0, 80.0, 50.0, 10.0, None]
    assert r.d10_mm == 0.075 and r.d50_mm == 0.425
    assert r.uscs.symbol == "SP-SM"


def test_typo_in_a_sieve_row_names_the_row(tmp_path):
    p = tmp_path / "typo.csv"
    p.write_text("sample,sieve,retained_g,initial_dry_mass_g\n"
                 "A,No. 10,0,100\nA,No. 4O,50,100\nA,pan,50,100\n")
    with pytest.raises(InputError, match="unknown sieve designation 'No. 4O'") as e:
        read_sieve_sheet(p)
    assert e.value.row == 2 and e.value.field == "sieve"


def test_sample_without_initial_mass_uses_the_sum():
    # retained 0, 50, 40, 10 g = 100 g: percent finer 100, 50, 10 against the sum
    r = sieve_analysis(["No. 10", "No. 40", "No. 200", "pan"], [0, 50, 40, 10])
    assert [row.percent_finer for row in r.rows[:3]] == [100.0, 50.0, 10.0]
    assert r.mass_balance_percent is None and r.sieving_loss_percent is None
    assert any("no initial_dry_mass_g" in w for w in r.warnings)


def test_gravel_without_no_200_sieve_still_classified_when_fines_are_bounded():
    # 1000 g: 1 in 0, 3/4 in 400, 3/8 in 500, No. 4 80, No. 10 15, pan 5.
    # percent finer: 25 mm 100, 19 mm 60, 9.5 mm 10, 4.75 mm 2, 2.0 mm 0.5.
    # No No. 200: fines are not measured, but passing No. 200 <= passing No. 10 = 0.5 %,
    # so fines < 5 % (clean) whatever they are; gravel = 100 - 2 = 98 %, sand 1.5-2 %
    # (< 15 %: no "with sand"). D10 = 9.5 mm (10 % exactly), D60 = 19 mm,
    # D30 = 9.5 * 2 ** (20 / 50) = 12.535 mm; Cu = 19 / 9.5 = 2.0 < 4 -> poorly graded.
    r = sieve_analysis(["1 in", "3/4 in", "3/8 in", "No. 4", "No. 10", "pan"],
                       [0, 400, 500, 80, 15, 5], initial_dry_mass_g=1000.0)
    assert r.d10_mm == 9.5 and r.d60_mm == 19.0
    assert r.d30_mm == pytest.approx(9.5 * 2 ** 0.4, rel=1e-12)
    assert r.cu == pytest.approx(2.0)
    assert r.cc == pytest.approx((9.5 * 2 ** 0.4) ** 2 / (9.5 * 19.0))  # 0.8705
    assert r.fines_percent is None  # not measured: never invented
    assert r.uscs.symbol == "GP" and r.uscs.name == "Poorly graded gravel"
    assert any("0.5" in w and "No. 200" in w for w in r.warnings)


def test_bounded_fines_that_straddle_a_limit_stay_undecided():
    # finest sieve No. 100 (0.15 mm) with 8 % passing: fines anywhere in 0-8 % -> clean
    # (SP) or dual (SP-SM): not decided. 100 g: No. 10 0, No. 40 60, No. 100 32, pan 8.
    r = sieve_analysis(["No. 10", "No. 40", "No. 100", "pan"], [0, 60, 32, 8],
                       initial_dry_mass_g=100.0)
    assert r.uscs.symbol is None and r.fines_percent is None
    assert math.isclose(r.rows[2].percent_finer, 8.0)
