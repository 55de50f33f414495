"""Thesis Table 7.1 clumps."""

from pathlib import Path

import pandas as pd
import pytest

from labkit.clumps.disks import union_area_centroid
from labkit.clumps.thesis import THESIS_CLUMPS, thesis_clump, thesis_templates

REFERENCE = Path(__file__).resolve().parents[4] / "shared" / "reference" / "clumps_thesis.csv"


@pytest.mark.skipif(not REFERENCE.exists(), reason="shared reference data not present")
def test_table_7_1_matches_the_reference_csv():
    ref = pd.read_csv(REFERENCE)
    for sand, rows in ref.groupby("sand"):
        got = thesis_clump(sand)
        assert got.tolist() == rows[["x", "y", "radius"]].to_numpy().tolist()
    assert set(ref["sand"]) == set(THESIS_CLUMPS)


def test_templates_are_normalised():
    for sand, (t,) in thesis_templates().items():
        area, c = union_area_centroid(t.disks)
        assert area == pytest.approx(1.0)
        assert abs(c).max() < 1e-9, sand
