"""Performance metrics, each as its paper defines it."""
from __future__ import annotations

import numpy as np

__all__ = ["mse", "mae", "rmse", "aae", "max_abs", "isd", "rise_time", "settling_time", "chattering"]


def mse(e) -> float:
    """Mean squared error (1/n) sum e_i^2 ."""
    e = np.asarray(e, dtype=float)
    return float(np.mean(e * e))


def mae(e) -> float:
    """Mean absolute error (1/n) sum |e_i| ."""
    return float(np.mean(np.abs(np.asarray(e, dtype=float))))


def rmse(e) -> float:
    """Root-mean-square error ."""
    return float(np.sqrt(mse(e)))


def aae(e) -> float:
    """Average absolute error , the same as :func:`mae`."""
    return mae(e)


def max_abs(e) -> float:
    """Maximum absolute error ."""
    return float(np.max(np.abs(np.asarray(e, dtype=float))))


def isd(e, Ts: float) -> float:
    """Integral of the squared deviation, Ts sum e_i^2 (ISD)."""
    e = np.asarray(e, dtype=float)
    return float(Ts * np.sum(e * e))


def rise_time(t, y, final: float, lo: float = 0.1, hi: float = 0.9) -> float:
    """Time from the first crossing of lo*final to the first crossing of hi*final (NaN if never)."""
    t = np.asarray(t)
    y = np.asarray(y)
    a = np.flatnonzero(y >= lo * final)
    b = np.flatnonzero(y >= hi * final)
    if a.size == 0 or b.size == 0:
        return float("nan")
    return float(t[b[0]] - t[a[0]])


def settling_time(t, x, tol: float) -> float:
    """First time after which |x| stays <= tol for the rest of the record (NaN if it never does)."""
    x = np.abs(np.asarray(x, dtype=float))
    bad = np.flatnonzero(~(x <= tol))
    if bad.size == 0:
        return float(np.asarray(t)[0])
    if bad[-1] == x.size - 1:
        return float("nan")
    return float(np.asarray(t)[bad[-1] + 1])


def chattering(u) -> float:
    """Mean absolute sample-to-sample change of a control signal (a chattering indicator)."""
    u = np.asarray(u, dtype=float)
    return float(np.mean(np.abs(np.diff(u)))) if u.size > 1 else 0.0
