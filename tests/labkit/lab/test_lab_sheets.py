"""Sheet readers: the issue's bad-input list, XLSX, and property tests (result or InputError)."""

import math

import openpyxl
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from labkit.errors import InputError
from labkit.lab import (
    read_pycnometer_sheet,
    read_sieve_sheet,
    sieve_analysis,
    specific_gravity,
)

SIEVE_HEADER = "sample,sieve,retained_g,initial_dry_mass_g\n"
GOOD_SIEVE = SIEVE_HEADER + "A,No. 10,0,500\nA,No. 40,300,500\nA,No. 200,190,500\nA,pan,8,500\n"
PYC_HEADER = "sample,trial,dry_soil_g,flask_water_g,flask_soil_water_g,temperature_c\n"


def write(tmp_path, text, name="s.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def error_of(func, path):
    with pytest.raises(InputError) as info:
        func(path)
    return info.value


def test_good_sieve_sheet(tmp_path):
    sheet = read_sieve_sheet(write(tmp_path, GOOD_SIEVE))
    (t,) = sheet.tests
    assert t.sample == "A" and t.initial_dry_mass_g == 500.0
    assert [s.designation for s in t.sieves] == ["No. 10", "No. 40", "No. 200", "pan"]
    assert t.rows == (1, 2, 3, 4)


def test_comment_lines_and_header_with_units_in_brackets(tmp_path):
    text = "# constructed\n# second\nSample,Sieve,Retained (g)\nA,#16,1\nA,#40,2\n"
    t = read_sieve_sheet(write(tmp_path, text)).tests[0]
    assert t.retained_g == (1.0, 2.0) and t.initial_dry_mass_g is None


def test_semicolon_sheet_with_decimal_commas(tmp_path):
    text = "sample;sieve;retained_g\nA;1,18;12,5\nA;No. 40;87,5\n"
    t = read_sieve_sheet(write(tmp_path, text)).tests[0]
    assert t.sieves[0].designation == "No. 16" and t.retained_g == (12.5, 87.5)


def test_kilograms_are_converted(tmp_path):
    text = "sample,sieve,retained_kg,initial_dry_mass_kg\nA,No. 16,0.1,0.5\nA,No. 40,0.4,0.5\n"
    t = read_sieve_sheet(write(tmp_path, text)).tests[0]
    assert t.retained_g == (100.0, 400.0) and t.initial_dry_mass_g == 500.0


# The list: one line naming file, row and column; (row, column, fragment).
@pytest.mark.parametrize("text, row, column, fragment", [
    (SIEVE_HEADER + "A,No. 10,abc,500\n", 1, "retained_g", "expected a number, got 'abc'"),
    (SIEVE_HEADER + "A,No. 10,-2,500\n", 1, "retained_g", "expected a number >= 0"),
    (SIEVE_HEADER + "A,No. 10,1,500\nA,No. 17,1,500\n", 2, "sieve", "No. 17"),
    (SIEVE_HEADER + "A,No. 10,1,500\nA,#10,1,500\n", 2, "sieve", "listed twice"),
    (SIEVE_HEADER + "A,No. 40,1,500\nA,No. 10,1,500\n", 2, "sieve", "coarsest to finest"),
    (SIEVE_HEADER + "A,pan,1,500\nA,No. 10,1,500\n", 2, "sieve", "pan last"),
    (SIEVE_HEADER + "A,No. 10,300,500\nA,No. 40,250,500\n", 2, "retained_g",
     "above the initial dry mass 500 g"),
    (SIEVE_HEADER + "A,No. 10,1,500\nA,No. 40,1,499\n", 2, "initial_dry_mass_g",
     "expected one value per sample"),
    (SIEVE_HEADER + "A,No. 10,1,0\n", 1, "initial_dry_mass_g", "expected a number > 0"),
    (SIEVE_HEADER + "A,No. 10,nan,500\n", 1, "retained_g", "finite"),
    (SIEVE_HEADER + ",No. 10,1,500\n", 1, "sample", "expected a sample name"),
    (SIEVE_HEADER + "A,No. 10,1,500,extra\n", 1, None, "header has 4 columns"),
])
def test_bad_sieve_rows(tmp_path, text, row, column, fragment):
    p = write(tmp_path, text)
    err = error_of(read_sieve_sheet, p)
    assert (err.file, err.row, err.field) == (str(p), row, column)
    assert fragment in str(err) and "\n" not in str(err)


@pytest.mark.parametrize("text, column, fragment", [
    ("", None, "empty file"),
    ("# only a comment\n\n", None, "empty file"),
    (SIEVE_HEADER, None, "no data rows"),
    ("sample,retained_g\nA,1\n", "sieve", "missing column"),
    ("sample,sieve,retained\nA,No. 10,1\n", "retained", "no unit: expected 'retained_g'"),
    ("sample,sieve,retained_lb\nA,No. 10,1\n", "retained_lb", "unit 'lb' not accepted"),
    ("sample,sieve,retained_g,initial_dry_mass_kg\nA,No. 10,1,0.5\n", "initial_dry_mass_kg",
     "mixed mass units"),
    ("sample,sieve,sieve,retained_g\nA,1,1,1\n", "sieve", "appears twice"),
])
def test_bad_sieve_headers(tmp_path, text, column, fragment):
    err = error_of(read_sieve_sheet, write(tmp_path, text))
    assert err.field == column and fragment in str(err)


def test_bad_pycnometer_rows(tmp_path):
    p = write(tmp_path, PYC_HEADER + "A,1,100,650,x,20\n")
    err = error_of(read_pycnometer_sheet, p)
    assert (err.row, err.field) == (1, "flask_soil_water_g")
    p = write(tmp_path, PYC_HEADER + "A,1,100,650,712,20\nA,1,100,650,712,20\n")
    assert "appears twice" in str(error_of(read_pycnometer_sheet, p))
    p = write(tmp_path, "sample,trial,dry_soil_g,flask_water_g,flask_soil_water_g,temperature\n"
                        "A,1,100,650,712,20\n")
    assert "no unit: expected 'temperature_c'" in str(error_of(read_pycnometer_sheet, p))
    p = write(tmp_path, PYC_HEADER.replace("temperature_c", "temperature_f") + "A,1,1,1,1,68\n")
    assert "unit 'f' not accepted" in str(error_of(read_pycnometer_sheet, p))


def test_not_a_file_and_wrong_type(tmp_path):
    assert "file not found" in str(error_of(read_sieve_sheet, tmp_path / "nope.csv"))
    assert "expected .csv or .xlsx" in str(error_of(read_sieve_sheet, write(tmp_path, "x",
                                                                             "s.json")))
    bad = tmp_path / "s.xlsx"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    assert "not a readable XLSX" in str(error_of(read_sieve_sheet, bad))
    latin = tmp_path / "l.csv"
    latin.write_bytes("sample,sieve,retained_g\nÄ,No. 10,1\n".encode("latin-1"))
    assert "not a UTF-8 text file" in str(error_of(read_sieve_sheet, latin))


def test_xlsx_written_with_openpyxl_reads_like_the_csv(tmp_path):
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(["# constructed in a test"])
    ws.append(["sample", "sieve", "retained_g", "initial_dry_mass_g"])
    # numeric cells as a spreadsheet stores them: opening 0.425 as a float, masses as numbers
    for sieve, m in [("No. 10", 0), (0.425, 300), ("#200", 190), ("pan", 8)]:
        ws.append(["A", sieve, m, 500])
    path = tmp_path / "sieve.xlsx"
    wb.save(path)
    x = sieve_analysis(read_sieve_sheet(path).tests[0])
    c = sieve_analysis(read_sieve_sheet(write(tmp_path, GOOD_SIEVE)).tests[0])
    assert x.gradation.sizes_mm == c.gradation.sizes_mm == (2.0, 0.425, 0.075)
    assert x.gradation.percent_finer == c.gradation.percent_finer
    # 500 - 300 = 200 g finer than No. 40: 40 %; 500 - 490 = 10 g finer than No. 200: 2 %.
    assert x.gradation.percent_finer == (100.0, 40.0, 2.0)


def test_xlsx_pycnometer(tmp_path):
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(PYC_HEADER.strip().split(","))
    ws.append(["A", 1, 100.0, 650.0, 712.264, 20])
    ws.append(["A", 2, 100.0, 650.0, 712.0, 20])
    path = tmp_path / "p.xlsx"
    wb.save(path)
    (s,) = read_pycnometer_sheet(path).samples
    # 100/(100+650-712.264) = 2.6500, 100/(100+650-712) = 2.6316, mean 2.6408
    assert specific_gravity(s).gs_20c == pytest.approx((100 / 37.736 + 100 / 38.0) / 2)


# --------------------------------------------------------------------------- properties

def analyse_sieve(path):
    return [sieve_analysis(t) for t in read_sieve_sheet(path)]


def analyse_pyc(path):
    return [specific_gravity(s) for s in read_pycnometer_sheet(path)]


def result_or_input_error(func, path):
    try:
        func(path)
    except InputError:
        pass


PROPS = settings(max_examples=60, deadline=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])


