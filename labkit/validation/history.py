"""The step history kept in the output folder (``history.json``).

Each ``labkit validate`` run is one step: the effects switched on, the calibrated values,
RMSE/MAE/bias and the diagnosis verdict. Running again with one more effect appends a
step; running a set of effects already in the history replaces that step, so the path
"base -> +rolling_resistance -> +cohesion" reads in order. The history belongs to one
measurement table: a different table (by content hash) starts a new history.
"""

from __future__ import annotations

import hashlib
import json
from datetime import UTC, datetime
from pathlib import Path

from labkit.fileio import write_json

__all__ = ["HISTORY_FILE", "load_history", "record_step", "table_hash", "history_step"]

HISTORY_FILE = "history.json"


def table_hash(frame) -> str:
    """Content hash of a measurement table (first 16 hex digits of SHA-256 of its CSV)."""
    return hashlib.sha256(frame.to_csv(index=False).encode()).hexdigest()[:16]


def load_history(out_dir, measurements_hash: str | None = None) -> list[dict]:
    """Steps recorded in ``out_dir`` (empty when none, or when they belong to another table)."""
    path = Path(out_dir) / HISTORY_FILE
    if not path.is_file():
        return []
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError):
        return []
    if measurements_hash is not None and data.get("measurements_hash") != measurements_hash:
        return []
    return list(data.get("steps", []))


def record_step(out_dir, step: dict, measurements_hash: str) -> list[dict]:
    """Add ``step`` (needs ``effects``: list of effect names) and write the history.

    Returns the steps in order, numbered from 0 (``step`` key).

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> _ = record_step(d, {"effects": [], "rmse_deg": 2.0}, "h")
    >>> _ = record_step(d, {"effects": ["rr"], "rmse_deg": 0.6}, "h")
    >>> [(s["step"], s["label"], s["rmse_deg"]) for s in record_step(
    ...     d, {"effects": ["rr"], "rmse_deg": 0.5}, "h")]
    [(0, 'base', 2.0), (1, '+rr', 0.5)]
    """
    steps = load_history(out_dir, measurements_hash)
    key = tuple(step.get("effects", []))
    step = dict(step)
    step["label"] = "base" if not key else "+" + " +".join(key)
    step["time_utc"] = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    kept = [s for s in steps if tuple(s.get("effects", [])) != key]
    replaced = len(kept) != len(steps)
    if replaced:
        # keep the order of the path: the replaced step goes where it was
        pos = [tuple(s.get("effects", [])) for s in steps].index(key)
        kept.insert(pos, step)
    else:
        kept.append(step)
    kept.sort(key=lambda s: len(s.get("effects", [])))
    for i, s in enumerate(kept):
        s["step"] = i
    write_json(Path(out_dir) / HISTORY_FILE,
               {"measurements_hash": measurements_hash, "steps": kept})
    return kept


def history_step(result, effects) -> dict:
    """The history record of one validation (:class:`labkit.validation.Validation`): the
    effects on, the metrics, the calibrated values, the verdict, every candidate's fitted
    strength (where ``--with`` starts an added effect) and the values the next fit starts
    from."""
    summ = result.summary()
    return {"effects": list(effects), "rmse_deg": summ["rmse_deg"],
            "mae_deg": summ["mae_deg"], "bias_deg": summ["bias_deg"], "chi2": summ["chi2"],
            "dof": summ["dof"], "parameters": summ["parameters"],
            "verdict": summ.get("verdict"), "best": summ.get("best"),
            "message": summ.get("message"),
            "strengths": (result.diagnosis.strengths()
                          if result.diagnosis is not None else {}),
            "start_values": result.calibration.warm_start_values(),
            "runs": result.calibration.n_runs}
