"""The ``labkit`` console command.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the
parsed arguments and returning an exit code). The dispatcher only parses and maps
errors to exit codes: 0 success, 1 failure of the computation, 2 bad input or usage.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from labkit.errors import InputError, LabkitError

__all__ = ["main", "build_parser"]

# Order is the order shown in ``labkit --help``.
SUBCOMMAND_MODULES = [
    "sieve", "gs", "ags", "shape", "repose", "clumps", "dem", "calibrate",
    "validate", "diagnose", "synth", "study",
]


class _Parser(argparse.ArgumentParser):
    """argparse exits with 2 on usage errors already; keep messages one line."""

    def error(self, message):  # pragma: no cover - exercised through the CLI tests
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every available subcommand."""
    parser = _Parser(
        prog="labkit",
        description="Soil-laboratory toolkit: sieve analysis, specific gravity, grain shape, "
                    "angle of repose, DEM models of the grains and model-against-measurement "
                    "diagnosis. Lab units at the edge (mm, g, deg C), SI inside.",
    )
    from labkit import __version__

    parser.add_argument("--version", action="version", version=f"labkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        modname = f"labkit.cli.{name}"
        if importlib.util.find_spec(modname) is None:
            continue
        importlib.import_module(modname).register(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``labkit`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except InputError as exc:
        print(f"labkit {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except LabkitError as exc:
        print(f"labkit {args.command}: failed: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"labkit {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
