import cv2
import pytest

from labkit.errors import InputError
from labkit.repose.pipeline import measure_folders, measure_photo, read_manifest
from labkit.repose.synth import pile_photo


def test_manifest_scale_from_reference(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("image,sand,grading,px_per_mm,ref_length_px,ref_length_mm\n"
                 "a.png,Sile,uniform,3.5,,\n"
                 "b.png,Meric,well,,250,100\n")
    m = read_manifest(p)
    assert m["a.png"]["px_per_mm"] == 3.5
    assert m["b.png"]["px_per_mm"] == 2.5  # 250 px / 100 mm
    assert m["b.png"]["sand"] == "Meric" and m["b.png"]["grading"] == "well"


def test_manifest_bad_number_names_row_and_column(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("image,px_per_mm\na.png,3\nb.png,abc\n")
    with pytest.raises(InputError) as e:
        read_manifest(p)
    assert "row 2" in str(e.value) and "px_per_mm" in str(e.value)


def test_base_row_from_manifest_used(tmp_path):
    img, t = pile_photo(33.0, 33.0, tilt_deg=0.0, seed=5, size=(900, 600))
    m = measure_photo(img, base_row=t["base_row"])
    assert m.baseline.method == "manifest base_row"
    assert m.result.mean_deg == pytest.approx(33.0, abs=0.5)


def test_folder_with_one_bad_photo_measures_the_rest(tmp_path):
    good, _ = pile_photo(30.0, seed=1, size=(900, 600))
    bad, _ = pile_photo(30.0, kind="no_pile", seed=2, size=(900, 600))
    cv2.imwrite(str(tmp_path / "good.png"), good[..., ::-1])
    cv2.imwrite(str(tmp_path / "bad.png"), bad[..., ::-1])
    (tmp_path / "notes.txt").write_text("not an image")
    done, failed = measure_folders([tmp_path])
    assert [d.image.endswith("good.png") for d in done] == [True]
    assert len(failed) == 1 and "bad.png" in failed[0][1] and "no pile" in failed[0][1]


def test_manifest_row_without_photo_is_a_failure(tmp_path):
    img, _ = pile_photo(30.0, seed=1, size=(900, 600))
    cv2.imwrite(str(tmp_path / "a.png"), img[..., ::-1])
    man = tmp_path / "m.csv"
    man.write_text("image,px_per_mm\na.png,2.5\nmissing.png,2.5\n")
    done, failed = measure_folders([tmp_path], manifest=man)
    assert len(done) == 1 and done[0].px_per_mm == 2.5
    assert failed == [("missing.png", f"{man}: image 'missing.png' is listed but was not "
                                      "found in the folders given")]
