"""Result tables (Markdown / CSV / JSON) and report folders; plotting lives in :mod:`smcgen.plots`."""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
import numpy as np

from smcgen.core.diskcache import write_atomic

__all__ = ["fmt", "Table", "write_tables", "dump_json"]


def fmt(v, digits: int = 4) -> str:
    """A table cell as text: ``-`` for None, ``yes``/``no``, integers as they are, other numbers to ``digits`` significant digits."""
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


@dataclass
class Table:
    """A result table: key (its CSV file name), title, columns, rows and notes; as Markdown, CSV or JSON-able data."""

    key: str
    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        def cell(v) -> str:  # a literal | would end the cell
            return fmt(v).replace("|", "\\|")

        out = [f"### {self.title}", "", "| " + " | ".join(cell(c) for c in self.columns) + " |", "|" + "---|" * len(self.columns)]
        for r in self.rows:
            out.append("| " + " | ".join(cell(v) for v in r) + " |")
        for n in self.notes:
            out.append("")
            out.append(n)
        return "\n".join(out) + "\n"

    def text(self) -> str:
        cells = [self.columns] + [[fmt(v) for v in r] for r in self.rows]
        widths = [max(len(str(c[i])) for c in cells) for i in range(len(self.columns))]
        lines = [self.title]
        for j, c in enumerate(cells):
            lines.append("  ".join(str(v).ljust(w) for v, w in zip(c, widths)))
            if j == 0:
                lines.append("  ".join("-" * w for w in widths))
        return "\n".join(lines)

    def csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for r in self.rows:
            w.writerow(["" if v is None else v for v in r])
        return buf.getvalue()

    def as_dict(self) -> dict:
        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None if math.isnan(v) else (1e308 if v > 0 else -1e308)
            return v

        return {"key": self.key, "title": self.title, "columns": self.columns,
                "rows": [[clean(v) for v in r] for r in self.rows], "notes": self.notes}


def write_tables(tables: list[Table], out_dir: Path) -> list[Path]:
    """Every table as ``<key>.csv`` in ``out_dir`` (created); returns the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for t in tables:
        p = out_dir / f"{t.key}.csv"
        write_atomic(p, t.csv())
        paths.append(p)
    return paths


def dump_json(obj, path: Path | None = None) -> str:
    """``obj`` as indented JSON (NumPy numbers and arrays as plain JSON), also written to ``path`` when given."""
    s = json.dumps(obj, indent=2, sort_keys=False, default=_default)
    if path is not None:
        write_atomic(Path(path), s + "\n")
    return s


def _default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o).__name__)
