"""Progress bars for long work (tqdm: rate and ETA), quiet when output is not a terminal
or when ``LABKIT_PROGRESS=0``."""

from __future__ import annotations

import os
import sys

from tqdm.auto import tqdm

__all__ = ["progress"]


def progress(iterable=None, *, total=None, desc: str = "", unit: str = "it", **kwargs):
    """Wrap ``iterable`` in a tqdm bar written to stderr (never to stdout, so ``--json``
    output stays clean).

    The bar is disabled when ``LABKIT_PROGRESS=0`` is set or stderr is not a terminal,
    unless ``LABKIT_PROGRESS=1`` forces it on.
    """
    env = os.environ.get("LABKIT_PROGRESS")
    if env is not None:
        disable = env == "0"
    else:
        disable = not sys.stderr.isatty()
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=disable, dynamic_ncols=True, **kwargs)
