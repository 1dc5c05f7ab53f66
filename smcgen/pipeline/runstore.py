"""The runs of a report's scenes, kept on disk between the scenes and the tables.

A case study's tables and plots read its runs (``{(scene, law): SimResult}``) after every scene has
run; holding them all in memory costs ~48 MB per run of a 750 000-sample scene with eight signals
(2 GB for 41 such runs).  :class:`CachedRuns` is that mapping read from the result cache, whose sample
arrays are ``.npy`` files (column-major, so one signal is one contiguous block, :func:`frozen`) mapped
read-only when a run is read: a table or plot touches only the signals it uses, and a run's pages are
released when the caller drops it.  The values are the runs' own arrays, unchanged (float64), so every table and plot
is what it is with the runs in memory.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from smcgen.core import diskcache
from smcgen.core.simulate import SimResult

__all__ = ["StoredRun", "frozen", "CachedRuns"]


class StoredRun(SimResult):
    """A run read back from the result cache (:class:`CachedRuns`): its arrays are read-only file mappings,
    and :meth:`diverged` is the value computed when the run was stored (so it reads no arrays)."""

    _diverged: bool = False

    def diverged(self) -> bool:
        return self._diverged


def frozen(r: SimResult) -> StoredRun:
    """``r`` as a :class:`StoredRun` for the result cache: 2-D arrays in column-major order (one signal
    is one contiguous block of the mapped file), :meth:`~StoredRun.diverged` computed now."""
    fields = {k: (np.asfortranarray(v) if isinstance(v, np.ndarray) and v.ndim == 2 else v) for k, v in vars(r).items()}
    init = {k: v for k, v in fields.items() if k in SimResult.__dataclass_fields__}
    s = StoredRun(**init)
    for k, v in fields.items():
        if k not in init:
            setattr(s, k, v)
    s._diverged = bool(r.diverged())
    return s


class CachedRuns(Mapping):
    """``{(scene key, law key): SimResult}`` read from the result cache (:func:`smcgen.core.diskcache.lookup`,
    kind ``"runs"``), each run mapped when it is read and released when the caller drops it.

    Parameters
    ----------
    keys : dict
        ``{(scene key, law key): cache key}`` in the order the runs are listed.
    recompute : callable
        ``recompute((scene key, law key)) -> SimResult``: a run whose entry is missing or fails its
        SHA-256 check (it is computed again and stored).
    """

    def __init__(self, keys: dict, recompute):
        self._keys = dict(keys)
        self._recompute = recompute

    def __getitem__(self, k) -> SimResult:
        key = self._keys[k]
        hit, r = diskcache.lookup("runs", key)
        if hit:
            return r
        r = frozen(self._recompute(k))
        diskcache.store("runs", key, r, arrays=True)
        return r

    def __iter__(self):
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)

    def __contains__(self, k) -> bool:
        return k in self._keys
