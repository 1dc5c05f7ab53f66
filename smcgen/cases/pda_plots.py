"""Plots of the PDA case study (matplotlib, Agg backend, no timestamps in the files)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "smcgen"
    return plt


def _dec(t, y, n=4000):
    step = max(1, len(t) // n)
    return t[::step], y[::step]


def panels(path: Path, title: str, rows: list[dict], xlabel: str = "t [s]", sharex: bool = True) -> Path:
    """One figure, one panel per row; a row is {"ylabel", "lines": [(t, y, label, style?)], "yscale"?}."""
    plt = _plt()
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.3 * len(rows) + 0.6), sharex=sharex, squeeze=False)
    for ax, row in zip(axes[:, 0], rows):
        for line in row["lines"]:
            t, y, label = line[:3]
            style = line[3] if len(line) > 3 else {}
            tt, yy = _dec(np.asarray(t), np.asarray(y))
            ax.plot(tt, yy, label=label, linewidth=1.0, **style)
        ax.set_ylabel(row["ylabel"])
        if row.get("yscale"):
            ax.set_yscale(row["yscale"], **row.get("yscale_kw", {}))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return path
