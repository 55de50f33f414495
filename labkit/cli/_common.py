"""Helpers shared by the subcommands: the common options and the output."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from labkit.errors import InputError
from labkit.fileio import to_jsonable

__all__ = ["add_common_options", "emit_json", "out_dir", "expand_sheets", "output_stem",
           "SHEET_SUFFIXES"]

#: Suffixes of the lab sheets a folder argument stands for.
SHEET_SUFFIXES = (".csv", ".xlsx", ".xlsm")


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


def expand_sheets(paths, column: str | None = None) -> list[Path]:
    """Sheet paths; a folder stands for its .csv/.xlsx files (sorted).

    With ``column``, a folder's sheets whose header lacks that column, with or without a unit
    suffix (another command's sheets, e.g. a pycnometer sheet beside the sieve sheets), are
    skipped; a sheet that cannot be read at all is kept, so that it is reported as a failure.
    Files named explicitly are always kept.
    """
    from labkit.lab.sheets import read_table

    out = []
    for p in map(Path, paths):
        if not p.is_dir():
            out.append(p)
            continue
        for q in sorted(q for q in p.iterdir() if q.suffix.lower() in SHEET_SUFFIXES):
            if column is not None:
                try:
                    cols = read_table(q).columns
                    if not any(c == column or c.startswith(column + "_") for c in cols):
                        continue
                except InputError:
                    pass
            out.append(q)
    return out


def output_stem(path: Path, used: set) -> str:
    """File-name stem for a sheet's outputs, unique among ``used``."""
    stem, n = path.stem, 2
    while stem in used:
        stem, n = f"{path.stem}_{n}", n + 1
    used.add(stem)
    return stem


def process_sheets(command: str, args, sheets, analyse, write, print_table,
                   check_message) -> int:
    """Analyse each sheet, write its outputs, print or emit the results; return the exit code.

    A bad sheet (``InputError``) is reported on stderr and skipped, the others are still
    processed; exit 2 when any sheet was bad, else 1 when a result failed a check of the
    standard (``result.accepted`` false), else 0.

    Parameters
    ----------
    command : str
        Subcommand name, for the messages.
    args : argparse.Namespace
        Parsed arguments (``out``, ``json``).
    sheets : list of Path
        Sheets to process.
    analyse : callable
        ``analyse(sheet) -> list of results`` (each with ``to_dict``, ``accepted``,
        ``source``, ``sample``).
    write : callable
        ``write(folder, stem, results)`` writes one sheet's files.
    print_table : callable
        ``print_table(sheet, results)`` prints the human table.
    check_message : callable
        ``check_message(result) -> str`` says why a result failed its check.
    """
    done, failures = [], []
    for sheet in sheets:
        try:
            results = analyse(sheet)
        except InputError as exc:
            failures.append(sheet)
            print(f"labkit {command}: error: {exc}", file=sys.stderr)
            continue
        done.append((sheet, results))
    folder = out_dir(args) if done else None
    used: set = set()
    everything = []
    for sheet, results in done:
        write(folder, output_stem(sheet, used), results)
        everything.extend(results)
        if not args.json:
            print_table(sheet, results)
    if args.json:
        emit_json([r.to_dict() for r in everything])
    failed_checks = [r for r in everything if not r.accepted]
    for r in failed_checks:
        print(f"labkit {command}: check failed: {r.source}: sample {r.sample!r}: "
              + check_message(r), file=sys.stderr)
    if failures:
        print(f"labkit {command}: {len(failures)} of {len(sheets)} sheets failed: "
              + ", ".join(map(str, failures)), file=sys.stderr)
        return 2
    return 1 if failed_checks else 0
