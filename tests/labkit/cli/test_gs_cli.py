"""``labkit gs``: the shipped pycnometer sheet (thesis Table 3.4), outputs, exit codes."""

import json
from pathlib import Path

from labkit.cli import main

ROOT = Path(__file__).resolve().parents[3]
SHEET = ROOT / "samples" / "sheets" / "pycnometer.csv"
HEADER = "sample,trial,dry_soil_g,flask_water_g,flask_soil_water_g,temperature_c\n"
# thesis Table 3.4
TABLE_3_4 = {"Sile": 2.63, "Silivri": 2.69, "Crushed": 2.84, "Meric": 2.58, "Sakarya": 2.68}


def test_shipped_sheet_json_reproduces_table_3_4(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["gs", str(SHEET), "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {d["sample"]: round(d["gs_20c"], 2) for d in doc} == TABLE_3_4
    for d in doc:
        assert {"sample", "gs_20c", "trials", "spread_percent", "accepted", "warnings"} <= set(d)
        assert d["accepted"] is True and len(d["trials"]) == 3
    for name in ("pycnometer_gs_summary.csv", "pycnometer_gs_trials.csv", "pycnometer_gs.json"):
        assert (out / name).exists()


def test_human_table(tmp_path, capsys):
    assert main(["gs", str(SHEET), "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "Crushed" in text and "2.840" in text


def test_trials_that_disagree_exit_1(tmp_path, capsys):
    # 100/(100+650-712.264) = 2.650 and 100/(100+650-711.538) = 2.600: spread 1.9 %, range
    # 0.05 > 0.02 (ASTM D854 d2s): not accepted.
    sheet = tmp_path / "p.csv"
    sheet.write_text(HEADER + "A,1,100,650,712.264,20\nA,2,100,650,711.538,20\n")
    assert main(["gs", str(sheet), "--out", str(tmp_path / "o"), "--json"]) == 1
    (doc,) = json.loads(capsys.readouterr().out)
    assert doc["accepted"] is False and doc["checks"]["astm_d854_range"] is False
    assert (tmp_path / "o" / "p_gs.json").exists()


def test_non_physical_and_out_of_table_exit_2_nothing_written(tmp_path, capsys):
    sheet = tmp_path / "p.csv"
    sheet.write_text(HEADER + "A,1,100,650,712,20\nA,2,100,650,760,20\n")
    out = tmp_path / "o"
    assert main(["gs", str(sheet), "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()[0]
    assert err.startswith(f"labkit gs: error: {sheet}: row 2, column 'flask_soil_water_g': ")
    assert not out.exists()
    sheet.write_text(HEADER + "A,1,100,650,712,35\n")
    assert main(["gs", str(sheet), "--out", str(out)]) == 2
    assert "row 1, column 'temperature_c'" in capsys.readouterr().err
    assert not out.exists()
