"""Sieve analysis against hand computations (the arithmetic is written in each test)."""

import math
from pathlib import Path

import pytest

from labkit.errors import InputError
from labkit.lab import read_sieve_sheet, sieve_analysis
from labkit.lab.sieve import characteristic_size

SAMPLES = Path(__file__).resolve().parents[3] / "samples" / "sheets"


def test_hand_example_percent_finer_d_values_cu_cc():
    # 500 g: No. 4 0 g, No. 10 100 g, No. 40 150 g, No. 200 200 g, pan 50 g.
    # percent finer = 100 - cumulative: No. 4 100, No. 10 80, No. 40 50, No. 200 10.
    r = sieve_analysis(["No. 4", "No. 10", "No. 40", "No. 200", "pan"],
                       [0.0, 100.0, 150.0, 200.0, 50.0], initial_dry_mass_g=500.0,
                       fines_type="ML")
    assert [row.percent_finer for row in r.rows] == [100.0, 80.0, 50.0, 10.0, None]
    assert [row.percent_retained for row in r.rows] == [0.0, 20.0, 30.0, 40.0, 10.0]
    # D10 = 0.075 (10 % finer exactly at No. 200), D50 = 0.425 (No. 40).
    assert r.d10_mm == 0.075 and r.d50_mm == 0.425
    # D30 half-way (in percent) between 0.075 (10 %) and 0.425 (50 %): geometric mean.
    d30 = math.sqrt(0.075 * 0.425)                      # 0.17854 mm
    # D60 a third of the way (10/30) from 0.425 (50 %) to 2.0 (80 %) on log size.
    d60 = 0.425 * (2.0 / 0.425) ** (1 / 3)              # 0.71219 mm
    assert r.d30_mm == pytest.approx(d30, rel=1e-12)
    assert r.d60_mm == pytest.approx(d60, rel=1e-12)
    assert r.cu == pytest.approx(d60 / 0.075)           # 9.496
    assert r.cc == pytest.approx(d30 ** 2 / (0.075 * d60))  # 0.5968
    # fines 10 %, gravel 0 %, sand 90 %; Cc < 1 -> poorly graded; 5-12 % fines, ML -> SP-SM.
    assert (r.fines_percent, r.gravel_percent, r.sand_percent) == (10.0, 0.0, 90.0)
    assert r.uscs.symbol == "SP-SM" and r.uscs.name == "Poorly graded sand with silt"
    # retained + pan = 500 g = initial: no sieving loss.
    assert r.sieving_loss_percent == 0.0 and r.mass_balance_percent == 100.0 and r.accepted


def test_cu_exactly_six_through_the_whole_analysis_is_sw():
    # Percent finer: No. 4 100, No. 10 p_b, No. 16 50, No. 25 30, No. 60 10, No. 200 2.
    # D10 = 0.25 mm (No. 60 at 10 %). Choose p_b so that D60 = 1.5 mm between No. 16 (1.18)
    # and No. 10 (2.0): (60 - 50) / (p_b - 50) = ln(1.5/1.18) / ln(2.0/1.18).
    frac = math.log(1.5 / 1.18) / math.log(2.0 / 1.18)
    p_b = 50.0 + 10.0 / frac
    finer = [100.0, p_b, 50.0, 30.0, 10.0, 2.0]
    retained = [0.0] + [10.0 * (a - b) for a, b in zip(finer[:-1], finer[1:], strict=True)] + [20.0]
    sieves = ["No. 4", "No. 10", "No. 16", "No. 25", "No. 60", "No. 200", "pan"]
    r = sieve_analysis(sieves, retained, initial_dry_mass_g=1000.0)
    # Cu = 1.5 / 0.25 = 6; Cc = D30^2 / (D10 D60) = 0.71^2 / (0.25 * 1.5) = 1.344.
    assert r.cu == pytest.approx(6.0, rel=1e-12)
    assert r.cc == pytest.approx(0.71 ** 2 / 0.375, rel=1e-12)
    assert r.uscs.symbol == "SW"
    # 1 % more passing No. 10 moves D60 below 1.5 mm: Cu < 6, poorly graded.
    finer[1] = p_b + 1.0
    retained = [0.0] + [10.0 * (a - b) for a, b in zip(finer[:-1], finer[1:], strict=True)] + [20.0]
    r2 = sieve_analysis(sieves, retained, initial_dry_mass_g=1000.0)
    assert r2.cu < 6.0 and r2.uscs.symbol == "SP"