@PROPS
@given(data=st.binary(max_size=300))
def test_property_random_bytes(tmp_path, data):
    for name, func in (("s.csv", analyse_sieve), ("p.csv", analyse_pyc),
                       ("s.xlsx", analyse_sieve)):
        p = tmp_path / name
        p.write_bytes(data)
        result_or_input_error(func, p)


SIEVE_TOKENS = st.sampled_from(["No. 4", "No. 10", "#16", "No.40", "0.212", "3/8 in", "pan",
                                "No. 17", "", "x", "1.19", "75 um", "No. 200"])
MASS_TOKENS = st.one_of(
    st.sampled_from(["", "abc", "-1", "nan", "inf", "1e308", "0", " 5 "]),
    st.floats(min_value=-10, max_value=1000, allow_nan=False).map(lambda v: f"{v:.2f}"))
HEADERS = st.sampled_from([
    ["sample", "sieve", "retained_g", "initial_dry_mass_g"],
    ["sample", "sieve", "retained_g"],
    ["sample", "sieve", "retained_g", "washed_dry_mass_g", "initial_dry_mass_g"],
    ["sample", "sieve", "retained"], ["Sample", "Sieve", "Retained (kg)"],
    ["sample", "sieve", "retained_g", "fines_type"],
])


@PROPS
@given(header=HEADERS, rows=st.lists(st.tuples(st.sampled_from(["A", "B", ""]), SIEVE_TOKENS,
                                               MASS_TOKENS, MASS_TOKENS, MASS_TOKENS),
                                     max_size=8))
