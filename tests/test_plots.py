"""Plots of long, chattering signals (smcgen.pipeline.plots): min/max band, windowed mean, inset of raw samples."""
import numpy as np
import pytest

from smcgen.pipeline import plots


def _signals(n=750_000, Ts=2e-5):
    t = Ts * np.arange(n)
    smooth = np.sin(2 * np.pi * 0.2 * t)
    chatter = 0.5 * np.sin(2 * np.pi * 0.1 * t) + np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # switches every sample
    return t, smooth, chatter


def test_envelope_keeps_every_excursion():
    t, smooth, chatter = _signals()
    tb, lo, hi, mean = plots.envelope(t, chatter, 4000)
    assert len(tb) <= 4000 and lo.min() == chatter.min() and hi.max() == chatter.max()
    assert np.all(hi - lo > 1.9)  # every bin spans the +/-1 switching
    assert np.max(np.abs(mean - 0.5 * np.sin(2 * np.pi * 0.1 * tb))) < 0.01  # the mean is the slow part
    _, slo, shi, _ = plots.envelope(t, smooth, 4000)
    assert plots.chatters(lo, hi) and not plots.chatters(slo, shi)
    # decimation alone (one sample per bin) would show a constant offset: every kept sample has the same sign
    kept = plots.decimate(t, chatter)[1] - 0.5 * np.sin(2 * np.pi * 0.1 * plots.decimate(t, chatter)[0])
    assert np.all(kept > 0.9) or np.all(kept < -0.9)


def test_zoom_window_is_in_the_second_half():
    t, _, chatter = _signals()
    tb, lo, hi, _ = plots.envelope(t, chatter, 4000)
    k0, k1 = plots.zoom_window(t, lo, hi, len(t), 200)
    assert k1 - k0 == 200 and k0 >= len(t) // 2 - 200


def test_chattering_panel_gets_band_and_inset(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    figs = []
    monkeypatch.setattr(plt, "close", lambda fig=None: figs.append(fig))
    t, smooth, chatter = _signals()
    path = plots.time_panels(tmp_path / "p.png", "chattering", [
        {"ylabel": "smooth", "lines": [(t, smooth, "smooth")]},
        {"ylabel": "u", "lines": [(t, chatter, "switching law"), (t, smooth, "smooth law")]},
    ])
    assert path.stat().st_size > 10_000
    (fig,) = figs
    a_smooth, a_chatter = fig.axes[:2]
    assert a_smooth.child_axes == [] and len(a_chatter.child_axes) == 1
    inset = a_chatter.child_axes[0]
    (raw,) = inset.get_lines()  # only the chattering line, 200 raw samples
    assert len(raw.get_xdata()) == 200 and set(np.sign(np.diff(raw.get_ydata()))) == {-1.0, 1.0}
    assert len(a_chatter.collections) >= 1  # the min/max band
    mean_line = a_chatter.get_lines()[0]
    assert np.max(np.abs(mean_line.get_ydata())) < 0.6  # the windowed mean, not the +/-1.5 extremes
    plt.close(fig)


@pytest.mark.parametrize("n", [10, 3999])
def test_short_signals_are_drawn_sample_by_sample(tmp_path, monkeypatch, n):
    import matplotlib.pyplot as plt

    figs = []
    monkeypatch.setattr(plt, "close", lambda fig=None: figs.append(fig))
    t = np.arange(n) * 1e-3
    y = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    plots.time_panels(tmp_path / "s.png", "short", [{"ylabel": "u", "lines": [(t, y, "u")]}])
    ax = figs[0].axes[0]
    assert ax.child_axes == [] and len(ax.get_lines()[0].get_ydata()) == n
    plt.close(figs[0])


def test_tuning_convergence_is_reused_while_its_curves_are_unchanged(tmp_path, monkeypatch):
    from smcgen.pipeline import plots

    monkeypatch.setenv("SMCGEN_CACHE", str(tmp_path / "cache"))
    docs = {"law a": {"tuning": {"history": [{"evaluation": 1, "best": 2.0}, {"evaluation": 2, "best": 1.0}]}}}
    cold = plots.tuning_convergence(tmp_path / "cold" / "conv.png", "title", docs).read_bytes()
    drawn = []
    real = plots.convergence_plot
    monkeypatch.setattr(plots, "convergence_plot", lambda *a, **k: drawn.append(a) or real(*a, **k))
    assert plots.tuning_convergence(tmp_path / "warm" / "conv.png", "title", docs).read_bytes() == cold
    assert drawn == []  # read from the cache
    docs["law a"]["tuning"]["history"][1]["best"] = 0.5
    assert plots.tuning_convergence(tmp_path / "edited" / "conv.png", "title", docs).read_bytes() != cold
    assert len(drawn) == 1  # a changed curve is drawn again
