"""Helpers shared by the subcommands: the common options and the output."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from labkit.fileio import to_jsonable

__all__ = ["add_common_options", "emit_json", "out_dir"]


def add_common_options(parser, default_out: str = "out") -> None:
    """Add ``--out DIR`` and ``--json`` to a subcommand parser."""
    parser.add_argument("--out", metavar="DIR", default=default_out,
                        help=f"folder for the output files (default: {default_out})")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON document to stdout instead of the human table")


def out_dir(args) -> Path:
    """The output folder of ``args`` (created)."""
    path = Path(args.out)
    path.mkdir(parents=True, exist_ok=True)
    return path


def emit_json(obj) -> None:
    """Print ``obj`` as one JSON document on stdout (NaN as null)."""
    json.dump(to_jsonable(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")
