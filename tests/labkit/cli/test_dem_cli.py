"""``labkit dem repose`` and ``labkit dem sweep`` on tiny real pours."""

import json
from pathlib import Path

import pandas as pd
import pytest

from labkit.cli import main


def test_dem_repose_json_files_and_resume(tmp_path, capsys):
    out = tmp_path / "r"
    argv = ["dem", "repose", "--sand", "Sile", "--grading", "uniform", "--friction", "0.6",
            "--particles", "40", "--seeds", "2", "--workers", "1", "--out", str(out),
            "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("mean_deg", "left_deg", "right_deg", "spread_deg", "seeds", "particles",
                "wall_s"):
        assert key in doc
    assert doc["seeds"] == 2 and doc["cached"] == [False, False]
    assert doc["mean_deg"] == pytest.approx(
        sum(r["mean_deg"] for r in doc["runs"]) / 2)
    assert (out / "pile_seed0.png").exists() and (out / "vtk" / "pile_seed1.vtu").exists()
    assert (out / "runs.sqlite").exists() and len(pd.read_csv(out / "runs.csv")) == 2
    # the same command again comes from the store
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["cached"] == [True, True]


def test_dem_repose_threads_are_stored_apart_and_repeat(tmp_path, capsys):
    # a run on two threads sums its forces in another order: it is stored under its own
    # key (the one-thread run is not reused for it), and the same two-thread run again
    # comes from the store with the same angle
    out = tmp_path / "t"
    base = ["dem", "repose", "--sand", "Sile", "--grading", "uniform", "--friction", "0.6",
            "--particles", "40", "--seeds", "1", "--out", str(out), "--json"]
    assert main(base) == 0
    one = json.loads(capsys.readouterr().out)
    assert main(base + ["--threads", "2"]) == 0
    two = json.loads(capsys.readouterr().out)
    assert one["threads"] == 1 and two["threads"] == 2
    assert one["cached"] == [False] and two["cached"] == [False]
    assert main(base + ["--threads", "2"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["cached"] == [True] and again["mean_deg"] == two["mean_deg"]
    assert main(base + ["--threads", "0"]) == 2
    assert "--threads must be >= 1" in capsys.readouterr().err


def test_dem_repose_human_output_and_set_option(tmp_path, capsys):
    argv = ["dem", "repose", "--particles", "40", "--seeds", "1", "--workers", "1",
            "--set", "effects.rolling_resistance.mu_r=0.1", "--out", str(tmp_path)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "angle of repose" in text and "rolling_resistance.mu_r=0.1" in text


def test_dem_bad_parameter_name_is_exit_2(tmp_path, capsys):
    argv = ["dem", "repose", "--set", "frictoin=0.5", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "frictoin" in capsys.readouterr().err


def test_dem_sweep_writes_table_7_2_form(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["dem", "sweep", "--sands", "Sile", "Meric", "--frictions", "0.5", "0.9",
            "--particles", "40", "--seeds", "1", "--workers", "2", "--out", str(out), "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["runs"] == 4 and doc["computed"] == 4
    t = pd.read_csv(out / "table_7_2_uniform.csv")
    assert list(t["friction"].astype(str)) == ["0.5", "0.9", "experimental"]
    # PFC2D Table 7.2 beside ours: Meric 30.5 at 0.5, 38 at 0.9; lab 36
    assert list(t["Meric_pfc2d_deg"]) == [30.5, 38.0, 36.0]
    diff = t.loc[0, "Meric_ours_deg"] - t.loc[0, "Meric_pfc2d_deg"]
    assert t.loc[0, "Meric_diff_deg"] == pytest.approx(diff, abs=0.051)
    assert (out / "fig_7_9_uniform.png").exists()


def test_dem_repose_gradation_from_a_sieve_sheet(tmp_path, capsys):
    sheet = Path(__file__).resolve().parents[3] / "samples" / "sheets" / "sieve_mixed.csv"
    argv = ["dem", "repose", "--sieve-sheet", str(sheet), "--sample", "Meric", "--sand",
            "Meric", "--particles", "40", "--seeds", "1", "--workers", "1", "--out",
            str(tmp_path), "--json"]
    assert main(argv) == 0
    cfg = json.loads(capsys.readouterr().out)["config"]
    # the constructed mixed sheet: a third of the mass in each of No.70-40, 40-16, 16-10
    assert cfg["grading"] == "custom"
    assert [b[:2] for b in cfg["gradation"]] == [[0.212, 0.425], [0.425, 1.18], [1.18, 2.0]]
    assert all(abs(b[2] - 1 / 3) < 0.01 for b in cfg["gradation"])


def test_dem_repose_standard_preset_reports_seed_angles_and_standard_error(tmp_path, capsys):
    # 300 grains: 17.5 * sqrt(300 / 500) = 13.6 D50 expected, above the preset's 12
    argv = ["dem", "repose", "--preset", "standard", "--particles", "300", "--seeds", "2",
            "--workers", "2", "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    angles = doc["angles_deg"]
    assert len(angles) == 2 and doc["seed_list"] == [0, 1]
    assert doc["mean_deg"] == pytest.approx(sum(angles) / 2)
    # two seeds: se = |a0 - a1| / 2 (sd = |a0 - a1| / sqrt(2), over sqrt(2))
    assert doc["se_deg"] == pytest.approx(abs(angles[0] - angles[1]) / 2)
    assert doc["flank_band"] == [0.10, 0.90] and doc["target_se_deg"] == 0.5
    assert doc["target_reached"] == (doc["se_deg"] <= 0.5)
    assert doc["wall_s"] > 0


def test_dem_repose_standard_preset_refuses_a_carpet_with_exit_2(tmp_path, capsys):
    argv = ["dem", "repose", "--preset", "standard", "--grading", "well", "--sand", "Meric",
            "--particles", "300", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "carpet, not a heap" in err and "particle_count" in err


def test_a_built_in_clump_that_does_not_exist_is_bad_input(tmp_path, capsys):
    # built-in clumps have 1, 2 or 4 balls; 3 needs a clump library (exit 2, not a failed run)
    argv = ["dem", "repose", "--balls-per-clump", "3", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "no built-in clump with 3 balls" in capsys.readouterr().err
