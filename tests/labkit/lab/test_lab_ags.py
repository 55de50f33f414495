"""AGS4 write/read of GRAG, GRAT and LPDN through python-ags4."""

from pathlib import Path

import pytest

from labkit.errors import InputError
from labkit.lab import (
    PycnometerTrial,
    check_ags,
    read_ags,
    sieve_analysis,
    specific_gravity,
    write_ags,
)
from labkit.lab.ags import RHO_W20_MG_M3


@pytest.fixture()
def results():
    s = sieve_analysis(["No. 4", "No. 10", "No. 40", "No. 200", "pan"],
                       [0.0, 100.0, 150.0, 200.0, 50.0], initial_dry_mass_g=500.0,
                       sample="BH1", fines_type="ML")
    g = specific_gravity([PycnometerTrial("1", 100.0, 650.0, 712.264, 20.0),
                          PycnometerTrial("2", 100.0, 650.0, 712.264, 20.0)], sample="BH1")
    return s, g


def test_written_file_passes_the_ags4_checker(tmp_path, results):
    s, g = results
    path = write_ags(tmp_path / "lab.ags", sieve_results=[s], gs_results=[g], date="2026-01-01")
    assert check_ags(path) == {}
    text = Path(path).read_text()
    for group in ("PROJ", "TRAN", "UNIT", "TYPE", "ABBR", "LOCA", "SAMP", "GRAG", "GRAT", "LPDN"):
        assert f'"GROUP","{group}"' in text


def test_round_trip_gradation_and_density(tmp_path, results):
    s, g = results
    path = write_ags(tmp_path / "lab.ags", sieve_results=[s], gs_results=[g])
    data = read_ags(path)
    (grad,) = data.gradations
    assert grad.sample == "BH1"
    assert grad.sizes_mm == (4.75, 2.0, 0.425, 0.075)
    assert grad.percent_finer == (100.0, 80.0, 50.0, 10.0)
    # G_s = 100 / (100 + 650 - 712.264) = 2.65000; PDEN = 2.65 * 0.998204 = 2.645 Mg/m3
    assert data.particle_density_mg_m3["BH1"] == pytest.approx(2.65 * 0.998204, abs=6e-4)
    assert data.gs_20c["BH1"] == pytest.approx(2.65, abs=6e-4)
    assert RHO_W20_MG_M3 == pytest.approx(0.998204, abs=1e-6)


def test_grag_fractions_on_iso_boundaries(tmp_path, results):
    s, _ = results
    data = read_ags(write_ags(tmp_path / "lab.ags", sieve_results=[s]))
    grag = data.grag["BH1"]
    # Gravel 63-2 mm = P(63) - P(2) = 100 - 80 = 20 %; 0.063 mm is below the finest sieve
    # (No. 200 at 10 %), so sand and fines (< 63 um) stay blank, with a remark.
    assert grag["gravel_percent"] == 20.0 and grag["cobbles_percent"] == 0.0
    assert grag["sand_percent"] is None and grag["fines_percent"] is None
    assert "0.063 mm not reached" in grag["remark"] and "SP-SM" in grag["remark"]
    # Cu = D60 / D10 = 0.71219 / 0.075 = 9.50 (3 significant figures)
    assert grag["cu"] == 9.50


def test_duplicate_specimens_are_refused(tmp_path, results):
    s, _ = results
    with pytest.raises(InputError, match="given twice"):
        write_ags(tmp_path / "x.ags", sieve_results=[s, s])
    assert not (tmp_path / "x.ags").exists()


def test_unreadable_ags(tmp_path):
    with pytest.raises(InputError):
        read_ags(tmp_path / "missing.ags")
    bad = tmp_path / "bad.ags"
    bad.write_text('"GROUP","LPDN"\n"HEADING","LOCA_ID","LPDN_PDEN"\n"UNIT","",""\n'
                   '"TYPE","ID","XN"\n"DATA","A","heavy"\n')
    with pytest.raises(InputError, match="LPDN.LPDN_PDEN: expected a number"):
        read_ags(bad)


def test_cli_export_then_import(tmp_path, capsys):
    import json

    from labkit.cli import main

    sheets = Path(__file__).resolve().parents[3] / "samples" / "sheets"
    out = tmp_path / "o"
    code = main(["ags", "export", "--sieve", str(sheets / "sieve_uniform.csv"),
                 str(sheets / "sieve_mixed.csv"), "--gs", str(sheets / "pycnometer.csv"),
                 "--out", str(out), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ags_errors"] == {} and doc["gradations"] == 10
    assert main(["ags", "import", str(out / "labkit.ags"), "--out", str(out), "--json"]) == 0
    back = json.loads(capsys.readouterr().out)
    # G_s survives the trip through LPDN_PDEN (3 decimals in Mg/m3): thesis Table 3.4
    assert {k.split("/")[0]: round(v, 2) for k, v in back["gs_20c"].items()} == {
        "Sile": 2.63, "Silivri": 2.69, "Crushed": 2.84, "Meric": 2.58, "Sakarya": 2.68}
    assert (out / "labkit_ags_gradation.csv").exists()
