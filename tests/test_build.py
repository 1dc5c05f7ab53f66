"""Compiler discovery gives a clear answer."""
import pytest

from smcgen.cbuild.compiler import CompilerNotFound, find_compiler


def test_cc_that_does_not_exist(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(CompilerNotFound, match=r"CC = 'no-such-compiler-xyz' is not an executable on PATH"):
        find_compiler()


def test_no_compiler_on_path(monkeypatch, tmp_path):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(CompilerNotFound, match=r"no C compiler found: set CC or install one of cc, gcc, clang"):
        find_compiler()


def test_cc_is_honoured(monkeypatch):
    monkeypatch.setenv("CC", "gcc")
    assert find_compiler() == "gcc"
