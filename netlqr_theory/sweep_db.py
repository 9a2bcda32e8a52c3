"""The database of a sweep (:mod:`netlqr_theory.sweep`): one SQLite table ``runs``, written and read back.

One row per run (:data:`COLUMNS`: the configuration, the code identity (``version`` and
``source_sha256``), the seed, the run's
summary and its per-iteration traces as an ``.npz`` blob), each inserted in its own transaction
(:func:`write_row`, ``INSERT OR IGNORE`` on the run's key) the moment the run finishes; the
database is opened in WAL mode with ``synchronous=FULL`` (:func:`connect`), so a finished run
survives any interruption.  An older database lacking only :data:`ADDED_COLUMNS` gets them
(empty); any other file is refused.  :func:`read_rows`, :func:`load_traces` and :func:`export`
(CSV or JSON, with :func:`export_provenance`) read it back.  Every name is re-exported by
:mod:`netlqr_theory.sweep`.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import sqlite3
from pathlib import Path
from typing import Any, Iterable, Sequence

from .errors import InputError

#: Columns of the ``runs`` table, in order (``traces`` is a blob).
COLUMNS = (
    ("key", "TEXT PRIMARY KEY"), ("system", "TEXT"), ("graph", "TEXT"), ("n", "INTEGER"), ("kappa", "REAL"),
    ("r", "REAL"), ("eta", "REAL"), ("T", "INTEGER"), ("estimator", "TEXT"), ("seed", "INTEGER"),
    ("options", "TEXT"), ("version", "TEXT"), ("status", "TEXT"), ("message", "TEXT"),
    ("iterations", "INTEGER"), ("initial_cost", "REAL"), ("final_cost", "REAL"), ("optimal_cost", "REAL"),
    ("rel_gap", "REAL"), ("final_spectral_radius", "REAL"), ("max_spectral_radius", "REAL"),
    ("max_estimator_error", "REAL"), ("step_size_ok", "INTEGER"), ("step_size_violated", "INTEGER"),
    ("step_size_undecided", "INTEGER"), ("destabilized_at", "INTEGER"), ("wall_time", "REAL"),
    ("finished_at", "TEXT"), ("host", "TEXT"), ("system_sha256", "TEXT"), ("key_format", "INTEGER"),
    ("source_sha256", "TEXT"), ("traces", "BLOB"),
)
#: Columns added after the first databases were written: added (empty) to an older database, whose
#: rows are then recognisably of an older key format (``key_format`` 2 and no ``source_sha256``;
#: ``key_format`` and ``system_sha256`` empty for format 1).
ADDED_COLUMNS = ("system_sha256", "key_format", "source_sha256")
#: Columns exported by :func:`export` (everything but the blob).
EXPORT_COLUMNS = tuple(c for c, _ in COLUMNS if c != "traces")


# ------------------------------------------------------------------ writing
def connect(database: str | os.PathLike) -> sqlite3.Connection:
    p = Path(database)
    if p.exists() and p.is_dir():
        raise InputError(f"{p}: is a directory, not a database file", culprit=str(p))
    if p.parent and not p.parent.exists():
        raise InputError(f"{p}: the directory {p.parent} does not exist", culprit=str(p))
    con = sqlite3.connect(str(p), timeout=60)
    try:
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")
        cols = ", ".join(f"{c} {t}" for c, t in COLUMNS)
        con.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols})")
        con.commit()
        have = [r[1] for r in con.execute("PRAGMA table_info(runs)")]
    except sqlite3.DatabaseError as exc:
        con.close()
        raise InputError(f"{p}: not a sweep database ({exc})", culprit=str(p)) from None
    missing = [c for c, _ in COLUMNS if c not in have]
    if missing and set(missing) <= set(ADDED_COLUMNS):
        try:
            for c, t in COLUMNS:
                if c in missing:
                    con.execute(f"ALTER TABLE runs ADD COLUMN {c} {t}")
            con.commit()
        except sqlite3.DatabaseError as exc:
            con.close()
            raise InputError(f"{p}: cannot add the column(s) {', '.join(missing)} to the sweep database ({exc})",
                             culprit=str(p)) from None
        missing = []
    if missing:
        con.close()
        raise InputError(f"{p}: not a sweep database (its 'runs' table lacks the column(s) "
                         f"{', '.join(missing[:5])}{', ...' if len(missing) > 5 else ''})", culprit=str(p))
    return con


def finished_keys(con: sqlite3.Connection) -> set[str]:
    return {k for (k,) in con.execute("SELECT key FROM runs")}


def write_row(con: sqlite3.Connection, row: dict) -> bool:
    names = [c for c, _ in COLUMNS]
    cur = con.execute(f"INSERT OR IGNORE INTO runs ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                      [row.get(c) for c in names])
    con.commit()
    return cur.rowcount == 1


# ------------------------------------------------------------------ reading back
def read_rows(database: str | os.PathLike, *, keys: Sequence[str] | None = None,
              con: sqlite3.Connection | None = None) -> list[dict]:
    """Rows of the database (without the trace blobs), in ``keys`` order or sorted by configuration."""
    own = con is None
    if own:
        p = Path(database)
        if not p.exists():
            raise InputError(f"{p}: no such sweep database", culprit=str(p))
        con = connect(p)
    try:
        cur = con.execute(f"SELECT {', '.join(EXPORT_COLUMNS)} FROM runs")
        rows = [dict(zip(EXPORT_COLUMNS, rec)) for rec in cur]
    finally:
        if own:
            con.close()
    if keys is not None:
        by = {r["key"]: r for r in rows}
        return [by[k] for k in dict.fromkeys(keys) if k in by]
    return sorted(rows, key=lambda r: (r["system"], r["estimator"], r["kappa"], r["r"], r["eta"], r["T"],
                                       r["seed"], r["options"]))


def load_traces(database: str | os.PathLike, key: str) -> dict:
    """The per-iteration traces of one run (``cost``, ``spectral_radius``, ``estimator_error``, ...)."""
    import numpy as np

    con = connect(database)
    try:
        rec = con.execute("SELECT traces FROM runs WHERE key = ?", (key,)).fetchone()
    finally:
        con.close()
    if rec is None:
        raise InputError(f"no run with key {key!r} in {database}", culprit="key")
    with np.load(io.BytesIO(rec[0]), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else None)
    return v


def export_provenance(rows: Sequence[dict], *, command: str | None = None) -> dict:
    """:func:`netlqr_theory.provenance.provenance` of an export of ``rows``.

    ``systems`` lists each system string with the canonical-content SHA-256 its runs were keyed on
    (``system_sha256``; ``None`` for rows of key format 1).  ``spec_sha256`` is that hash when the
    rows have one system, else the SHA-256 of the ``systems`` list's canonical JSON (``None``
    without rows).  A spec file's *current* bytes are not hashed: the file may have changed since.
    """
    from .provenance import provenance

    systems = sorted({(r.get("system"), r.get("system_sha256")) for r in rows}, key=lambda x: (str(x[0]), str(x[1])))
    listed = [{"system": a, "system_sha256": b} for a, b in systems]
    rec = provenance(command=command)
    if len(listed) == 1:
        rec["spec_sha256"] = listed[0]["system_sha256"]
    elif listed:
        rec["spec_sha256"] = hashlib.sha256(json.dumps(listed, sort_keys=True, separators=(",", ":"))
                                            .encode()).hexdigest()
    rec["systems"] = listed
    return rec


def export(database: str | os.PathLike, fmt: str = "csv", *, rows: Iterable[dict] | None = None,
           command: str | None = None) -> str:
    """The database's rows as CSV or JSON text, with their provenance (:func:`export_provenance`).

    JSON: ``{"database": ..., "provenance": {...}, "rows": [...]}``.  CSV: a first line
    ``# provenance: {json}`` (``comment="#"`` in pandas), then the header and the rows.

    Raises
    ------
    InputError
        Unknown format or missing database.
    """
    if fmt not in ("csv", "json"):
        raise InputError(f"export format must be csv or json, got {fmt!r}", culprit="--export")
    rows = list(rows) if rows is not None else read_rows(database)
    prov = export_provenance(rows, command=command)
    if fmt == "json":
        return json.dumps({"database": str(database), "provenance": prov,
                           "rows": [{k: _plain(v) for k, v in r.items()} for r in rows]}, indent=2)
    out = io.StringIO()
    out.write("# provenance: " + json.dumps(prov, sort_keys=True) + "\n")
    w = csv.DictWriter(out, fieldnames=list(EXPORT_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _plain(r.get(k)) for k in EXPORT_COLUMNS})
    return out.getvalue()


__all__ = ["COLUMNS", "ADDED_COLUMNS", "EXPORT_COLUMNS", "connect", "finished_keys", "write_row", "read_rows",
           "load_traces", "export", "export_provenance"]
