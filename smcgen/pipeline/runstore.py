"""The runs of a report's scenes, kept on disk between the scenes and the tables.

A case study's tables and plots read its runs (``{(scene, law): SimResult}``) after every scene has
run; holding them all in memory costs ~48 MB per run of a 750 000-sample scene with eight signals
(2 GB for 41 such runs).  :class:`RunStore` is that mapping with the sample arrays written to a folder as ``.npy``
files (column-major, so one signal is one contiguous block) and mapped read-only when a run is
read: a table or plot touches only the signals it uses, and a run's pages are released when the
caller drops it.  The values are the runs' own arrays, unchanged (float64), so every table and plot
is what it is with the runs in memory.
"""
from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping, MutableMapping
from pathlib import Path

import numpy as np

from smcgen.core import diskcache
from smcgen.core.simulate import SimResult

MIN_SPILL_BYTES = 1 << 16  # smaller arrays stay in memory


class StoredRun(SimResult):
    """A run read back from a :class:`RunStore`: its arrays are read-only file mappings, and
    :meth:`diverged` is the value computed when the run was stored (so it reads no arrays)."""

    _diverged: bool = False

    def diverged(self) -> bool:
        return self._diverged


class RunStore(MutableMapping):
    """``{(scene key, law key): SimResult}`` whose large arrays live in ``folder`` (a temporary one
    by default, removed by :meth:`close`).

    Parameters
    ----------
    folder : Path or None
        Where the arrays are written; None: a new temporary folder.
    """

    def __init__(self, folder: Path | None = None):
        self._own = folder is None
        self.folder = Path(tempfile.mkdtemp(prefix="smcgen-runs-")) if folder is None else Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._meta: dict = {}

    def __setitem__(self, key, r: SimResult) -> None:
        self._meta[key] = self.spill(self.folder, r)

    @classmethod
    def spill(cls, folder: Path, r: SimResult) -> tuple:
        """Write ``r``'s arrays into a new sub-folder of ``folder``; returns what :meth:`adopt` takes
        (so a run written by another process joins a store)."""
        d = Path(tempfile.mkdtemp(prefix="run", dir=folder))
        fields, arrays, exo = {}, {}, {}
        for name, v in vars(r).items():
            if name == "exo" and isinstance(v, dict):
                for k, a in v.items():
                    if isinstance(a, np.ndarray) and a.nbytes >= MIN_SPILL_BYTES:
                        exo[k] = cls._save(d / f"exo{len(exo)}.npy", a)
                    else:
                        exo[k] = a
                fields[name] = None
            elif isinstance(v, np.ndarray) and v.nbytes >= MIN_SPILL_BYTES:
                arrays[name] = cls._save(d / f"{name}.npy", v)
            else:
                fields[name] = v
        fields["_diverged"] = bool(r.diverged())
        return fields, arrays, exo

    def adopt(self, key, spilled: tuple) -> None:
        """Add a run :meth:`spill` wrote into this store's folder."""
        self._meta[key] = spilled

    @staticmethod
    def _save(path: Path, a: np.ndarray) -> Path:
        """``a`` as an ``.npy`` file, a 2-D array in column-major order (written column by column:
        no copy of the whole array)."""
        if a.ndim != 2 or a.flags.f_contiguous or a.dtype.hasobject:
            np.save(path, a, allow_pickle=False)
            return path
        with open(path, "wb") as fh:
            np.lib.format.write_array_header_1_0(fh, {"descr": np.lib.format.dtype_to_descr(a.dtype), "fortran_order": True,
                                                      "shape": a.shape})
            for j in range(a.shape[1]):
                np.ascontiguousarray(a[:, j]).tofile(fh)
        return path

    def __getitem__(self, key) -> SimResult:
        fields, arrays, exo = self._meta[key]
        kw = dict(fields)
        for name, path in arrays.items():
            kw[name] = np.load(path, mmap_mode="r", allow_pickle=False)
        kw["exo"] = {k: (np.load(v, mmap_mode="r", allow_pickle=False) if isinstance(v, Path) else v) for k, v in exo.items()}
        init = {k: v for k, v in kw.items() if k in SimResult.__dataclass_fields__}
        r = StoredRun(**init)
        for k, v in kw.items():
            if k not in init:
                setattr(r, k, v)
        return r

    def __delitem__(self, key) -> None:
        fields, arrays, exo = self._meta.pop(key)
        for p in list(arrays.values()) + [v for v in exo.values() if isinstance(v, Path)]:
            p.unlink(missing_ok=True)

    def __iter__(self):
        return iter(self._meta)

    def __len__(self) -> int:
        return len(self._meta)

    def __contains__(self, key) -> bool:
        return key in self._meta

    def close(self) -> None:
        """Forget the runs and remove the folder (when the store created it)."""
        self._meta.clear()
        if self._own:
            shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self) -> "RunStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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