def test_property_sieve_sheets_result_or_input_error(tmp_path, header, rows):
    lines = [",".join(header)]
    for r in rows:
        cells = list(r) + ["ML"]
        lines.append(",".join(cells[:len(header)]))
    p = tmp_path / "s.csv"
    p.write_text("\n".join(lines) + "\n")
    result_or_input_error(analyse_sieve, p)


@PROPS
@given(rows=st.lists(st.tuples(st.sampled_from(["A", "B"]), st.sampled_from(["1", "2", ""]),
                               MASS_TOKENS, MASS_TOKENS, MASS_TOKENS,
                               st.sampled_from(["20", "25.5", "14", "31", "x", "", "-5"])),
                     max_size=6))
def test_property_pycnometer_sheets_result_or_input_error(tmp_path, rows):
    p = tmp_path / "p.csv"
    p.write_text(PYC_HEADER + "\n".join(",".join(r) for r in rows) + "\n")
    result_or_input_error(analyse_pyc, p)


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_property_gradation_invariants(data):
    from labkit.lab import E11_SIEVES

    idx = sorted(data.draw(st.sets(st.integers(0, len(E11_SIEVES) - 1), min_size=1,
                                   max_size=10)))
    sieves = [E11_SIEVES[i] for i in idx] + ["pan"]
    masses = data.draw(st.lists(st.floats(0, 500, allow_nan=False), min_size=len(sieves),
                                max_size=len(sieves)))
    if sum(masses) <= 0:
        masses[-1] = 1.0
    extra = data.draw(st.floats(0, 50))
    r = sieve_analysis(sieves, masses, initial_dry_mass_g=sum(masses) + extra + 1e-9)
    finer = r.gradation.percent_finer
    # percent finer never increases towards smaller sieves and stays in [0, 100]
    assert all(a >= b for a, b in zip(finer[:-1], finer[1:], strict=True))
    assert all(0.0 <= p <= 100.0 for p in finer)
    ds = [r.d10_mm, r.d30_mm, r.d50_mm, r.d60_mm]
    known = [d for d in ds if d is not None]
    assert known == sorted(known)
    if r.cu is not None:
        assert r.cu >= 1.0 - 1e-12 and math.isfinite(r.cu)
    if r.d10_mm is not None and r.d60_mm is not None and r.d30_mm is not None:
        assert r.d10_mm <= r.d30_mm <= r.d60_mm
