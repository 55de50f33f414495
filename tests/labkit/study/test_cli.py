from labkit.cli import build_parser, main


def test_help_names_every_option_with_units(capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices["study"]
    text = sub.format_help()
    for opt in ("--preset", "--scheduler", "--out", "--json", "--only"):
        assert opt in text
    assert "quick" in text and "paper" in text and "2000 / 1251" in text


def test_missing_study_file_is_bad_input(tmp_path, capsys):
    assert main(["study", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "study.toml" in err and "no study file" in err


def test_invalid_study_file_names_the_field(tmp_path, capsys):
    (tmp_path / "study.toml").write_text('[study]\npreset = "fast"\n[[sand]]\nname = "A"\n')
    assert main(["study", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "column 'preset'" in err and "fast" in err
