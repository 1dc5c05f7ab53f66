"""Plotting (matplotlib, Agg backend) kept apart from computation."""
from __future__ import annotations

import hashlib
import warnings
from importlib.metadata import version as _version
from pathlib import Path

import numpy as np

from smcgen.core import diskcache

__all__ = ["decimate", "envelope", "MEAN_BINS", "CHATTER_BAND", "chatters", "zoom_window", "time_panels",
           "FINITE_COST", "best_so_far", "tuning_convergence", "convergence_plot"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def decimate(t, *ys, max_points: int = 4000):
    """One sample in every ``ceil(len(t) / max_points)``, as new arrays (a plotted line keeps no
    reference to the run's full arrays)."""
    step = max(1, int(np.ceil(len(t) / max_points)))
    return (np.array(np.asarray(t)[::step]),) + tuple(np.array(np.asarray(y)[::step]) for y in ys)


def envelope(t, y, max_points: int = 4000):
    """``(t_bin, lo, hi, mean)`` of ``y`` over at most ``max_points`` consecutive bins of samples.

    Each bin's minimum and maximum keep every excursion of the signal (decimation picks one sample
    per bin, so a signal that switches every sample shows as a random subset or a solid band); the
    mean is what a chattering control applies on average (its equivalent value).
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = len(t)
    step = max(1, int(np.ceil(n / max_points)))
    nb = int(np.ceil(n / step))
    pad = nb * step - n
    yy = np.concatenate([y, np.full(pad, np.nan)]).reshape(nb, step)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bins of a diverged run
        lo, hi, mean = np.nanmin(yy, axis=1), np.nanmax(yy, axis=1), np.nanmean(yy, axis=1)
    return np.array(t[::step]), lo, hi, mean


MEAN_BINS = 10  # the mean line of a chattering signal averages this many envelope bins
CHATTER_BAND = 0.02  # a line "chatters" when its median bin band exceeds this share of its range


def chatters(lo, hi) -> bool:
    """Whether a signal's bins (:func:`envelope`) are wide: a median band above
    :data:`CHATTER_BAND` of the signal's range (a smooth signal changes little within a bin)."""
    ok = np.isfinite(lo) & np.isfinite(hi)
    if ok.sum() < 10:
        return False
    rng = float(np.max(hi[ok]) - np.min(lo[ok]))
    return rng > 0 and float(np.median(hi[ok] - lo[ok])) > CHATTER_BAND * rng


def zoom_window(t, lo, hi, n_samples: int, window: int) -> tuple[int, int]:
    """Sample range ``[k0, k1)`` of a short window where the band is typical: the bin of median
    band width in the second half of the run (past the transient)."""
    nb = len(lo)
    half = np.arange(nb // 2, nb)
    band = (hi - lo)[half]
    ok = np.isfinite(band)
    b = int(half[ok][np.argsort(band[ok])[ok.sum() // 2]]) if ok.any() else nb - 1
    centre = int(round(b * n_samples / max(nb, 1)))
    k0 = max(0, min(n_samples - window, centre - window // 2))
    return k0, min(n_samples, k0 + window)


def time_panels(path: Path, title: str, panels: list[dict], xlabel: str = "t [s]", sharex: bool = True,
                panel_height: float = 2.6, extra_height: float = 0.0, dpi: int = 90, max_points: int = 4000,
                zoom_samples: int = 200) -> Path:
    """One figure, one panel per entry: {'ylabel', 'lines': [(t, y, label, style?)], 'ylim'?, 'yscale'?}.

    Long signals are drawn as a min/max envelope per bin (at most ``max_points`` bins) with the
    mean over windows of 10 bins as the line, so a law that switches every sample (sliding-mode
    chattering) shows its band and its average instead of a solid block; a panel with such lines
    gets an inset of ``zoom_samples`` raw samples of them (a typical window of the run's second
    half, marked on the axes), where the switching itself is visible.  Signals that do not chatter
    are drawn as before (one sample per bin).
    """
    plt = _plt()
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, panel_height * len(panels) + extra_height), sharex=sharex,
                             squeeze=False)
    for ax, pan in zip(axes[:, 0], panels):
        zoom = None  # sample window of the inset (raw samples of every line)
        note = ""
        drawn = []
        for line in pan["lines"]:
            t, y, label = line[:3]
            style = line[3] if len(line) > 3 else {}
            tb, lo, hi, _ = envelope(t, y, max_points)
            if len(tb) < len(t) and chatters(lo, hi):
                # the band: every excursion; the line: the mean over windows 10 bins long (the average a
                # chattering control applies, steady even when the chattering is a slower limit cycle)
                tm, _, _, mean = envelope(t, y, max(1, max_points // MEAN_BINS))
                dt_w = (tm[1] - tm[0]) if len(tm) > 1 else 0.0
                (h,) = ax.plot(tm + 0.5 * dt_w, mean, label=label, linewidth=1.0, **style)
                ax.fill_between(tb, lo, hi, color=h.get_color(), alpha=0.2, linewidth=0)
                note = f"lines: mean over {_seconds(dt_w)} windows; shaded: min-max of the samples"
                if zoom is None:
                    zoom = zoom_window(t, lo, hi, len(t), min(zoom_samples, len(t)))
                drawn.append((np.asarray(t), np.asarray(y), h, style))  # the inset shows the chattering lines
            else:
                tt, yy = decimate(t, y, max_points=max_points)
                (h,) = ax.plot(tt, yy, label=label, linewidth=1.0, **style)
        ax.set_ylabel(pan["ylabel"])
        if pan.get("ylim"):
            ax.set_ylim(*pan["ylim"])
        if pan.get("yscale"):
            ax.set_yscale(pan["yscale"], **pan.get("yscale_kw", {}))
        ax.grid(True, alpha=0.3)
        if zoom is not None:
            _inset(ax, drawn, *zoom)
            ax.text(0.01, 0.02, note, transform=ax.transAxes, fontsize=6, color="0.3", va="bottom")
        ax.legend(fontsize=7, loc="upper left" if zoom is not None else "best")
    axes[-1, 0].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=10)
    _margins(fig, len(panels))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return path


def _margins(fig, n_panels: int) -> None:
    """Fixed margins in inches (0.9 left, 0.2 right, 0.5 above the first panel for the title,
    0.55 below the last for the time axis, 0.45 between panels): the figure is laid out without the
    extra drawing pass of ``tight_layout``."""
    w, h = fig.get_size_inches()
    panel = max((h - 0.5 - 0.55 - 0.45 * (n_panels - 1)) / n_panels, 0.3)
    fig.subplots_adjust(left=0.9 / w, right=1.0 - 0.2 / w, top=1.0 - 0.5 / h, bottom=0.55 / h, hspace=0.45 / panel)


def _seconds(v: float) -> str:
    return f"{v * 1e3:.3g} ms" if v < 1.0 else f"{v:.3g} s"


def _inset(ax, drawn, k0: int, k1: int) -> None:
    """An inset of the raw samples ``k0 .. k1`` of the panel's chattering lines (same colours), its
    time axis in milliseconds from the window's start; the window is marked on the panel."""
    axins = ax.inset_axes([0.62, 0.55, 0.36, 0.4])
    t0 = drawn[0][0]
    ys = []
    for t, y, h, style in drawn:
        if len(t) < k1:
            continue
        st = {k: v for k, v in style.items() if k in ("linestyle",)}
        axins.plot((t[k0:k1] - t0[k0]) * 1e3, np.array(y[k0:k1]), color=h.get_color(), linewidth=0.7, drawstyle="steps-post", **st)
        ys.append(y[k0:k1])
    if not ys:
        axins.remove()
        return
    lo = min(float(np.nanmin(v)) for v in ys)
    hi = max(float(np.nanmax(v)) for v in ys)
    if np.isfinite(lo) and np.isfinite(hi):
        pad = 0.05 * (hi - lo) if hi > lo else 1.0
        axins.set_ylim(lo - pad, hi + pad)
        ax.axvspan(float(t0[k0]), float(t0[k1 - 1]), color="0.3", alpha=0.25, linewidth=0)
    axins.tick_params(labelsize=6)
    axins.set_title(f"{k1 - k0} samples from t = {t0[k0]:.4g} s [ms]", fontsize=6)
    axins.grid(True, alpha=0.3)


FINITE_COST = 1e14  # a tuning cost below this is an admissible run's; penalties (smcgen tune) lie above


def best_so_far(history: list[dict]) -> tuple[list[int], list[float]]:
    """(evaluation number, best admissible cost so far) along a tuning history (``tuning.history`` of tuned.json)."""
    xs, ys = [], []
    for h in history:
        if h.get("evaluation") and h.get("best") is not None and h["best"] < FINITE_COST:
            xs.append(h["evaluation"])
            ys.append(h["best"])
    return xs, ys


def tuning_convergence(path: Path, title: str, docs: dict) -> Path:
    """One convergence plot of several tuning results ``{label: tuned.json document}``.

    The PNG is kept in the result cache (kind ``"plots"``) under its curves, title, file name, the source of
    this module and Matplotlib's version: a report whose tuned gains did not change writes the stored bytes.
    """
    path = Path(path)
    curves = [(label, *best_so_far(doc["tuning"]["history"])) for label, doc in docs.items()]
    key = diskcache.key_digest("tuning convergence", path.name, title, repr(curves),
                               hashlib.sha256(Path(__file__).read_bytes()).hexdigest(), _version("matplotlib"))
    hit, blob = diskcache.lookup("plots", key)
    if hit:
        path.parent.mkdir(parents=True, exist_ok=True)
        diskcache.write_atomic(path, blob)
        return path
    convergence_plot(path, title, curves)
    diskcache.store("plots", key, path.read_bytes())
    return path


def convergence_plot(path: Path, title: str, curves: list[tuple], ylabel: str = "best cost so far", dpi: int = 90) -> Path:
    """Best cost so far against evaluations: ``curves`` = ``[(label, evaluations, best costs)]`` (log y when positive)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    positive = True
    for label, xs, ys in curves:
        if len(xs):
            ax.step(xs, ys, where="post", label=label, linewidth=1.2)
            positive = positive and min(ys) > 0
    if positive and any(len(c[1]) for c in curves):
        ax.set_yscale("log")
    ax.set_xlabel("evaluations (admissible parameter sets simulated)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return path
