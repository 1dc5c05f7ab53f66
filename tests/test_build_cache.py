"""The compile cache cannot be poisoned: a damaged, replaced or deleted entry is rebuilt (never loaded,
never a crash), the key covers the whole compiler command, concurrent builds of one key do not
collide, and a cache folder or entry another user could have written is refused."""
import ctypes  # noqa: F401 - used by the child processes' code below
import json
import os
import shutil
import subprocess
import sys
import threading

import numpy as np
import pytest

from smcgen.cbuild import compiler as build

LOAD = "import ctypes, sys; print(ctypes.CDLL(sys.argv[1]).smcgen_value())"
SRC = ("#ifndef SMCGEN_TEST_VALUE\n#define SMCGEN_TEST_VALUE 1\n#endif\n"
       "int smcgen_value(void);\nint smcgen_value(void) { return SMCGEN_TEST_VALUE; }\n")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("SMCGEN_CACHE", str(d))
    monkeypatch.setenv("CC", "gcc")
    return d


def _value(path) -> str:
    """What the library at ``path`` returns, loaded in a child process (a bad library may crash it)."""
    r = subprocess.run([sys.executable, "-c", LOAD, str(path)], capture_output=True, text=True, timeout=60)
    return f"rc {r.returncode}: {r.stdout.strip()}{r.stderr.strip()[-200:]}"


def _lib(value: int = 1):
    return build.compile_shared({"v.c": SRC.replace("1\n#endif", f"{value}\n#endif")}, "cachetest")


def test_a_build_carries_a_manifest_of_its_files(cache):
    path = _lib()
    man = json.loads((path.parent / build.MANIFEST).read_text())
    assert man["files"][path.name] == build._sha256(path)
    assert "gcc" in man["compiler"]["cc"] and man["compiler"]["version"]
    assert oct(os.stat(path.parent).st_mode & 0o777) == oct(0o700)
    assert _value(path) == "rc 0: 1"


def test_a_truncated_library_is_rebuilt_not_loaded(cache):
    path = _lib()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    again = _lib()
    assert _value(again) == "rc 0: 1"


def test_another_librarys_file_in_its_place_is_rebuilt(cache):
    a, b = _lib(1), _lib(2)
    assert a.parent != b.parent
    shutil.copyfile(b, a)  # the other law's .so under this entry
    assert _value(_lib(1)) == "rc 0: 1"


def test_a_deleted_library_is_rebuilt(cache):
    path = _lib()
    path.unlink()
    again = _lib()
    assert again.is_file() and _value(again) == "rc 0: 1"


def test_every_word_of_cc_is_part_of_the_key(cache, monkeypatch):
    plain = _lib()
    monkeypatch.setenv("CC", "gcc -DSMCGEN_TEST_VALUE=7")
    defined = _lib()
    assert plain != defined and _value(defined) == "rc 0: 7"


def test_compiled_loops_follow_the_compiler_command(cache, monkeypatch):
    """The in-process library of a closed-loop structure depends on $CC too."""
    from smcgen.cbuild.compiled import compiled
    from smcgen.core.simulate import ClosedLoop
    from smcgen.models.sliding_variable import SlidingVariable
    from smcgen.pipeline.registry import find_law

    law = find_law("pda_sta_reaching")[1].factory()
    cl = ClosedLoop(law, SlidingVariable(), 10, {"s_ref": np.zeros(10)}, dist=np.zeros((10, 1)))
    a = compiled(cl)
    monkeypatch.setenv("CC", "gcc -DSMCGEN_TEST_VALUE=3")
    b = compiled(cl)
    assert a is not b and a.path != b.path
    assert np.array_equal(a.run(cl).out, b.run(cl).out)


def test_threads_building_one_key_do_not_collide(cache):
    sources = {"v.c": SRC + "/* " + "x" * 1000 + " */\n"}  # one object shared by every thread
    out, errors = [], []

    def work():
        try:
            out.append(build.compile_c("gcc", sources, ["-O1"], "shared", name="threads"))
        except Exception as exc:  # noqa: BLE001 - collected and reported below
            errors.append(repr(exc))

    threads = [threading.Thread(target=work) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and len(out) == 6
    assert len({b.output for b in out}) == 1 and _value(out[0].output) == "rc 0: 1"
    assert [p.name for p in cache.iterdir() if ".tmp" in p.name or ".bad." in p.name] == []


def test_a_cache_other_users_can_write_is_refused(cache):
    _lib()
    os.chmod(cache, 0o777)
    try:
        with pytest.raises(build.CacheError, match=r"build cache .* is writable by other users \(mode 0777\).*chmod go-w"):
            _lib()
    finally:
        os.chmod(cache, 0o700)


def test_an_entry_other_users_can_write_is_refused(cache):
    path = _lib()
    os.chmod(path, 0o666)
    with pytest.raises(build.CacheError, match=r"build cache file .* is writable by other users"):
        _lib()


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to give an entry to another user")
def test_an_entry_planted_by_another_user_is_refused(cache):
    path = _lib()
    os.chown(path.parent, 65534, 65534)
    with pytest.raises(build.CacheError, match=r"build cache entry .* is owned by uid 65534, not by you"):
        _lib()


def test_the_cli_reports_a_shared_cache_in_one_line(cache, tmp_path):
    cache.mkdir(parents=True)
    os.chmod(cache, 0o777)
    r = subprocess.run([sys.executable, "-m", "smcgen", "simulate", "pda:reach_s0_10", "--law", "pda_sta_reaching"],
                       capture_output=True, text=True, timeout=600, env=dict(os.environ, SMCGEN_CACHE=str(cache)))
    os.chmod(cache, 0o700)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "writable by other users" in lines[0] and "internal error" not in r.stderr
