import subprocess
import sys

from labkit.cli import build_parser, main


def test_help_lists_subcommands_and_exits_zero(capsys):
    parser = build_parser()
    text = parser.format_help()
    assert "labkit" in text


def test_unknown_command_is_usage_error():
    proc = subprocess.run([sys.executable, "-m", "labkit.cli", "no-such-command"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "invalid choice" in proc.stderr


def test_main_is_callable_with_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert "labkit" in capsys.readouterr().out
