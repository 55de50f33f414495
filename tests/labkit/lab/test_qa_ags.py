"""New-user AGS4 round trip of a gravel without a No. 200 sieve, two samples at other
pycnometer temperatures; expected values by hand."""

import pytest

from labkit.lab import PycnometerTrial, read_ags, sieve_analysis, specific_gravity, write_ags


def test_gravel_and_hot_pycnometer_round_trip(tmp_path):
    # percent finer: 25 mm 100, 19 mm 60, 9.5 mm 10, 4.75 mm 2, 2.0 mm 0.5 (see
    # test_qa_sieve); GRAG gravel 63-2 mm = P(63) - P(2) = 100 - 0.5 = 99.5 %
    s = sieve_analysis(["1 in", "3/4 in", "3/8 in", "No. 4", "No. 10", "pan"],
                       [0, 400, 500, 80, 15, 5], initial_dry_mass_g=1000.0, sample="TP1")
    # G_t = 100 / (100 + 650 - 712.5) = 2.66667 at 30 C; K(30 C) = 0.99744 (ASTM D854
    # Table 2, an independent source of the correction) -> G_20 = 2.65984
    g = specific_gravity([PycnometerTrial("1", 100.0, 650.0, 712.5, 30.0),
                          PycnometerTrial("2", 100.0, 650.0, 712.5, 30.0)], sample="TP1")
    assert g.gs_20c == pytest.approx(100 / 37.5 * 0.99744, abs=2e-5)
    data = read_ags(write_ags(tmp_path / "x.ags", sieve_results=[s], gs_results=[g]))
    (grad,) = data.gradations
    assert grad.sizes_mm == (25.0, 19.0, 9.5, 4.75, 2.0)
    assert grad.percent_finer == (100.0, 60.0, 10.0, 2.0, 0.5)
    grag = data.grag["TP1"]
    assert grag["gravel_percent"] == 99.5 and grag["cobbles_percent"] == 0.0
    # Cu = 19 / 9.5 = 2.00; the class GP decided on the bounded fines (<= 0.5 %)
    assert grag["cu"] == 2.0 and "GP" in grag["remark"]
    # fines were not measured: the remark says so instead of "n/a %"
    assert "n/a" not in grag["remark"] and "not measured" in grag["remark"]
    # PDEN written to 3 decimals: 2.65984 * 0.998204 = 2.65506 -> 2.655; back / 0.998204
    assert data.particle_density_mg_m3["TP1"] == 2.655
    assert data.gs_20c["TP1"] == pytest.approx(2.655 / 0.998204, rel=1e-9)
