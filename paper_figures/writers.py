"""Atomic writers of the figures' data files: JSON, CSV and Markdown tables (a kill never leaves half a file)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from desim_uav.atomic import atomic_write_text


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, obj: Any) -> Path:
    return atomic_write_text(path, json.dumps(_plain(obj), indent=2, sort_keys=True) + "\n")


def write_csv(path: Path, columns: dict[str, Any]) -> Path:
    """Columns of equal length as a CSV with a header row."""
    cols = [np.asarray(v).tolist() for v in columns.values()]
    return write_rows(path, list(columns), [list(row) for row in zip(*cols, strict=True)])


def write_rows(path: Path, header: list[str], rows: list[list[Any]]) -> Path:
    """A CSV with a header row; floats with 8 significant digits."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([f"{v:.8g}" if isinstance(v, (float, np.floating)) else v for v in row])
    return atomic_write_text(path, buf.getvalue())


def write_markdown(path: Path, header: list[str], rows: list[list[Any]], note: str = "") -> Path:
    """A Markdown table; a '|' inside a cell is escaped, so P(w | S) stays one cell."""
    def cell(c: Any) -> str:
        return str(c).replace("|", "\\|")

    lines = ["| " + " | ".join(map(cell, header)) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(map(cell, row)) + " |" for row in rows]
    text = "\n".join(lines) + "\n"
    if note:
        text += "\n" + note.strip() + "\n"
    return atomic_write_text(path, text)
