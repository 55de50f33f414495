"""Exceptions shared by every labkit command.

The CLI maps them to exit codes: :class:`InputError` -> 2 (bad input or usage),
:class:`ComputationError` -> 1 (the input was fine but the computation failed or a
check of the standard did not pass).
"""

from __future__ import annotations

__all__ = ["LabkitError", "InputError", "ComputationError"]


class LabkitError(Exception):
    """Base class of labkit's own errors."""

    exit_code = 1


class InputError(LabkitError, ValueError):
    """Bad input: names the file, the row and the field, and what was expected.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    file : str or path-like, optional
        The file the bad value came from.
    row : int, optional
        1-based data row (the header is row 0), as a spreadsheet user counts.
    field : str, optional
        The column or key.

    Examples
    --------
    >>> str(InputError("expected a number >= 0, got 'abc'", file="s.csv", row=3,
    ...                field="retained_g"))
    "s.csv: row 3, column 'retained_g': expected a number >= 0, got 'abc'"
    """

    exit_code = 2

    def __init__(self, message: str, *, file=None, row: int | None = None,
                 field: str | None = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.row = row
        self.field = field
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = []
        if self.row is not None:
            where.append(f"row {self.row}")
        if self.field is not None:
            where.append(f"column '{self.field}'")
        prefix = ""
        if self.file is not None:
            prefix = f"{self.file}: "
        if where:
            prefix += ", ".join(where) + ": "
        return prefix + self.message


class ComputationError(LabkitError, RuntimeError):
    """The input was valid but the computation failed (exit code 1)."""

    exit_code = 1
