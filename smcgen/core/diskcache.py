"""The private on-disk cache (``$SMCGEN_CACHE``, default ``~/.cache/smcgen``) and the cache of
symbolic analyses in it.

The compiled closed loops (:mod:`smcgen.cbuild.compiler`) and the results of expensive symbolic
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
import mmap
import os
import pickle
import stat
import tempfile
from pathlib import Path
from typing import Callable, TypeVar

from smcgen.core.params import SmcgenError

__all__ = ["CacheError", "UMASK", "cache_dir", "cached", "contains", "key_digest", "lookup", "plant_fingerprint", "private",
           "sha256_file", "source_digest", "store", "umask_mode", "write_atomic"]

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


def _load(folder: Path, key: str, what: str = "analysis cache file"):
    """The cached value of ``key``, or a miss (``(False, None)``); an entry whose digest (or one of its
    buffer files' digests) does not match its manifest is a miss.  ``what`` names the files in the
    error of :func:`private`."""
    data, man = folder / f"{key}.pickle", folder / f"{key}.json"
    try:
        os.lstat(data)
        os.lstat(man)
    except FileNotFoundError:
        return False, None
    private(data, what)
    private(man, what)
    try:
        meta = json.loads(man.read_text())
        blob = data.read_bytes()
        if meta.get("key") != key or hashlib.sha256(blob).hexdigest() != meta.get("sha256"):
            return False, None
        buffers = []
        for i, digest in enumerate(meta.get("buffers", [])):
            path = folder / f"{key}.{i}.buf"
            if not _verified(path, digest):
                return False, None
            buffers.append(_map(path))
        return True, pickle.loads(blob, buffers=buffers)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError, pickle.UnpicklingError, ImportError):
        return False, None


def write_atomic(path: Path, data: bytes | str, mode: int | None = None, durable: bool = False) -> None:
    """Write ``data`` to ``path`` through a unique temporary file renamed into place (never left truncated).

    The temporary file ``.<name>.<random>.tmp`` is created exclusively beside ``path`` and removed
    if anything fails (the error is raised), so ``path`` is either its old or its new content.

    Parameters
    ----------
    path : Path
        The target; its folder must exist.
    data : bytes or str
        The content (text is written as UTF-8).
    mode : int, optional
        Permission bits of the file (default: private to the user, 0600); :func:`umask_mode` gives
        what ``open()`` would have given.
    durable : bool, optional
        Flush the content to disk before the rename (a crash then leaves the old or the new content).
    """
    blob = data.encode() if isinstance(data, str) else data
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
            if durable:
                fh.flush()
                os.fsync(fh.fileno())
        if mode is not None:
            os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _read_umask() -> int:
    """The process umask, read without changing it (Linux), else by setting and restoring it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


UMASK = _read_umask()  # read once, at import
"""The process umask when smcgen was imported."""


def umask_mode(mode: int = 0o666) -> int:
    """``mode`` under the process umask: the permission bits ``open()`` gives a new file.

    Parameters
    ----------
    mode : int, optional
        The requested bits (0666: a regular file).
    """
    return mode & ~UMASK


def _folder(kind: str) -> Path:
    folder = cache_dir() / kind
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise CacheError(f"cannot create the analysis cache {folder}: {exc.strerror or exc}") from None
    private(folder, "analysis cache")
    return folder


_VERIFIED: dict = {}  # {path: (inode, size, mtime_ns, sha256)} of array files checked in this process


def _verified(path: Path, digest: str) -> bool:
    """Whether the file ``path`` has the SHA-256 ``digest`` (checked once per process while the file's
    inode, size and modification time stay the same)."""
    private(path, "result cache file")
    st = os.stat(path)
    ident = (st.st_ino, st.st_size, st.st_mtime_ns)
    if _VERIFIED.get(str(path)) == (*ident, digest):
        return True
    if sha256_file(path) != digest:
        return False
    _VERIFIED[str(path)] = (*ident, digest)
    return True


def _map(path: Path):
    """A read-only memory map of ``path`` (an empty file: empty bytes)."""
    if os.path.getsize(path) == 0:
        return b""
    with open(path, "rb") as fh:
        return memoryview(mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ))


def lookup(kind: str, key: str) -> tuple[bool, object]:
    """The value stored under ``<cache>/<kind>/`` by :func:`store` for ``key``: ``(True, value)``, or
    ``(False, None)`` on a miss (no entry, or a file whose SHA-256 differs from its manifest).

    The large arrays of a value stored with ``arrays=True`` come back as read-only memory maps of
    their files (a caller touches only the pages it reads)."""
    return _load(_folder(kind), key, "result cache file")


def contains(kind: str, key: str) -> bool:
    """Whether ``<cache>/<kind>/`` has an entry for ``key`` (its manifest exists; its content is checked
    by :func:`lookup`)."""
    return (_folder(kind) / f"{key}.json").is_file()


def store(kind: str, key: str, value, arrays: bool = False) -> None:
    """Store ``value`` (picklable) under ``<cache>/<kind>/`` for ``key`` (a :func:`key_digest`), every
    file written atomically and its SHA-256 in the entry's manifest (written last).

    Parameters
    ----------
    kind : str
        Sub-folder of the cache (``"runs"``, ``"sections"``).
    key : str
        The SHA-256 of everything the value depends on.
    value : object
        The value.
    arrays : bool
        Write the buffers of contiguous NumPy arrays in ``value`` as separate files (pickle protocol 5,
        out of band), so :func:`lookup` maps them instead of reading them.
    """
    folder = _folder(kind)
    bufs: list = []
    blob = pickle.dumps(value, protocol=5, buffer_callback=bufs.append if arrays else None)
    digests = []
    for i, b in enumerate(bufs):
        raw = b.raw()
        digests.append(hashlib.sha256(raw).hexdigest())
        path = folder / f"{key}.{i}.buf"
        write_atomic(path, raw)
        st = os.stat(path)  # written here: this process need not read it back to check it
        _VERIFIED[str(path)] = (st.st_ino, st.st_size, st.st_mtime_ns, digests[-1])
    write_atomic(folder / f"{key}.pickle", blob)
    write_atomic(folder / f"{key}.json", json.dumps({"key": key, "sha256": hashlib.sha256(blob).hexdigest(),
                                                      "buffers": digests}).encode())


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
