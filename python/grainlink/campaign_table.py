"""A campaign's table of runs: ``runs.parquet`` (pyarrow) and ``runs.csv``
beside it, one row per run done, rewritten atomically (a temporary file,
then a rename) as runs finish; and each run's row as read from its folder."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import grainlink
from grainlink._core import InputError
from grainlink.io import write_csv

#: A run's folder while it is written: ``runs/.<run_id>.part-<pid>-<random>``.
PART = ".part-"
#: The columns of a run's result (the rest of a row is its run_id, the values
#: of the varied keys and its seed, which campaign.json records).
FIRST = ("status", "error")
LAST = ("wall_s", "worker", "grainlink_version")
#: summary.json keys left out of the row: its status (finished, diverged)
#: is the row's own status (ok, diverged).
SUMMARY_LEFT_OUT = ("status",)


def flat_summary(summary: dict[str, Any] | list[Any], prefix: str = "") -> dict[str, Any]:
    """Every scalar of summary.json, by its dotted key (``platens.1.peak_force_N``)."""
    out: dict[str, Any] = {}
    items = summary.items() if isinstance(summary, dict) else enumerate(summary)
    for k, v in items:
        key = f"{prefix}{k}"
        if isinstance(v, (dict, list)):
            out.update(flat_summary(v, f"{key}."))
        elif not prefix and k in SUMMARY_LEFT_OUT:
            continue
        else:
            out[key] = v
    return out


def row_from_folder(folder: Path, status: str, error: str | None, wall_s: float | None, worker: str | None) -> dict[str, Any]:
    """A run's result columns from its folder's summary.json."""
    summary = json.loads((folder / "summary.json").read_text())
    return {"status": status, "error": error, **flat_summary(summary), "wall_s": wall_s, "worker": worker,
            "grainlink_version": grainlink.__version__}


def finished_folder(folder: Path) -> str | None:
    """'ok' or 'diverged' if ``folder`` holds a whole run (its manifest
    finished or diverged and its summary.json written), else None."""
    try:
        m = json.loads((folder / "manifest.json").read_text())
        if not (folder / "summary.json").is_file():
            return None
    except (OSError, ValueError):
        return None
    return {"finished": "ok", "diverged": "diverged"}.get(m.get("status"))


def _scalar_kind(values: list[Any]) -> str | None:
    kinds = set()
    for v in values:
        if v is None:
            continue
        if isinstance(v, bool):
            kinds.add("bool")
        elif isinstance(v, int):
            kinds.add("int")
        elif isinstance(v, float):
            kinds.add("float")
        elif isinstance(v, str):
            kinds.add("str")
        else:
            return None
    if kinds <= {"int", "float"}:
        return "float" if "float" in kinds else "int"
    return kinds.pop() if len(kinds) == 1 else None


def column_values(values: list[Any]) -> tuple[list[Any], bool]:
    """The column as written: scalars of one kind as they are (ints with
    floats as floats; NaN as null), anything else (arrays, tables, mixed
    kinds) as JSON text. Second: True if JSON text."""
    kind = _scalar_kind(values)
    if kind is None:
        return [None if v is None else json.dumps(v, sort_keys=True) for v in values], True
    if kind == "float":
        return [None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v) for v in values], False
    return list(values), False


def table_columns(keys: list[str], rows: list[dict[str, Any]]) -> list[str]:
    """The columns of runs.parquet, for campaigns and fits alike: run_id, the
    varied keys, seed, status, error, the summary's scalars (in the order
    the rows hold them), wall_s, worker, grainlink_version."""
    fixed = {"run_id", "seed", *FIRST, *LAST, *keys}
    results: dict[str, None] = {}
    for r in rows:
        results.update(dict.fromkeys(c for c in r if c not in fixed))
    return ["run_id", *keys, "seed", *FIRST, *results, *LAST]


def write_table(folder: Path, columns: list[str], rows: list[dict[str, Any]]) -> None:
    """runs.parquet then runs.csv, each atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from grainlink.io import atomic_write_bytes

    data = {c: column_values([r.get(c) for r in rows])[0] for c in columns}
    table = pa.table({c: pa.array(v) for c, v in data.items()})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    atomic_write_bytes(folder / "runs.parquet", buf.getvalue())
    write_csv(folder / "runs.csv", columns, ([("" if data[c][i] is None else data[c][i]) for c in columns]
                                             for i in range(len(rows))))


def read_results(folder: Path) -> dict[str, dict[str, Any]]:
    """The result columns (status, error, summary, wall_s, worker, version)
    of each run in ``folder``/runs.parquet, by run_id; {} if there is none."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = folder / "runs.parquet"
    if not path.is_file():
        return {}
    try:
        rows = pq.read_table(path).to_pylist()
    except (OSError, pa.ArrowException) as e:
        raise InputError(f"invalid --out: {path} is not a table of runs grainlink can read ({e}); move it away to start afresh") from None
    out = {}
    for r in rows:
        if "run_id" not in r or "status" not in r:
            raise InputError(f"invalid --out: {path} lacks the columns run_id and status, expected a grainlink campaign's table")
        out[r["run_id"]] = r
    return out
