"""Measured hysteresis loops as CSV files.

Format: a header line ``amplitude,displacement,force`` (the three columns in
any order, names case-insensitive), then one row per sample. UTF-8 text,
with or without a byte-order mark, line ends LF or CRLF (as spreadsheets
save it). Consecutive rows
with the same ``amplitude`` form one loop, sampled once around in the order
measured and closed (the last row repeats the first). Blank lines and lines
starting with ``#`` are ignored. Units are the user's (length, length, force),
consistent with the rest of the model. Every loop is checked with
:func:`jointdyn.joints.describing.check_loop`; at least 2 amplitudes.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from jointdyn.joints import describing

#: Column names, in the order :func:`write_loops_csv` writes them.
COLUMNS = ("amplitude", "displacement", "force")


def _labelled(loops) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """``[(amplitude, displacement, force)]`` sorted by amplitude, every loop checked."""
    if isinstance(loops, Mapping):
        items = list(loops.items())
    else:
        items = [(None, loop) for loop in loops]
    labelled = []
    for index, (label, loop) in enumerate(items):
        where = f"loop {index}" if label is None else f"loop at amplitude {label!r}"
        try:
            displacement, force = loop
            displacement, force = describing.check_loop(displacement, force, label)
        except (TypeError, ValueError) as error:
            raise type(error)(f"`loops`, {where}: {error}") from None
        amplitude = describing.loop_amplitude(displacement) if label is None else float(label)
        labelled.append((amplitude, displacement, force))
    labelled.sort(key=lambda item: item[0])
    return labelled


def _check_amplitudes(amplitudes: list[float], where: str) -> None:
    if len(amplitudes) < 2:
        raise ValueError(f"{where} must hold loops at 2 or more amplitudes, got {len(amplitudes)}")
    for low, high in zip(amplitudes[:-1], amplitudes[1:]):
        if repr(low) == repr(high):
            raise ValueError(f"{where}: two loops have the same amplitude {low!r}; keep one loop per amplitude")


def write_loops_csv(path, loops) -> None:
    """Write hysteresis loops to a CSV file (format in the module docstring).

    Parameters
    ----------
    path : str or Path
        File to write (overwritten).
    loops : sequence of (displacement, force), or mapping amplitude -> (displacement, force)
        Closed loops (length, force), at least 2 amplitudes. A sequence's
        loops are labelled with their half peak-to-peak displacement.
        Values are written with 17 significant digits, so reading the file
        back gives the same numbers.

    Raises
    ------
    ValueError
        For loops that :func:`read_loops_csv` would reject.
    """
    labelled = _labelled(loops)
    _check_amplitudes([item[0] for item in labelled], "`loops`")
    with open(path, "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(COLUMNS)
        for amplitude, displacement, force in labelled:
            for x, f in zip(displacement, force):
                writer.writerow((repr(float(amplitude)), repr(float(x)), repr(float(f))))


def _parse(text: str, column: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{where}: `{column}` is not a number: {text.strip()!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{where}: `{column}` must be finite, got {text.strip()!r}")
    return value


def read_loops_csv(path) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Read hysteresis loops from a CSV file (format in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    dict
        ``{amplitude: (displacement, force)}`` in increasing amplitude
        (length: (length, force) arrays), the form
        :meth:`jointdyn.joints.measured.MeasuredJoint.from_loops` takes.

    Raises
    ------
    ValueError
        Naming the file, the line or loop, and the requirement: missing,
        unknown or repeated columns, a row without three fields, a value that
        is not a finite number, an amplitude that is not positive, the rows
        of one amplitude not consecutive, fewer than 2 amplitudes, or a loop
        that fails :func:`jointdyn.joints.describing.check_loop` (too few
        points, not closed, amplitude not half its peak-to-peak displacement).
    """
    name = str(Path(path))
    if Path(path).is_dir():
        raise ValueError(f"{name}: is a directory, not a loops CSV file")
    try:
        with open(path, newline="", encoding="utf-8-sig") as stream:  # -sig: a byte-order mark (Excel) is dropped
            rows = [
                (number, row)
                for number, row in enumerate(csv.reader(stream), start=1)
                if row and any(cell.strip() for cell in row) and not row[0].lstrip().startswith("#")
            ]
    except UnicodeDecodeError as error:
        raise ValueError(f"{name}: not a UTF-8 text file ({error.reason} at byte {error.start})") from None
    if not rows:
        raise ValueError(f"{name}: the file is empty; expected a header {','.join(COLUMNS)}")
    header_line, header = rows[0]
    names = [cell.strip().lower() for cell in header]
    missing = [column for column in COLUMNS if column not in names]
    unknown = [cell for cell in names if cell not in COLUMNS]
    if missing or unknown or len(names) != len(COLUMNS):
        problems = []
        if missing:
            problems.append(f"missing column(s) {missing}")
        if unknown:
            problems.append(f"unknown column(s) {unknown}")
        if not missing and not unknown:
            problems.append("repeated column(s)")
        raise ValueError(
            f"{name}, line {header_line}: the header must name the columns {','.join(COLUMNS)}, "
            f"got {header!r}: {'; '.join(problems)}"
        )
    position = {column: names.index(column) for column in COLUMNS}
    groups: list[tuple[float, list[int], list[float], list[float]]] = []
    seen: set[float] = set()
    for number, row in rows[1:]:
        where = f"{name}, line {number}"
        if len(row) != len(COLUMNS):
            raise ValueError(f"{where}: expected {len(COLUMNS)} fields ({','.join(COLUMNS)}), got {len(row)}")
        amplitude, x, f = (_parse(row[position[column]], column, where) for column in COLUMNS)
        if amplitude <= 0.0:
            raise ValueError(f"{where}: `amplitude` must be positive, got {amplitude!r}")
        if not groups or groups[-1][0] != amplitude:
            if amplitude in seen:
                raise ValueError(
                    f"{where}: the rows of amplitude {amplitude!r} must be consecutive (one block per loop)"
                )
            seen.add(amplitude)
            groups.append((amplitude, [], [], []))
        groups[-1][1].append(number)
        groups[-1][2].append(x)
        groups[-1][3].append(f)
    if len(groups) < 2:
        raise ValueError(f"{name}: needs loops at 2 or more amplitudes, found {len(groups)}")
    loops = {}
    for amplitude, numbers, x, f in groups:
        try:
            loops[amplitude] = describing.check_loop(x, f, amplitude)
        except ValueError as error:
            raise ValueError(
                f"{name}, loop at amplitude {amplitude!r} (lines {numbers[0]}-{numbers[-1]}): {error}"
            ) from None
    amplitudes = sorted(loops)
    _check_amplitudes(amplitudes, name)
    return {amplitude: loops[amplitude] for amplitude in amplitudes}
