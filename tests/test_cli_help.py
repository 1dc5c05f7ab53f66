"""Every sub-command has --help, --json, --quiet and --model, and every argument has help text."""
import argparse

import pytest

from smcgen.cli import EXIT_CODES, build_parser, main


def _subparsers(p):
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            return a.choices
    raise AssertionError("no sub-commands")


def test_every_command_has_help_json_quiet_model():
    p = build_parser()
    subs = _subparsers(p)
    assert {"list", "inspect", "simulate", "generate", "verify", "run"} <= set(subs)
    for name, sp in subs.items():
        opts = {o for a in sp._actions for o in a.option_strings}
        assert {"-h", "--help", "--json", "--quiet", "--model"} <= opts, name
        for a in sp._actions:
            assert a.help and a.help is not argparse.SUPPRESS and len(a.help) > 8, f"{name}: {a.dest} has no help text"
    for a in p._actions:
        assert a.help, a.dest
    assert "--model" in {o for a in p._actions for o in a.option_strings}


@pytest.mark.parametrize("cmd", ["list", "inspect", "simulate", "generate", "verify", "run"])
def test_help_prints_and_documents_exit_codes(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--json" in out and "--quiet" in out and "exit codes:" in out


def test_exit_codes_documented():
    assert set(EXIT_CODES) >= {0, 1, 2, 3, 4, 5}
    import smcgen.cli as cli

    for code, text in EXIT_CODES.items():
        assert str(code) in cli.__doc__


def test_quiet_and_json(capsys, repo_root):
    dc = str(repo_root / "examples" / "dc_motor.py")
    assert main(["--model", dc, "verify", "dc_motor_smc", "--quiet", "--horizon", "0.05"]) == 0
    assert capsys.readouterr().out == ""
    import json

    assert main(["list", "--json", "--model", dc]) == 0
    data = json.loads(capsys.readouterr().out)
    assert any(c["case"] == "dc_motor" for c in data)


def test_progress_bar_only_on_a_terminal(monkeypatch):
    import io
    import sys
    from types import SimpleNamespace

    from smcgen.cli import _progress

    class TTY(io.StringIO):
        def isatty(self):
            return True

    tty = TTY()
    monkeypatch.setattr(sys, "stderr", tty)
    assert list(_progress(SimpleNamespace(quiet=False, json=False), range(3), "verify")) == [0, 1, 2]
    assert "verify:   0%" in tty.getvalue() and "0/3" in tty.getvalue()
    items = [1, 2]
    for flags in ({"quiet": True, "json": False}, {"quiet": False, "json": True}):
        assert _progress(SimpleNamespace(**flags), items, "x") is items  # no bar under --quiet / --json
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # not a terminal
    assert _progress(SimpleNamespace(quiet=False, json=False), items, "x") is items