def test_thesis_mix_of_equal_masses_is_poorly_graded_not_well_graded():
    # 250 g each retained on No. 16, No. 40 and No. 70 (the No.10-16, 16-40, 40-70 fractions):
    # percent finer No. 10 100, No. 16 66.67, No. 40 33.33, No. 70 0.
    r = sieve_analysis(["No. 10", "No. 16", "No. 40", "No. 70", "pan"],
                       [0.0, 250.0, 250.0, 250.0, 0.0], initial_dry_mass_g=750.0)
    third = 100.0 / 3.0
    d10 = 0.212 * (0.425 / 0.212) ** (10 / third)            # 0.2612 mm
    d30 = 0.212 * (0.425 / 0.212) ** (30 / third)            # 0.3963 mm
    d60 = 0.425 * (1.18 / 0.425) ** ((60 - third) / third)   # 0.9616 mm
    assert r.d10_mm == pytest.approx(d10) and r.d60_mm == pytest.approx(d60)
    assert r.cu == pytest.approx(d60 / d10)                  # 3.68 < 6
    assert r.cc == pytest.approx(d30 ** 2 / (d10 * d60))     # 0.625 < 1
    assert r.uscs.symbol == "SP" and r.uscs.name == "Poorly graded sand"


def test_shipped_mixed_sheet_is_sp_for_every_sand():
    results = [sieve_analysis(t) for t in read_sieve_sheet(SAMPLES / "sieve_mixed.csv")]
    assert [r.sample for r in results] == ["Sile", "Silivri", "Crushed", "Meric", "Sakarya"]
    for r in results:
        assert r.uscs.symbol == "SP" and r.accepted
        assert r.cu < 6.0 and r.cc < 1.0
    # The three-fraction sands sit near the ideal mix of the test above (Cu 3.68, Cc 0.625).
    for r in results[1:]:
        assert r.cu == pytest.approx(3.68, abs=0.1) and r.cc == pytest.approx(0.625, abs=0.03)


def test_shipped_uniform_sheet_is_no16_to_no40():
    for r in sieve_analysis_all(SAMPLES / "sieve_uniform.csv"):
        # Nearly all between 0.425 and 1.18 mm: D10 and D60 between those openings.
        assert 0.425 < r.d10_mm < r.d60_mm < 1.18
        assert r.uscs.symbol == "SP" and r.fines_percent < 1.0
        assert r.sieving_loss_percent < 1.0


def sieve_analysis_all(path):
    return [sieve_analysis(t) for t in read_sieve_sheet(path)]


def test_sieving_loss_flagged_beyond_limit():
    # 500 g initial, 494 g recovered: loss 6 / 500 = 1.2 % > 1 % (thesis) but < 2 % (D6913).
    args = (["No. 10", "No. 40", "pan"], [100.0, 390.0, 4.0])
    r = sieve_analysis(*args, initial_dry_mass_g=500.0)
    assert r.sieving_loss_percent == pytest.approx(1.2)
    assert r.mass_balance_percent == pytest.approx(98.8)
    assert not r.accepted and r.checks == {"sieving_loss": False}
    assert any("exceeds the 1 % limit" in w for w in r.warnings)
    assert sieve_analysis(*args, initial_dry_mass_g=500.0,
                          sieving_loss_limit_percent=2.0).accepted


def test_washed_fines_count_as_fines_not_as_loss():
    # 500 g before washing, 470 g after (30 g washed through No. 200), sieved: No. 4 0,
    # No. 40 300, No. 200 166, pan 2 -> 468 g; sieving loss (470 - 468) / 500 = 0.4 %.
    # Fines = (500 - 466) / 500 = 6.8 % (pan 2 + washed 30 + lost 2).
    r = sieve_analysis(["No. 4", "No. 40", "No. 200", "pan"], [0.0, 300.0, 166.0, 2.0],
                       initial_dry_mass_g=500.0, washed_dry_mass_g=470.0)
    assert r.sieving_loss_percent == pytest.approx(0.4)
    assert r.wash_loss_percent == pytest.approx(6.0)
    assert r.fines_percent == pytest.approx(6.8)
    assert r.accepted


