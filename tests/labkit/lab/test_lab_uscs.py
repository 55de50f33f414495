"""ASTM D2487-17 coarse-grained classification, one test per rule, boundaries included."""

import pytest

from labkit.lab import rules
from labkit.lab.uscs import classify_coarse, classify_fines


def sand(fines, cu, cc, gravel=0.0, fines_type=None):
    return classify_coarse(fines_percent=fines, gravel_percent=gravel,
                           sand_percent=100.0 - fines - gravel, cu=cu, cc=cc,
                           fines_type=fines_type)


def gravel(fines, cu, cc, sand_pct=0.0, fines_type=None):
    return classify_coarse(fines_percent=fines, gravel_percent=100.0 - fines - sand_pct,
                           sand_percent=sand_pct, cu=cu, cc=cc, fines_type=fines_type)


# Table 1: SW needs Cu >= 6 and 1 <= Cc <= 3; both ends are inclusive.
@pytest.mark.parametrize("cu, cc, symbol", [
    (6.0, 1.0, "SW"),       # Cu = 6 exactly and Cc = 1 exactly: well graded
    (6.0, 3.0, "SW"),       # Cc = 3 exactly: well graded
    (5.99, 2.0, "SP"),      # Cu just below 6
    (6.0, 0.99, "SP"),      # Cc just below 1
    (6.0, 3.01, "SP"),      # Cc just above 3
    (10.0, 2.0, "SW"),
])
def test_sand_grading_boundaries(cu, cc, symbol):
    assert sand(2.0, cu, cc).symbol == symbol


def test_sand_cu_six_survives_floating_point_residue():
    # Cu computed as D60/D10 can come out as 5.999999999999999 when it is 6 on paper.
    assert sand(2.0, 6.0 - 1e-13, 1.5).symbol == "SW"


# Table 1: GW needs Cu >= 4 (not 6) and 1 <= Cc <= 3.
@pytest.mark.parametrize("cu, cc, symbol", [(4.0, 1.0, "GW"), (4.0, 3.0, "GW"),
                                            (3.99, 2.0, "GP"), (5.0, 0.5, "GP")])
def test_gravel_grading_boundaries(cu, cc, symbol):
    assert gravel(1.0, cu, cc).symbol == symbol


# Table 1: < 5 % fines clean; 5-12 % inclusive dual symbol; > 12 % SM/SC.
@pytest.mark.parametrize("fines, symbol", [
    (4.99, "SW"),
    (5.0, "SW-SM"),    # 5 % exactly is already dual
    (12.0, "SW-SM"),   # 12 % exactly is still dual
    (12.01, "SM"),
])
def test_fines_boundaries_with_silt(fines, symbol):
    assert sand(fines, 7.0, 2.0, fines_type="ML").symbol == symbol


@pytest.mark.parametrize("fines, ftype, symbol, name", [
    (8.0, "CL", "SP-SC", "Poorly graded sand with clay"),
    (8.0, "CL-ML", "SP-SC", "Poorly graded sand with silty clay"),
    (20.0, "CH", "SC", "Clayey sand"),
    (20.0, "CL-ML", "SC-SM", "Silty, clayey sand"),
    (20.0, "MH", "SM", "Silty sand"),
])
def test_fines_type_decides_m_or_c(fines, ftype, symbol, name):
    r = sand(fines, 3.0, 0.8, fines_type=ftype)
    assert (r.symbol, r.name) == (symbol, name)


def test_with_gravel_from_15_percent():
    # Fig. 3: "with gravel" when gravel >= 15 %.
    assert sand(1.0, 2.0, 1.0, gravel=15.0).name == "Poorly graded sand with gravel"
    assert sand(1.0, 2.0, 1.0, gravel=14.9).name == "Poorly graded sand"
    assert gravel(1.0, 5.0, 2.0, sand_pct=30.0).name == "Well-graded gravel with sand"


def test_sand_when_sand_equals_gravel():
    # 50 % or more of the coarse fraction passing No. 4 is a sand.
    r = classify_coarse(fines_percent=2.0, gravel_percent=49.0, sand_percent=49.0, cu=8.0,
                        cc=2.0)
    assert r.symbol == "SW"


def test_fifty_percent_fines_is_fine_grained_not_classified():
    r = sand(rules.COARSE_FINES_MAX_PERCENT, None, None)
    assert r.symbol is None and "fine-grained" in r.decision_path[0]


def test_dual_without_fines_type_lists_candidates():
    r = sand(8.0, 7.0, 2.0)
    assert r.symbol is None
    assert r.candidates == ("SW-SM", "SW-SC")


def test_unknown_cu_lists_grading_candidates():
    r = sand(1.0, None, None)
    assert r.symbol is None and r.candidates == ("SW", "SP")


def test_decision_path_names_the_numbers():
    r = sand(0.4, 1.67, 0.9)
    assert r.symbol == "SP" and r.name == "Poorly graded sand"
    assert any("Cu = 1.67 < 6" in step for step in r.decision_path)
    assert r.to_dict()["decision_path"] == list(r.decision_path)


@pytest.mark.parametrize("ll, pi, symbol", [
    # A-line PI = 0.73 (LL - 20).
    (40, 20, "CL"),    # A-line 14.6, PI 20 above, PI > 7
    (40, 10, "ML"),    # below the A-line
    (22, 5, "CL-ML"),  # A-line 1.46, 4 <= PI <= 7
    (22, 3, "ML"),     # PI < 4
    (60, 35, "CH"),    # A-line 29.2, above, LL >= 50
    (60, 20, "MH"),    # below
])
def test_plasticity_chart(ll, pi, symbol):
    assert classify_fines(ll, pi)[0] == symbol
