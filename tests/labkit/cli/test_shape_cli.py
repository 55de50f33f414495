"""``labkit shape``: outputs, bad input, the samples folder."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from labkit.cli import main
from labkit.shape import read_outlines
from labkit.shape.synth import write_photo_folder

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("sand_a")
    truth = write_photo_folder(d, n_photos=2, seed=11, n_grains=4, inscribed_px=40.0,
                               shape=(420, 560), px_per_mm=80.0)
    return d, truth


def test_outputs_and_values(folder, tmp_path, capsys):
    d, truth = folder
    code = main(["shape", str(d), "--px-per-mm", "80", "--out", str(tmp_path), "--jobs", "2"])
    assert code == 0
    g = pd.read_csv(tmp_path / "grains.csv")
    for col in ["sample", "image", "grain", "centroid_x_px", "centroid_y_px", "area_mm2",
                "equivalent_diameter_mm", "inscribed_radius_mm", "circumscribed_radius_mm",
                "roundness", "sphericity", "regularity", "sphericity_area",
                "sphericity_diameter", "sphericity_perimeter", "sphericity_width_length",
                "chart_roundness", "chart_sphericity", "corners"]:
        assert col in g.columns
    assert len(g) == len(truth) == 8
    assert (g["sample"] == d.name).all()
    # inscribed radius in mm: truth px / 80 px/mm
    m = g.merge(truth, on="image", suffixes=("", "_true"))
    m = m[np.hypot(m.centroid_x_px - m.x_px, m.centroid_y_px - m.y_px) < 1.0]
    assert len(m) == 8
    assert np.allclose(m.inscribed_radius_mm, m.inscribed_radius_px / 80.0, rtol=0.01)
    # 40 px grains: between the 30 px (0.015) and 70 px (0.004) targets
    assert np.abs(m.sphericity - m.sphericity_true).mean() < 0.01
    s = pd.read_csv(tmp_path / "summary.csv")
    row = s.iloc[0]
    assert row["n"] == 8
    assert row["roundness_mean"] == pytest.approx(g["roundness"].mean(), rel=1e-5)
    assert row["roundness_std"] == pytest.approx(g["roundness"].std(ddof=1), rel=1e-4)
    # ci95 = t(0.975, 7) s / sqrt(8), t = 2.3646
    assert row["roundness_ci95"] == pytest.approx(2.3646 * row["roundness_std"] / 8**0.5,
                                                  rel=1e-3)
    assert "n = 8 < 30" in row["warning"]
    figs = sorted((tmp_path / "figures").rglob("*.png"))
    assert len(figs) == 3  # two annotated photos and the chart
    outl = read_outlines(tmp_path / "outlines.json")
    assert len(outl) == 8
    assert "warning" in capsys.readouterr().out


def test_outline_file_format(folder, tmp_path):
    d, _ = folder
    assert main(["shape", str(d), "--px-per-mm", "80", "--out", str(tmp_path),
                 "--no-figures", "--jobs", "1"]) == 0
    doc = json.loads((tmp_path / "outlines.json").read_text())
    assert (doc["format"], doc["version"], doc["units"]) == ("labkit-grain-outlines", 1, "mm")
    g = doc["grains"][0]
    for k in ("sample", "image", "grain", "px_per_mm", "centroid_px", "outline_mm",
              "roundness", "sphericity", "area_mm2"):
        assert k in g
    xy = np.array(g["outline_mm"])
    x, y = xy.T
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert area > 0                                    # counter-clockwise
    assert not np.allclose(xy[0], xy[-1])              # no repeated last point
    assert area == pytest.approx(g["area_mm2"], rel=0.01)
    # relative to the centroid: the polygon's centroid is at the origin
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * area)
    assert abs(cx) < 1e-4


def test_bad_files_are_listed_and_exit_non_zero(folder, tmp_path):
    d, _ = folder
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "corrupt.png").write_bytes(b"\x89PNG not really")
    (bad / "blank.png").write_bytes((Path(d) / "photo_001.png").read_bytes()[:60])
    import cv2
    cv2.imwrite(str(bad / "empty_field.png"), np.full((120, 160), 200, np.uint8))
    # too small for segmentation, which does not know the file: the reason must name it
    cv2.imwrite(str(bad / "tiny.png"), np.zeros((10, 10), np.uint8))
    empty = tmp_path / "empty"
    empty.mkdir()
    out = tmp_path / "out"
    code = main(["shape", str(d), str(bad), str(empty), "--px-per-mm", "80", "--out",
                 str(out), "--no-figures", "--jobs", "1"])
    assert code == 2
    f = pd.read_csv(out / "failures.csv")
    assert set(f["image"].fillna("")) == {"corrupt.png", "blank.png", "empty_field.png",
                                          "tiny.png", ""}
    assert f["reason"].str.contains("corrupt.png: cannot read the image").any()
    assert f["reason"].str.contains("tiny.png: image too small").any()
    assert f["reason"].str.contains("no grain found").any()
    assert f["reason"].str.contains("no PNG, JPEG or TIFF").any()
    # the good folder was still measured
    assert len(pd.read_csv(out / "grains.csv")) == 8
    s = pd.read_csv(out / "summary.csv").set_index("sample")
    assert s.loc["bad", "failed_files"] == 4


def test_missing_and_absurd_scale(folder, tmp_path):
    d, _ = folder
    assert main(["shape", str(d), "--out", str(tmp_path), "--no-figures", "--jobs", "1"]) == 2
    f = pd.read_csv(tmp_path / "failures.csv")
    assert f["reason"].str.contains("no scale").all()
    # 0.001 px/mm is outside the plausible range: a usage error before any work
    assert main(["shape", str(d), "--px-per-mm", "0.001", "--out", str(tmp_path)]) == 2
    # 1e4 px/mm is plausible as a number but makes 80-px grains 0.008 mm: absurd
    assert main(["shape", str(d), "--px-per-mm", "10000", "--out", str(tmp_path),
                 "--no-figures", "--jobs", "1"]) == 2
    assert pd.read_csv(tmp_path / "failures.csv")["reason"].str.contains("absurd").all()


def test_manifest_names_samples_and_scales(folder, tmp_path, capsys):
    d, _ = folder
    man = tmp_path / "m.csv"
    man.write_text("image,sample,sand,sieve_range,px_per_mm\n"
                   "photo_001.png,Sile,Sile,No.16-No.40,80\n"
                   "photo_002.png,Meric,Meric,No.16-No.40,40\n")
    out = tmp_path / "o"
    assert main(["shape", str(d), "--manifest", str(man), "--out", str(out), "--json",
                 "--no-figures", "--jobs", "1"]) == 0
    g = pd.read_csv(out / "grains.csv")
    assert set(g["sample"]) == {"Sile", "Meric"}
    assert set(g[g["sample"] == "Meric"]["px_per_mm"]) == {40.0}
    # lengths follow each photo's own scale: r_in [px] = r_in [mm] x px_per_mm
    t = pd.read_csv(d / "truth.csv")
    m = g.merge(t, on="image", suffixes=("", "_true"))
    m = m[np.hypot(m.centroid_x_px - m.x_px, m.centroid_y_px - m.y_px) < 1.0]
    assert np.allclose(m.inscribed_radius_mm * m.px_per_mm, m.inscribed_radius_px, rtol=0.01)
    assert set(g["sieve_range"]) == {"No.16-No.40"}
    doc = json.loads(capsys.readouterr().out)
    assert {r["sample"] for r in doc["summary"]} == {"Sile", "Meric"}
    assert doc["failures"] == []
    bad = tmp_path / "bad.csv"
    bad.write_text("image,px_per_mm\nphoto_001.png,abc\n")
    assert main(["shape", str(d), "--manifest", str(bad), "--out", str(out)]) == 2


def test_the_samples_folder_matches_its_truth(tmp_path):
    sample = ROOT / "samples" / "grains"
    truth = pd.read_csv(sample / "truth.csv")
    code = main(["shape", str(sample), "--manifest", str(sample / "manifest.csv"), "--out",
                 str(tmp_path), "--no-figures", "--jobs", "2"])
    g = pd.read_csv(tmp_path / "grains.csv")
    assert code == 0
    t = truth[~truth["cut_by_border"] & ~truth["speck"]]
    m = g.merge(t, on="image", suffixes=("", "_true"))
    m = m[np.hypot(m.centroid_x_px - m.x_px, m.centroid_y_px - m.y_px) < 1.5]
    assert len(m) == len(t)
    whole = m[~m.split]
    assert np.abs(whole.roundness - whole.roundness_true).mean() <= 0.03
    assert np.abs(whole.sphericity - whole.sphericity_true).mean() <= 0.004
    # the touching pair is split; each keeps R = 1 (its corners at the cut are excluded)
    assert m.split.sum() == 2
    assert np.allclose(m[m.split].roundness, 1.0, atol=0.02)
    s = pd.read_csv(tmp_path / "summary.csv").iloc[0]
    assert (s["excluded_border"], s["excluded_specks"]) == (
        int(truth["cut_by_border"].sum()), int(truth["speck"].sum()))


def test_tiff_16_bit_and_colour_jpeg_are_read(tmp_path):
    import cv2

    from labkit.shape.synth import disc, render_photo, rounded_rectangle

    d = tmp_path / "mixed"
    d.mkdir()
    grains = [rounded_rectangle(1.5, 1.0, 0.4).scaled(45), disc(40.0)]
    p16 = render_photo(grains, [(120, 120), (300, 130)], (260, 420), bit_depth=16, seed=1)
    cv2.imwrite(str(d / "a.tif"), p16.image)
    pc = render_photo(grains, [(120, 120), (300, 130)], (260, 420), color=True,
                      dark_on_light=False, seed=2)
    cv2.imwrite(str(d / "b.jpg"), cv2.cvtColor(pc.image, cv2.COLOR_RGB2BGR),
                [cv2.IMWRITE_JPEG_QUALITY, 95])
    out = tmp_path / "out"
    assert main(["shape", str(d), "--px-per-mm", "50", "--out", str(out), "--no-figures",
                 "--jobs", "1"]) == 0
    g = pd.read_csv(out / "grains.csv")
    assert sorted(set(g["image"])) == ["a.tif", "b.jpg"]
    # the disc: R = 1, S = 1 (JPEG artefacts cost a little)
    discs = g[g["centroid_x_px"] > 250]
    assert np.allclose(discs["roundness"], 1.0, atol=0.02)
    assert np.allclose(discs["sphericity"], 1.0, atol=0.01)
    # diameter 80 px at 50 px/mm = 1.6 mm
    assert np.allclose(discs["equivalent_diameter_mm"], 1.6, rtol=0.01)


def test_a_missing_folder_is_a_usage_error(tmp_path, capsys):
    assert main(["shape", str(tmp_path / "nope"), "--px-per-mm", "10", "--out",
                 str(tmp_path / "o")]) == 2
    assert "nope: not a folder" in capsys.readouterr().err
