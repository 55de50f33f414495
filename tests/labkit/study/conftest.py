
import pytest

from labkit.study import Study


@pytest.fixture
def two_sand_study(tmp_path) -> Study:
    """A study of two sands whose only data are small text files (for chain tests)."""
    root = tmp_path / "study"
    root.mkdir()
    for sand in ("A", "B"):
        (root / f"{sand}.txt").write_text("1 2 3\n")
    return Study.from_dict({"study": {"name": "chain test"},
                            "sand": [{"name": "A", "sieve_sheet": "A.txt"},
                                     {"name": "B", "sieve_sheet": "B.txt"}]}, root=root)

