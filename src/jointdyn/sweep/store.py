"""The sweep's table on disk: a CSV row log, a JSON sidecar with the spec's fingerprint, Parquet at the end.

Each finished row is appended to the log and flushed, keyed by its
``point``; a last line cut short by an interruption is removed on reading,
so a resumed sweep recomputes it. The sidecar's fingerprint must match the
spec, so that rows of different specs never mix.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from jointdyn import io, output

if TYPE_CHECKING:
    from jointdyn.results.sweep import SweepTable
    from jointdyn.sweep.spec import SweepSpec

#: Integer and text columns (every other column is a float).
INT_COLUMNS = ("point", "n_events")
TEXT_COLUMNS = ("error",)
_SIDECAR_FORMAT = 1


def write_rows(stream, columns: tuple, rows, header: bool = False) -> None:
    writer = csv.writer(stream, lineterminator="\n")
    if header:
        writer.writerow(columns)
    for row in rows:
        writer.writerow(_cell(name, value) for name, value in zip(columns, row))


def _cell(name: str, value) -> str:
    if value is None:
        return ""
    if name in TEXT_COLUMNS or name in INT_COLUMNS:
        return str(value)
    return repr(float(value))


def _parse(name: str, text: str, where: str):
    if name in TEXT_COLUMNS:
        return text
    if text == "":
        return None
    try:
        return int(text) if name in INT_COLUMNS else float(text)
    except ValueError:
        raise ValueError(f"{where}: column {name!r} holds {text!r}, not a number") from None


def _read_log(path: Path, columns: tuple, n_points: int) -> dict:
    """Finished rows of a row log, by point.

    A last line cut short by an interruption is removed; a row with a
    non-finite number (``nan``, ``inf``: written by hand or by another
    program) is not taken, so its point is computed again.
    """
    if not path.exists():
        return {}
    with open(path, "rb+") as stream:
        data = stream.read()
        if data and not data.endswith(b"\n"):
            stream.truncate(data.rfind(b"\n") + 1)
    rows = {}
    with open(path, newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        if header is None:
            return {}
        if tuple(header) != columns:
            raise ValueError(f"{path}: its columns are not those of this sweep; use another `output`")
        for number, record in enumerate(reader, start=2):
            where = f"{path}: line {number}"
            if len(record) != len(columns):
                raise ValueError(f"{where}: {len(record)} fields, expected {len(columns)}")
            values = tuple(_parse(name, text, where) for name, text in zip(columns, record))
            if values[0] is None or not 0 <= values[0] < n_points:
                raise ValueError(f"{where}: point {values[0]!r} is not in this sweep's grid [0, {n_points})")
            if any(isinstance(value, float) and not math.isfinite(value) for value in values):
                continue  # not a row this package writes (it writes empty cells, never NaN): recompute the point
            rows.setdefault(values[0], values)
    return rows


def _sidecar_payload(spec: SweepSpec, fingerprint: str) -> dict:
    from importlib import metadata

    try:
        version = metadata.version("jointdyn")
    except metadata.PackageNotFoundError:
        version = None
    return {"format": _SIDECAR_FORMAT, "fingerprint": fingerprint, "jointdyn_version": version,
            "n_points": spec.n_points, "columns": list(spec.columns), "spec": spec.description()}


def prepare_output(spec: SweepSpec, log: Path, sidecar: Path) -> dict:
    """Check (or create) the sidecar and read back finished rows."""
    fingerprint = spec.fingerprint()
    if sidecar.exists():
        try:
            stored = json.loads(sidecar.read_text(encoding="utf-8")).get("fingerprint")
        except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
            raise ValueError(f"{sidecar}: not a sweep sidecar (unreadable); remove it or use another `output`") from None
        if stored != fingerprint:
            raise ValueError(f"{log} holds a sweep of a different spec (fingerprint {str(stored)[:12]} in {sidecar.name}, "
                             f"this spec {fingerprint[:12]}); refusing to resume: use another `output`, or delete "
                             f"{log.name} and {sidecar.name} to start again")
    elif log.exists() and log.stat().st_size > 0:
        raise ValueError(f"{log} exists without its sidecar {sidecar.name}: it is not a resumable sweep of this spec; "
                         "use another `output` or delete the file")
    else:
        io.write_json(sidecar, _sidecar_payload(spec, fingerprint))
    return _read_log(log, spec.columns, spec.n_points)


def write_parquet(path: Path, table: SweepTable) -> None:
    import pyarrow
    import pyarrow.parquet

    arrays = {}
    for index, name in enumerate(table.columns):
        values = [row[index] for row in table.rows]
        kind = pyarrow.string() if name in TEXT_COLUMNS else pyarrow.int64() if name in INT_COLUMNS \
            else pyarrow.float64()
        arrays[name] = pyarrow.array(values, type=kind)
    sink = pyarrow.BufferOutputStream()
    pyarrow.parquet.write_table(pyarrow.table(arrays), sink)
    output.write(path, sink.getvalue().to_pybytes())


