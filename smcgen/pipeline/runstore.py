"""The runs of a report's scenes, kept on disk between the scenes and the tables.

A case study's tables and plots read its runs (``{(scene, law): SimResult}``) after every scene has
run; holding them all in memory costs ~48 MB per run of a 750 000-sample scene with eight signals
(2 GB for 41 such runs).  :class:`CachedRuns` is that mapping read from the result cache, whose sample
arrays are ``.npy`` files (column-major, so one signal is one contiguous block, :func:`frozen`) mapped
read-only when a run is read: a table or plot touches only the signals it uses, and a run's pages are
released when the caller drops it.  The values are the runs' own arrays, unchanged (float64), so every table and plot
is what it is with the runs in memory.

A table cell or plot usually reads a few numbers or one scene's runs: :func:`summarize` and
:func:`scene_files` store such results in the result cache (kinds ``"summaries"`` and ``"plots"``)
under the key of the runs they read, the code that computes them (``code``: the case study's code
except its laws' modules, :class:`CachedRuns`) and their arguments, so the tables of a case whose one
law was edited read every other run's summaries and plots from the cache, not its samples.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from smcgen.core import diskcache
from smcgen.core.simulate import SimResult

from . import sections

__all__ = ["StoredRun", "frozen", "CachedRuns", "summarize", "scene_files"]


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
    code : str
        Digest of the code the summaries and plots of these runs are computed by, beside the modules of
        their functions (:func:`summarize`): part of every summary's key.
    skip : tuple of str
        Modules left out of a summary function's code digest (:func:`smcgen.pipeline.sections.closure_digest`):
        the case's laws' modules, whose effect on a run is in the run's key.

    Attributes
    ----------
    counts : dict
        ``{"computed": n, "reused": m}``: the summaries and plot sets computed and read from the cache.
    """

    def __init__(self, keys: dict, recompute, code: str = "", skip: tuple[str, ...] = ()):
        self._keys = dict(keys)
        self._recompute = recompute
        self._code = code
        self._skip = tuple(sorted(skip))
        self.counts = {"computed": 0, "reused": 0}
        self._closures = {}

    def digest(self, what: str, ks, fn, parts) -> str:
        """The cache key of ``fn`` (module, name and the code it reaches except :attr:`skip`) applied to
        runs ``ks`` with the argument identities ``parts``."""
        code = self._closures.get(fn.__module__)
        if code is None:  # once per module and report section: the files do not change while it is computed
            code = self._closures[fn.__module__] = sections.closure_digest(fn.__module__, self._skip)
        return diskcache.key_digest(what, [self._keys[k] for k in ks], self._code, fn.__module__, fn.__qualname__,
                                    code, list(parts))

    def cached(self, kind: str, key: str, compute):
        """``compute()`` stored in the result cache under ``key`` (``kind``), or read from it; counted."""
        hit, value = diskcache.lookup(kind, key)
        if hit:
            self.counts["reused"] += 1
            return value
        value = compute()
        diskcache.store(kind, key, value)
        self.counts["computed"] += 1
        return value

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


def summarize(runs, k, fn, *args, key=None):
    """``fn(runs[k], *args)``, or None when ``runs`` has no run ``k``.

    With :class:`CachedRuns` the value is kept in the result cache under the run's key, ``fn``'s code
    (:meth:`CachedRuns.digest`) and the arguments (``repr(args)``, or ``key`` when given: what the
    arguments depend on, for arguments without a stable ``repr``), so the run's samples are read only
    the first time.  ``fn`` must depend on nothing but the run, its arguments and the code its module
    reaches, and return a small picklable value (numbers, a row).

    Parameters
    ----------
    runs : Mapping
        ``{(scene key, law key): SimResult}``: a :class:`CachedRuns` or any mapping (then nothing is kept).
    k : tuple
        ``(scene key, law key)`` of the run.
    fn : callable
        ``fn(run, *args)``, a module-level function or method (its module and name are part of the key).
    *args
        Arguments of ``fn``.
    key : sequence of str, optional
        What ``args`` depend on, in place of their ``repr``.
    """
    if k not in runs:
        return None
    if not isinstance(runs, CachedRuns):
        return fn(runs[k], *args)
    parts = [repr(a) for a in args] if key is None else list(key)
    return runs.cached("summaries", runs.digest("run summary", [k], fn, parts), lambda: fn(runs[k], *args))


def scene_files(runs, ks, fn, out_dir: Path, *args, key=None) -> list[Path]:
    """``fn(runs, out_dir, *args)``, a function of the runs ``ks`` only that writes files into ``out_dir``
    and returns their paths (one scene's plots).

    With :class:`CachedRuns` the files' bytes are kept in the result cache (:func:`summarize`'s key, over
    the runs ``ks`` of ``runs``) and written again from it.

    Parameters
    ----------
    runs : Mapping
        ``{(scene key, law key): SimResult}`` (:func:`summarize`).
    ks : iterable of tuple
        The runs ``fn`` reads (those ``runs`` has are part of the key).
    fn : callable
        ``fn(runs, out_dir, *args) -> paths``, writing each file under ``out_dir``.
    out_dir : Path
        Folder of the files.
    *args
        Arguments of ``fn``.
    key : sequence of str, optional
        What ``args`` depend on, in place of their ``repr``.
    """
    out_dir = Path(out_dir)
    if not isinstance(runs, CachedRuns):
        return list(fn(runs, out_dir, *args))
    ks = [k for k in ks if k in runs]
    parts = [repr(a) for a in args] if key is None else list(key)

    def compute():
        return [(Path(p).relative_to(out_dir).as_posix(), Path(p).read_bytes()) for p in fn(runs, out_dir, *args)]

    paths = []
    for name, blob in runs.cached("plots", runs.digest("scene files", ks, fn, parts), compute):
        path = out_dir / name  # written again when computed now: the same bytes
        path.parent.mkdir(parents=True, exist_ok=True)
        diskcache.write_atomic(path, blob)
        paths.append(path)
    return paths
