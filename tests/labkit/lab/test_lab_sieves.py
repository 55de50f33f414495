"""ASTM E11 sieve series and designation parsing."""

import pytest

from labkit.errors import InputError
from labkit.lab.sieves import E11_SIEVES, parse_sieve, sieve_by_opening


@pytest.mark.parametrize("text, mm", [
    ("No. 16", 1.18), ("No.16", 1.18), ("#16", 1.18), ("no 16", 1.18), ("  NO. 16 ", 1.18),
    ("1.18 mm", 1.18), ("1.18", 1.18), ("1.18mm", 1.18), ("1180 um", 1.18),
    ("3/8 in", 9.5), ('3/8"', 9.5), ("3/8in", 9.5), ("1 1/2 in", 37.5), ("1-1/2 in", 37.5),
    ("No. 200", 0.075), ("75 um", 0.075), ("0.075", 0.075), ("No. 4", 4.75),
    ("No. 3 1/2", 5.6), ("16", 16.0), (1.18, 1.18), (0.425, 0.425),
    ("No. 16 (1.18 mm)", 1.18), ("3/8 in (9.5 mm)", 9.5),
])
def test_designations(text, mm):
    assert parse_sieve(text).opening_mm == mm


@pytest.mark.parametrize("text", ["pan", "Pan", "PAN", "bottom pan"])
def test_pan(text):
    s = parse_sieve(text)
    assert s.is_pan and s.opening_mm == 0.0


def test_thesis_table_3_3_numbers():
    # Thesis Table 3.3 (ASTM E11, 2009): No. 4 4.75 ... No. 635 0.02 mm.
    table = {4: 4.75, 5: 4, 6: 3.35, 7: 2.8, 8: 2.36, 10: 2, 12: 1.7, 14: 1.4, 16: 1.18, 18: 1,
             20: 0.85, 25: 0.71, 30: 0.6, 35: 0.5, 40: 0.425, 45: 0.355, 50: 0.3, 60: 0.25,
             70: 0.212, 80: 0.18, 100: 0.15, 120: 0.125, 140: 0.106, 170: 0.09, 200: 0.075,
             230: 0.063, 270: 0.053, 325: 0.045, 400: 0.038, 450: 0.032, 500: 0.025, 635: 0.02}
    for number, mm in table.items():
        assert parse_sieve(f"No. {number}").opening_mm == mm


def test_series_is_strictly_decreasing():
    openings = [s.opening_mm for s in E11_SIEVES]
    assert openings == sorted(openings, reverse=True)
    assert len(set(openings)) == len(openings) == 56


@pytest.mark.parametrize("text, fragment", [
    ("No. 17", "No. 17"),
    ("0.42", "nearest: 425 um, No. 40"),   # the thesis's rounded 0.42 is not a sieve
    ("1.19 mm", "nearest: 1.18 mm, No. 16"),
    ("sieve 16", "expected a U.S. sieve number"),
    ("", "expected"),
    ("5/7 in", "not an ASTM E11 inch designation"),
    ("No. 16 (0.425 mm)", "No. 16 is 1.18 mm, not 425 um"),
])
def test_unknown_designations(text, fragment):
    with pytest.raises(InputError) as info:
        parse_sieve(text, file="s.csv", row=4)
    msg = str(info.value)
    assert fragment in msg and msg.startswith("s.csv: row 4, column 'sieve':")


def test_sieve_by_opening_tolerance():
    assert sieve_by_opening(0.0751).designation == "No. 200"  # 0.13 % off
    assert sieve_by_opening(0.077) is None                    # 2.7 % off
