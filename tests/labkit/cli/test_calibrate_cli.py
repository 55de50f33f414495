"""``labkit calibrate`` on tiny real pours: bracketed and not bracketed."""

import json

import pytest

from labkit.cli import main
from labkit.simulate import ReposeConfig, run_many

TINY = ["--particles", "40", "--seeds", "1", "--workers", "1"]


def test_calibrate_finds_a_bracketed_target_and_reuses_runs(tmp_path, capsys):
    store = tmp_path / "runs.sqlite"
    base = ReposeConfig(sand="Sile", particle_count=40)
    ends = run_many([base.with_params({"friction": 0.2}), base.with_params({"friction": 1.0})],
                    1, store=store, progress=False, workers=1)
    lo_deg, hi_deg = ends[0].mean_deg, ends[1].mean_deg
    if abs(hi_deg - lo_deg) < 0.5:
        pytest.skip(f"tiny pile hardly responds to friction ({lo_deg:.1f}, {hi_deg:.1f})")
    target = 0.5 * (lo_deg + hi_deg)
    argv = ["calibrate", "--sands", "Sile", "--target-deg", f"{target:.4f}", "--max-evals", "3",
            "--store", str(store), "--out", str(tmp_path), "--json"] + TINY
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    row = doc["table"][0]
    assert 0.2 <= row["friction"] <= 1.0 and row["sigma"] > 0
    assert row["pfc2d_friction"] == 0.9                  # thesis Table 8.2, Sile
    assert row["runs"] <= 3
    assert (tmp_path / "calibration.csv").exists()


def test_calibrate_out_of_reach_says_so_and_exits_1(tmp_path, capsys):
    argv = ["calibrate", "--sands", "Sile", "--target-deg", "89", "--max-evals", "2",
            "--out", str(tmp_path)] + TINY
    assert main(argv) == 1
    assert "not between" in capsys.readouterr().out


def test_calibrate_pooled_over_sands_reports_one_row(tmp_path, capsys):
    argv = ["calibrate", "--sands", "Sile", "Meric", "--pooled", "--target-deg", "89",
            "--max-evals", "2", "--out", str(tmp_path), "--json"] + TINY
    assert main(argv) == 1                       # 89 deg is out of the model's reach
    doc = json.loads(capsys.readouterr().out)
    assert [r["sand"] for r in doc["table"]] == ["all"]
    assert doc["table"][0]["runs"] == 4          # 2 ends x 2 sands x 1 seed