def test_without_initial_mass_uses_sum_and_skips_balance():
    # 40 + 60 = 100 g: percent finer at No. 40 = 100 - 40 - 60 = 0 (pan empty).
    r = sieve_analysis(["No. 16", "No. 40", "pan"], [40.0, 60.0, 0.0])
    assert r.reference_mass_g == 100.0
    assert [row.percent_finer for row in r.rows[:2]] == [60.0, 0.0]
    assert r.mass_balance_percent is None and r.checks == {"sieving_loss": None}
    assert r.accepted
    assert any("mass-balance check skipped" in w for w in r.warnings)


def test_d10_below_finest_sieve_is_null_with_reason():
    # No. 40 retains 80 of 100 g, 20 g pass to the pan: 20 % finer at the finest sieve.
    r = sieve_analysis(["No. 16", "No. 40", "pan"], [0.0, 80.0, 20.0], initial_dry_mass_g=100)
    assert r.d10_mm is None and r.cu is None and r.cc is None
    assert "below the finest sieve (0.425 mm, 20.0 % finer)" in r.null_reasons["d10_mm"]
    assert r.fines_percent is None and r.uscs.symbol is None
    d = r.to_dict()
    assert d["d10_mm"] is None and "d10_mm" in d["null_reasons"]


def test_d60_above_largest_sieve_is_null():
    # 50 % retained on the top sieve: D60 is coarser than 2 mm, unknown.
    assert characteristic_size([2.0, 0.425], [50.0, 0.0], 60)[0] is None


def test_to_dict_has_the_issue_keys():
    r = sieve_analysis(["No. 16", "No. 40", "pan"], [0.0, 99.0, 1.0], initial_dry_mass_g=100)
    keys = {"sample", "d10_mm", "d30_mm", "d50_mm", "d60_mm", "cu", "cc", "fines_percent",
            "uscs_symbol", "uscs_name", "mass_balance_percent", "warnings"}
    assert keys <= set(r.to_dict())


@pytest.mark.parametrize("sieves, retained, kwargs, fragment", [
    (["No. 40", "No. 16"], [1.0, 1.0], {}, "expected sieves coarsest first"),
    (["No. 16", "No. 16"], [1.0, 1.0], {}, "expected sieves coarsest first"),
    (["No. 16", "pan", "No. 40"], [1.0, 1.0, 1.0], {}, "pan last"),
    (["No. 16", "No. 40"], [1.0, -1.0], {}, "expected a mass >= 0"),
    (["No. 16", "No. 40"], [60.0, 50.0], {"initial_dry_mass_g": 100.0}, "above the dry mass"),
    (["No. 16"], [1.0, 2.0], {}, "1 sieves but 2 retained"),
])
def test_bad_arrays_raise_input_error(sieves, retained, kwargs, fragment):
    with pytest.raises(InputError, match=fragment):
        sieve_analysis(sieves, retained, **kwargs)


def test_gradation_contract_for_dem():
    r = sieve_analysis(["No. 16", "No. 40", "pan"], [0.0, 99.0, 1.0], initial_dry_mass_g=100)
    g = r.gradation
    assert g.sizes_mm == (1.18, 0.425) and g.percent_finer == (100.0, 1.0)
    assert g.sizes_m == pytest.approx((1.18e-3, 0.425e-3))
    # mass between 1.18 and 0.425 mm is 99 %; below 0.425 mm 1 %.
    assert g.mass_fractions == ((1.18, 0.425, 0.99), (0.425, 0.0, 0.01))


def test_atterberg_limits_on_the_sheet_decide_the_dual_symbol(tmp_path):
    # 500 g: No. 4 0, No. 40 300, No. 200 160, pan 40 -> fines 40/500 = 8 %: dual symbol.
    # LL 35, PI 15: A-line 0.73 (35 - 20) = 10.95 <= 15 and PI > 7 -> CL -> SP-SC.
    p = tmp_path / "s.csv"
    rows = [("No. 4", 0), ("No. 40", 300), ("No. 200", 160), ("pan", 40)]
    p.write_text("sample,sieve,retained_g,initial_dry_mass_g,liquid_limit_percent,"
                 "plasticity_index_percent\n"
                 + "".join(f"A,{s},{m},500,35,15\n" for s, m in rows))
    (r,) = [sieve_analysis(t) for t in read_sieve_sheet(p)]
    assert r.fines_percent == pytest.approx(8.0) and r.fines_type == "CL"
    assert r.uscs.symbol == "SP-SC" and r.uscs.name == "Poorly graded sand with clay"
    assert "A-line" in r.uscs.decision_path[0]
