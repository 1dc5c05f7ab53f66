"""The private on-disk cache (``$SMCGEN_CACHE``, default ``~/.cache/smcgen``) and the cache of
symbolic analyses in it.

The compiled closed loops (:mod:`smcgen.codegen.build`) and the results of expensive symbolic
analyses (SymPy work such as the inverse-system decoupling analysis, rendered equation images) are
kept in one folder.  smcgen loads compiled code and unpickles analysis results from it, so the
folder, its entries and their files must be owned by the current user and not writable by others
(:func:`private`, else :class:`CacheError`, exit code 2), and every entry carries the SHA-256 of
its content, checked before it is used (a truncated or replaced file is recomputed, never loaded).

:func:`cached` computes a value once per key: the key is the SHA-256 of the caller's description
of everything the value depends on (the model's and the law's symbolic definitions, the source
of the module that computes it, the library versions), so a changed model, law or analysis code
gets a new entry.  Writes are atomic (a unique temporary file renamed into place), so concurrent
processes computing the same key do not collide.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
import stat
import tempfile
from pathlib import Path
from typing import Callable, TypeVar

from smcgen.core.params import SmcgenError

T = TypeVar("T")


class CacheError(SmcgenError):
    """The cache folder is not private to the current user (exit code 2)."""

    exit_code = 2


def sha256_file(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def private(path: Path, what: str) -> None:
    """Refuse ``path`` (not followed if a link) unless it is owned by this user and not writable by others.

    Parameters
    ----------
    path : Path
        A cache folder, entry or file.
    what : str
        How the error message names it (``"build cache"``, ``"analysis cache file"``).
    """
    st = os.lstat(path)
    me = os.geteuid()
    if stat.S_ISLNK(st.st_mode):
        raise CacheError(f"{what} {path} is a symbolic link: smcgen loads no compiled code or cached analysis through it; "
                         "remove it")
    if st.st_uid != me:
        raise CacheError(f"{what} {path} is owned by uid {st.st_uid}, not by you (uid {me}): smcgen loads no compiled "
                         f"code another user could have written; remove it or set SMCGEN_CACHE to a folder of your own")
    if st.st_mode & 0o022:
        raise CacheError(f"{what} {path} is writable by other users (mode {stat.S_IMODE(st.st_mode):04o}): smcgen loads "
                         f"no compiled code from it; 'chmod go-w {path}' or set SMCGEN_CACHE to a folder of your own")


def cache_dir() -> Path:
    """The cache folder (``$SMCGEN_CACHE``, default ``~/.cache/smcgen``), created private (0700).

    Raises :class:`CacheError` unless it is a folder owned by the current user and not writable by
    others: smcgen loads compiled code from it.
    """
    d = Path(os.environ.get("SMCGEN_CACHE") or Path.home() / ".cache" / "smcgen").resolve()
    try:
        d.mkdir(parents=True, exist_ok=True, mode=0o700)
    except FileExistsError:
        raise CacheError(f"build cache {d} (SMCGEN_CACHE) is a file, not a folder; set SMCGEN_CACHE to a folder of your own") from None
    except OSError as exc:
        raise CacheError(f"cannot create the build cache {d} (SMCGEN_CACHE): {exc.strerror or exc}") from None
    if not d.is_dir():
        raise CacheError(f"build cache {d} (SMCGEN_CACHE) is a file, not a folder; set SMCGEN_CACHE to a folder of your own")
    private(d, "build cache")
    return d


@functools.lru_cache(maxsize=None)
def _file_bytes(path: str) -> bytes:
    return Path(path).read_bytes()  # a module's source, read once per process


def source_digest(*modules) -> str:
    """SHA-256 of the source files of ``modules`` (module objects): part of a cache key, so an
    edited analysis is recomputed.  Each file is read once per process."""
    h = hashlib.sha256()
    for m in modules:
        path = getattr(m, "__file__", None)
        h.update((getattr(m, "__name__", "") + "\0").encode())
        if path:
            h.update(_file_bytes(path))
    return h.hexdigest()


def key_digest(*parts) -> str:
    """SHA-256 (hex) of ``parts`` (strings or bytes; anything else by ``repr``), each length-prefixed."""
    h = hashlib.sha256()
    for p in parts:
        b = p if isinstance(p, bytes) else (p if isinstance(p, str) else repr(p)).encode()
        h.update(str(len(b)).encode() + b":" + b)
    return h.hexdigest()


def _load(folder: Path, key: str):
    """The cached value of ``key``, or a miss (``(False, None)``); an entry whose digest does not
    match its manifest is a miss."""
    data, man = folder / f"{key}.pickle", folder / f"{key}.json"
    try:
        os.lstat(data)
        os.lstat(man)
    except FileNotFoundError:
        return False, None
    private(data, "analysis cache file")
    private(man, "analysis cache file")
    try:
        meta = json.loads(man.read_text())
        blob = data.read_bytes()
        if meta.get("key") != key or hashlib.sha256(blob).hexdigest() != meta.get("sha256"):
            return False, None
        return True, pickle.loads(blob)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError, pickle.UnpicklingError, ImportError):
        return False, None


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` through a unique temporary file renamed into place (never left truncated).

    Parameters
    ----------
    path : Path
        The target; its folder must exist.
    data : bytes or str
        The content (text is written as UTF-8).
    """
    blob = data.encode() if isinstance(data, str) else data
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def cached(kind: str, key: str, compute: Callable[[], T]) -> T:
    """``compute()``, cached on disk under ``<cache>/<kind>/`` by ``key`` (a :func:`key_digest`).

    Parameters
    ----------
    kind : str
        Sub-folder of the cache (``"decoupling"``, ``"equations"``).
    key : str
        The SHA-256 of everything the value depends on.
    compute : callable
        Computes the value (picklable) on a miss.

    Returns
    -------
    The cached or computed value.  ``SMCGEN_ANALYSIS_CACHE=0`` turns the cache off (always computed).
    """
    if os.environ.get("SMCGEN_ANALYSIS_CACHE", "1") == "0":
        return compute()
    folder = cache_dir() / kind
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise CacheError(f"cannot create the analysis cache {folder}: {exc.strerror or exc}") from None
    private(folder, "analysis cache")
    hit, value = _load(folder, key)
    if hit:
        return value
    value = compute()
    blob = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    write_atomic(folder / f"{key}.pickle", blob)
    write_atomic(folder / f"{key}.json", json.dumps({"key": key, "sha256": hashlib.sha256(blob).hexdigest()}).encode())
    return value


def plant_fingerprint(plant) -> str:
    """SHA-256 of a plant's symbolic definition: its class, the serialized CasADi dynamics and output
    functions, its signals, parameters (names, defaults, units, conditions), initial state and
    nominal disturbance."""
    params = [(p.name, repr(float(p.default)), p.unit, tuple(c.text for c in p.conditions)) for p in plant.params]
    return key_digest(type(plant).__module__, type(plant).__qualname__, plant.name, plant.f.serialize(), plant.h.serialize(),
                      json.dumps(plant.describe(), sort_keys=True, default=str), params,
                      [repr(float(v)) for v in plant.x0], [repr(float(v)) for v in plant.d_nominal])
