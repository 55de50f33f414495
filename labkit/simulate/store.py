"""An embedded store of finished runs (SQLite), keyed by configuration, code version and seed.

One row per finished run, written in one transaction: a run killed mid-way leaves no row, and a
row is never half-written (SQLite's atomic commit, WAL journal). A sweep that is rerun asks
:meth:`RunStore.get` first and computes only what is missing, so an interrupted sweep resumes
losing at most the runs that were in flight.

Only the process that drives the sweep writes; workers return their results to it.
"""

from __future__ import annotations

import io
import json
import os
import sqlite3
import time
from pathlib import Path

import numpy as np

from labkit.fileio import to_jsonable

__all__ = ["RunStore", "run_key", "code_version"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    config_hash TEXT NOT NULL,
    seed INTEGER NOT NULL,
    code_version TEXT NOT NULL,
    config_json TEXT NOT NULL,
    result_json TEXT NOT NULL,
    arrays BLOB,
    log TEXT,
    wall_s REAL,
    finished_utc TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS runs_config ON runs(config_hash);
"""

_CODE_VERSION = None


def code_version() -> str:
    """Version string of the code a run depends on: package versions plus a hash of the
    source of :mod:`dem` (engine and scenarios), of the parts of :mod:`labkit.simulate` that
    make a run (config, sample, runner, the thesis clumps) and of :mod:`labkit.repose` (the
    measurement). Any edit there gives new keys, so stale results are not reused; edits of
    the store, sweeps or calibration do not.

    The environment variable ``LABKIT_CODE_VERSION`` pins it (to keep reusing a store across
    an edit known not to change results, or to share one store between checkouts).
    """
    global _CODE_VERSION
    pinned = os.environ.get("LABKIT_CODE_VERSION")
    if pinned:
        return pinned
    if _CODE_VERSION is None:
        import hashlib

        import dem
        import labkit

        h = hashlib.sha256()
        lk = Path(labkit.__file__).parent
        files = sorted(Path(dem.__file__).parent.rglob("*.py"))
        files += [lk / "simulate" / n for n in ("config.py", "sample.py", "runner.py")]
        files += [lk / "simulate" / "data" / "clumps_thesis.csv"]
        files += sorted((lk / "repose").rglob("*.py"))
        for f in files:
            h.update(f.name.encode())
            h.update(f.read_bytes())
        _CODE_VERSION = (f"labkit-{labkit.__version__}+dem-{dem.__version__}"
                         f"+src-{h.hexdigest()[:12]}")
    return _CODE_VERSION


def run_key(config_hash: str, seed: int, version: str | None = None) -> str:
    """Store key of one run: hash of (configuration hash, code version, seed).

    Examples
    --------
    >>> run_key("abc", 1, "v1") == run_key("abc", 1, "v1")
    True
    >>> run_key("abc", 1, "v1") == run_key("abc", 2, "v1")
    False
    """
    import hashlib

    version = code_version() if version is None else version
    return hashlib.sha256(f"{config_hash}|{version}|{int(seed)}".encode()).hexdigest()[:20]


def _pack(arrays: dict | None) -> bytes | None:
    if not arrays:
        return None
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def _unpack(blob) -> dict:
    if blob is None:
        return {}
    with np.load(io.BytesIO(blob)) as z:
        return {k: z[k] for k in z.files}


class RunStore:
    """SQLite store of finished runs.

    Parameters
    ----------
    path : str or Path
        Database file (created with its folder).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> s = RunStore(pathlib.Path(tempfile.mkdtemp()) / "runs.sqlite")
    >>> s.put("k1", config_hash="c", seed=0, version="v", config={"friction": 0.5},
    ...       result={"mean_deg": 30.5}, arrays={"x": [0.0, 1.0]}, log="ok", wall_s=1.2)
    >>> s.get("k1")["result"]["mean_deg"], s.get("k1")["arrays"]["x"].tolist(), len(s)
    (30.5, [0.0, 1.0], 1)
    >>> s.get("missing") is None
    True
    """

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as con:
            con.executescript(_SCHEMA)

    def _connect(self):
        con = sqlite3.connect(self.path, timeout=60.0)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        return con

    def __len__(self) -> int:
        with self._connect() as con:
            return int(con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def keys(self) -> set[str]:
        """Keys of every stored run."""
        with self._connect() as con:
            return {row[0] for row in con.execute("SELECT key FROM runs")}

    def put(self, key: str, *, config_hash: str, seed: int, version: str, config: dict,
            result: dict, arrays: dict | None = None, log: str = "",
            wall_s: float | None = None) -> None:
        """Store one finished run in a single transaction (replaces an existing key)."""
        row = (key, config_hash, int(seed), version,
               json.dumps(to_jsonable(config), sort_keys=True),
               json.dumps(to_jsonable(result), sort_keys=True), _pack(arrays), log,
               None if wall_s is None else float(wall_s),
               time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
        con = self._connect()
        try:
            with con:
                con.execute("INSERT OR REPLACE INTO runs VALUES (?,?,?,?,?,?,?,?,?,?)", row)
        finally:
            con.close()

    def get(self, key: str, arrays: bool = True) -> dict | None:
        """The stored run ``key`` as a dict (config, result, arrays, log, ...), or None."""
        cols = "key, config_hash, seed, code_version, config_json, result_json, log, wall_s, " \
               "finished_utc" + (", arrays" if arrays else "")
        con = self._connect()
        try:
            row = con.execute(f"SELECT {cols} FROM runs WHERE key = ?", (key,)).fetchone()
        finally:
            con.close()
        if row is None:
            return None
        out = {"key": row[0], "config_hash": row[1], "seed": row[2], "code_version": row[3],
               "config": json.loads(row[4]), "result": json.loads(row[5]), "log": row[6],
               "wall_s": row[7], "finished_utc": row[8]}
        if arrays:
            out["arrays"] = _unpack(row[9])
        return out

    def rows(self) -> list[dict]:
        """Every stored run (without arrays), oldest first."""
        con = self._connect()
        try:
            keys = [r[0] for r in con.execute("SELECT key FROM runs ORDER BY finished_utc")]
        finally:
            con.close()
        return [self.get(k, arrays=False) for k in keys]

    def check(self) -> list[str]:
        """SQLite's integrity check plus a JSON parse of every row; [] when all is well."""
        problems = []
        con = self._connect()
        try:
            res = con.execute("PRAGMA integrity_check").fetchone()[0]
            if res != "ok":
                problems.append(f"integrity_check: {res}")
            for key, cfg, result in con.execute("SELECT key, config_json, result_json "
                                                "FROM runs"):
                try:
                    json.loads(cfg)
                    json.loads(result)
                except ValueError as exc:
                    problems.append(f"{key}: {exc}")
        finally:
            con.close()
        return problems
