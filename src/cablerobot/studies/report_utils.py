"""Small helpers for study reports: CSV files, JSON summaries and markdown tables.

They know nothing about robots; studies build rows and dictionaries and hand them here.
Missing values are written as empty CSV cells and JSON ``null``; NaN is never written.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablerobot.atomic import atomic_path, atomic_write_text

__all__ = ["format_number", "markdown_table", "to_jsonable", "write_csv", "write_json"]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and paths to plain JSON types.

    Non-finite floats become ``None`` (JSON ``null``), so a summary never holds NaN.

    Examples
    --------
    >>> import numpy as np
    >>> to_jsonable({"a": np.float64(1.5), "b": np.array([1, 2]), "c": float("nan")})
    {'a': 1.5, 'b': [1, 2], 'c': None}
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer | int):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` (see :func:`to_jsonable`) as indented JSON, atomically; returns the path."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")


def _cell(value: Any, digits: int) -> str:
    if value is None:
        return ""
    if isinstance(value, np.bool_ | bool):
        return "1" if value else "0"
    if isinstance(value, np.integer | int):
        return str(int(value))
    if isinstance(value, np.floating | float):
        f = float(value)
        return "" if not math.isfinite(f) else f"{f:.{digits}g}"
    return str(value)


def write_csv(
    path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]], digits: int = 12
) -> Path:
    """Write a CSV file with a header row.

    Parameters
    ----------
    path : str or Path
    header : sequence of str
    rows : iterable of sequences
        Each row as long as ``header``. ``None`` and non-finite floats become empty
        cells, booleans ``1``/``0``, floats ``digits`` significant digits.
    digits : int

    Raises
    ------
    ValueError
        If a row's length differs from the header's.
    """
    p = Path(path)
    width = len(header)
    with atomic_path(p) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for k, row in enumerate(rows):
            if len(row) != width:
                raise ValueError(f"CSV row {k} has {len(row)} cells, header has {width}")
            writer.writerow([_cell(v, digits) for v in row])
    return p


def format_number(value: Any, digits: int = 4) -> str:
    """A short string for a table cell (``-`` for missing values).

    Examples
    --------
    >>> format_number(0.000123456), format_number(None), format_number(12345.678)
    ('0.0001235', '-', '1.235e+04')
    """
    if value is None:
        return "-"
    if isinstance(value, np.bool_ | bool):
        return "yes" if value else "no"
    if isinstance(value, np.integer | int):
        return str(int(value))
    if isinstance(value, np.floating | float):
        f = float(value)
        return "-" if not math.isfinite(f) else f"{f:.{digits}g}"
    return str(value)


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]], digits: int = 4) -> str:
    """A GitHub markdown table.

    Examples
    --------
    >>> print(markdown_table(["a", "b"], [[1, 0.5], ["x", None]]))
    | a | b |
    |---|---|
    | 1 | 0.5 |
    | x | - |
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(format_number(v, digits) for v in row) + " |")
    return "\n".join(lines)
