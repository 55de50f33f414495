"""``labkit sieve``: shipped samples, outputs, --json, exit codes, nothing half-written."""

import json
from pathlib import Path

import pytest

from labkit.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[3]
SHEETS = ROOT / "samples" / "sheets"
KEYS = {"sample", "d10_mm", "d30_mm", "d50_mm", "d60_mm", "cu", "cc", "fines_percent",
        "uscs_symbol", "uscs_name", "mass_balance_percent", "warnings"}


def test_readme_sheets_run_and_write_tables_figure_json(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["sieve", str(SHEETS / "sieve_uniform.csv"), str(SHEETS / "sieve_mixed.csv"),
                 "--out", str(out)])
    assert code == 0
    table = capsys.readouterr().out
    assert "Sakarya" in table and "SP" in table
    for stem in ("sieve_uniform", "sieve_mixed"):
        for suffix in ("_sieve_summary.csv", "_sieve_gradation.csv", "_sieve.json",
                       "_gradation.png"):
            f = out / f"{stem}{suffix}"
            assert f.exists() and f.stat().st_size > 0, f
        assert (out / f"{stem}_gradation.png").read_bytes()[:4] == b"\x89PNG"
    mixed = json.loads((out / "sieve_mixed_sieve.json").read_text())
    assert {d["uscs_symbol"] for d in mixed} == {"SP"}  # the thesis's "well graded" mix
    assert not list(out.glob(".*"))  # no temporary files left


def test_json_is_one_array_one_object_per_sample(tmp_path, capsys):
    code = main(["sieve", str(SHEETS / "sieve_uniform.csv"), str(SHEETS / "sieve_mixed.csv"),
                 "--out", str(tmp_path), "--json", "--no-figure"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert isinstance(doc, list) and len(doc) == 10
    assert all(KEYS <= set(d) for d in doc)


def test_bad_sheet_exit_2_one_line_and_no_output_for_it(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("sample,sieve,retained_g\nA,No. 10,1\nA,No. 17,2\n")
    out = tmp_path / "out"
    code = main(["sieve", str(bad), str(SHEETS / "sieve_uniform.csv"), "--out", str(out),
                 "--no-figure"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == (f"labkit sieve: error: {bad}: row 2, column 'sieve': unknown sieve "
                      "'No. 17': no U.S. standard sieve No. 17 in ASTM E11")
    assert not list(out.glob("bad*"))                         # nothing for the bad sheet
    assert (out / "sieve_uniform_sieve.json").exists()        # the good one still processed


def test_only_bad_sheet_writes_nothing(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("")
    out = tmp_path / "out"
    assert main(["sieve", str(bad), "--out", str(out)]) == 2
    assert not out.exists()


def test_sieving_loss_beyond_limit_exits_1_but_writes(tmp_path, capsys):
    # 500 g initial, 494 g recovered: 1.2 % loss > 1 % (thesis rule); --loss-limit 2 accepts.
    sheet = tmp_path / "loss.csv"
    sheet.write_text("sample,sieve,retained_g,initial_dry_mass_g\n"
                     "A,No. 10,100,500\nA,No. 40,390,500\nA,pan,4,500\n")
    out = tmp_path / "out"
    assert main(["sieve", str(sheet), "--out", str(out), "--json", "--no-figure"]) == 1
    (doc,) = json.loads(capsys.readouterr().out)
    assert doc["accepted"] is False and doc["sieving_loss_percent"] == pytest.approx(1.2)
    assert (out / "loss_sieve.json").exists()
    assert main(["sieve", str(sheet), "--out", str(out), "--loss-limit", "2",
                 "--no-figure"]) == 0


def test_folder_argument(tmp_path, capsys):
    folder = tmp_path / "sheets"
    folder.mkdir()
    (folder / "a.csv").write_text((SHEETS / "sieve_uniform.csv").read_text())
    (folder / "notes.txt.md").write_text("ignored")
    # another command's sheet in the folder is skipped, not reported
    (folder / "p.csv").write_text((SHEETS / "pycnometer.csv").read_text())
    assert main(["sieve", str(folder), "--out", str(tmp_path / "o"), "--json",
                 "--no-figure"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 5
    # an unreadable sheet in the folder is reported, the good one still processed: exit 2
    (folder / "z.csv").write_text("")
    assert main(["sieve", str(folder), "--out", str(tmp_path / "o"), "--json",
                 "--no-figure"]) == 2
    captured = capsys.readouterr()
    assert len(json.loads(captured.out)) == 5 and "z.csv: empty file" in captured.err


def test_help_names_units():
    parser = build_parser()
    sub = parser._subparsers._group_actions[0].choices["sieve"]
    text = sub.format_help()
    for fragment in ("--out DIR", "--json", "--loss-limit PERCENT", "percent of the initial",
                     "masses in g", "exit codes"):
        assert fragment in text
