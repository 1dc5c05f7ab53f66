"""Writing generated files: each file goes to a temporary name and is renamed into place, so a full
disk never leaves a truncated file; an output folder that is a file, read-only or full is a usage
error (exit 2, one line naming the path), not an internal error."""
import os
import resource
import shutil
import signal
import subprocess
import sys

import pytest

from smcgen.codegen import generate
from smcgen.core import diskcache


def _smcgen(*args, limit_bytes=None):
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write beyond the limit fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.run([sys.executable, "-m", "smcgen", *args], capture_output=True, text=True, timeout=600,
                          preexec_fn=limit if limit_bytes else None)


def _one_line_naming(r, path):
    lines = r.stderr.strip().splitlines()
    return (r.returncode == 2 and len(lines) == 1 and str(path) in lines[0] and "internal error" not in r.stderr
            and "Traceback" not in r.stderr)


def test_output_folder_that_is_a_file(tmp_path):
    f = tmp_path / "not_a_folder"
    f.write_text("x")
    r = _smcgen("generate", "gtestd_pid_retuned", "--out", str(f))
    assert _one_line_naming(r, f), (r.returncode, r.stderr)
    r = _smcgen("generate", "gtestd_pid_retuned", "--out", str(f / "below"))
    assert r.returncode == 2 and "internal error" not in r.stderr, r.stderr


@pytest.fixture
def readonly_dir(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() != 0:
        os.chmod(d, 0o555)
        yield d
        os.chmod(d, 0o755)
        return
    if not shutil.which("chattr") or subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode != 0:
        pytest.skip("running as root and the folder cannot be made immutable (chattr +i)")
    yield d
    subprocess.run(["chattr", "-i", str(d)], check=True)


def test_read_only_output_folder(readonly_dir):
    r = _smcgen("generate", "gtestd_pid_retuned", "--out", str(readonly_dir))
    assert _one_line_naming(r, readonly_dir), (r.returncode, r.stderr)


def test_full_disk_leaves_the_old_file_whole(tmp_path):
    """A rewrite on a 'full disk' (a file-size limit the new .c exceeds) fails with exit 2 naming
    the file; the file from the previous run is untouched and no temporary file is left."""
    out = tmp_path / "out"
    r = _smcgen("generate", "gtestd_pid_retuned", "--out", str(out))
    assert r.returncode == 0, r.stderr
    c = out / "gtestd" / "gtestd_pid_retuned.c"
    before = c.read_bytes()
    r = _smcgen("generate", "gtestd_pid_retuned", "--out", str(out), "--set", "K_tp=-0.09", "--allow-unverified",
                limit_bytes=len(before) // 2)
    assert r.returncode == 2 and "cannot write" in r.stderr and "gtestd_pid_retuned" in r.stderr, (r.returncode, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and "internal error" not in r.stderr
    assert c.read_bytes() == before
    assert sorted(p.name for p in (out / "gtestd").iterdir()) == ["gtestd_pid_retuned.c", "gtestd_pid_retuned.h"]


def test_write_files_replaces_atomically(tmp_path, monkeypatch):
    generate.write_files({"a.c": "old\n"}, tmp_path)

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(generate.OutputError, match=r"cannot write .*a\.c: No space left on device"):
        generate.write_files({"a.c": "new\n"}, tmp_path)
    assert (tmp_path / "a.c").read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["a.c"]
    monkeypatch.undo()
    generate.write_files({"a.c": "new\n"}, tmp_path)
    assert (tmp_path / "a.c").read_text() == "new\n"
    mode = os.stat(tmp_path / "a.c").st_mode & 0o777
    assert mode == 0o666 & ~diskcache.UMASK


def test_write_atomic_mode_and_cleanup(tmp_path, monkeypatch):
    """The one atomic writer: private by default, the mode asked for otherwise, no temporary left on a failure."""
    p = tmp_path / "x.bin"
    diskcache.write_atomic(p, b"one")
    assert p.read_bytes() == b"one" and os.stat(p).st_mode & 0o777 == 0o600
    diskcache.write_atomic(p, "two", mode=diskcache.umask_mode(0o644), durable=True)
    assert p.read_text() == "two" and os.stat(p).st_mode & 0o777 == 0o644 & ~diskcache.UMASK

    def fail(src, dst):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="Input/output error"):
        diskcache.write_atomic(p, b"three", durable=True)
    monkeypatch.undo()
    assert p.read_text() == "two" and [q.name for q in tmp_path.iterdir()] == ["x.bin"]
