"""Result files of a study: atomic writes, CSV, parquet (pyarrow) and JSON tables.

Every file is written to a temporary file in the target's directory, flushed and fsynced,
then renamed over the target (and the directory fsynced), so a reader sees either the old
file or the whole new one, never half of it.

Cell formats: numbers as Python's shortest round-trip text (CSV) or float64/int64 columns
(parquet); null as an empty CSV cell or a parquet null; booleans as ``true``/``false``;
lists and objects (e.g. swept ``failed_elements``) as JSON text.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Iterable, Sequence

FORMATS = ("csv", "parquet")


def fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable (a no-op where directories cannot be opened)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike, data: bytes | None = None, *, writer=None) -> Path:
    """Write ``data`` (or call ``writer(binary_file)``) to ``path`` atomically: tmp + fsync + rename."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".tmp-{target.name}-")
    try:
        with os.fdopen(fd, "wb") as handle:
            if writer is not None:
                writer(handle)
            else:
                handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_directory(target.parent)
    return target


def write_json_atomic(path: str | os.PathLike, obj) -> Path:
    """JSON (strict: no NaN) written atomically."""
    return write_atomic(path, (json.dumps(obj, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8"))


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def csv_text(columns: Sequence[str], rows: Iterable[dict]) -> str:
    """The rows as CSV text with a header row."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return out.getvalue()


def _arrow_column(values: list):
    import pyarrow as pa

    kinds = {type(v) for v in values if v is not None}
    if kinds & {list, dict, tuple}:
        return pa.array([None if v is None else json.dumps(v, separators=(",", ":")) for v in values], type=pa.string())
    if kinds and kinds <= {bool}:
        return pa.array(values, type=pa.bool_())
    if kinds and kinds <= {int}:
        return pa.array(values, type=pa.int64())
    if kinds and kinds <= {int, float}:
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    if not kinds:
        return pa.array(values, type=pa.float64())  # an all-null output column
    return pa.array([None if v is None else _cell(v) for v in values], type=pa.string())


def arrow_table(columns: Sequence[str], rows: Sequence[dict]):
    """A pyarrow Table of the rows, one typed column per result column."""
    import pyarrow as pa

    return pa.table({c: _arrow_column([r.get(c) for r in rows]) for c in columns})


def write_results(path: str | os.PathLike, columns: Sequence[str], rows: Sequence[dict]) -> Path:
    """Write the rows to ``path`` atomically, as CSV or parquet by its suffix."""
    target = Path(path)
    fmt = result_format(target)
    if fmt == "csv":
        return write_atomic(target, csv_text(columns, rows).encode("utf-8"))
    import pyarrow.parquet as pq

    table = arrow_table(columns, rows)
    return write_atomic(target, writer=lambda handle: pq.write_table(table, handle))


def result_format(path: str | os.PathLike) -> str:
    """``csv`` or ``parquet`` from the file suffix; ValueError otherwise."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise ValueError(f"--out must end in .csv or .parquet, got {Path(path).name!r}")
    return suffix


def read_results(path: str | os.PathLike) -> list[dict]:
    """Rows of a results file written by :func:`write_results` (parquet) or CSV (strings)."""
    target = Path(path)
    if result_format(target) == "parquet":
        import pyarrow.parquet as pq

        return pq.read_table(target).to_pylist()
    with open(target, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))
