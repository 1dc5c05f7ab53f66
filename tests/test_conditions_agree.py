"""One path to the conditions: inspect, generate, tune and the pytest plugin give the same verdicts.

docs/equations.md#sall-analysis-round-two.  On every law of the README's model files (the DC
motor with the generic TDE law, the PI law file of the pytest section) and on an edited motor whose
torque constant makes the derived input gain 3125 instead of 1250 (K = 0.075: the TDE no longer
contracts with chi = 1500), ``smcgen inspect``, ``generate`` (its refusal), ``tune`` (its admissibility
check) and ``pytest --smcgen-model`` (the condition items only) must agree condition by condition.
"""
import contextlib
import io
import json
import re
import shutil
import subprocess
import sys

import pytest

import _readme
from smcgen.cli import main


def inspect_json(model, name):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        code = main(["--model", str(model), "inspect", name, "--json"])
    return code, json.loads(buf.getvalue())


def law_names(model):
    from smcgen.pipeline.registry import clear_user_modules, register_user_module
    clear_user_modules()
    try:
        return [e.key for e in register_user_module(str(model)).law_entries()]
    finally:
        clear_user_modules()


def other_paths(model, name):
    """(generate refuses, tune rejects) for the law ``name`` of ``model``."""
    from smcgen.core.params import ParameterError
    from smcgen.pipeline.generate import law_notes
    from smcgen.pipeline.registry import clear_user_modules, find_law, register_user_module
    from smcgen.tune import check_candidate
    clear_user_modules()
    register_user_module(str(model))
    try:
        case, entry = find_law(name)
        law = case.law(name)
        try:
            law_notes(law)
            refused = False
        except ParameterError:
            refused = True
        _, why = check_candidate(law, law.resolve())
        return refused, bool(why)
    finally:
        clear_user_modules()


def plugin_verdicts(folder, model):
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", "-rA", "--smcgen-model", model.name,
                        "-k", "condition"], cwd=folder, capture_output=True, text=True, env=_readme.environment(), timeout=600)
    out = {}
    for m in re.finditer(r"^(PASSED|FAILED|XFAIL|XPASS) \S+::(\S+)::condition\[(\w+)\]", r.stdout, re.M):
        out.setdefault(m.group(2), {})[m.group(3)] = m.group(1) in ("PASSED", "XPASS")
    return out, r.stdout


@pytest.fixture(scope="module")
def models(tmp_path_factory, repo_root):
    folder = tmp_path_factory.mktemp("agree")
    shutil.copy(repo_root / "examples" / "dc_motor.py", folder / "dc_motor.py")
    shutil.copy(repo_root / "examples" / "pi_law.py", folder / "pi_law.py")
    text = _readme.section("Testing your model with pytest")
    for mk, _lang, body in _readme.blocks(text):
        if mk == "file: dc_motor_pi.py":
            (folder / "dc_motor_pi.py").write_text(body)
    src = (folder / "dc_motor.py").read_text()
    edited = src.replace('Param("K", 0.03,', 'Param("K", 0.075,').replace('name="dc_motor_smc"', 'name="dc_motor_smc_k"')
    assert edited != src
    (folder / "dc_motor_k.py").write_text(edited)
    return folder, [folder / n for n in ("dc_motor.py", "dc_motor_pi.py", "dc_motor_k.py")]


def test_inspect_generate_tune_and_plugin_agree(models):
    folder, files = models
    seen_fail = False
    for model in files:
        plugin, stdout = plugin_verdicts(folder, model)
        for name in law_names(model):
            code, info = inspect_json(model, name)
            required = {c["name"]: bool(c["passed"] and c["applies"] is not False) for c in info["conditions"] if c["required"]}
            assert plugin.get(name) == required, (model.name, name, stdout[-2000:])
            ok = info["all_required_pass"]
            assert code == (0 if ok else 1)
            refused, rejected = other_paths(model, name)
            assert refused == (not ok) and rejected == (not ok), (model.name, name)
            seen_fail |= not ok
            if model.name == "dc_motor_k.py":  # the plant-derived gain 3125 makes the TDE condition fail everywhere
                tde = next(c for c in info["conditions"] if c["name"] == "tde_contraction")
                assert not tde["passed"] and tde["origin"] == "derived" and "3125" in tde["detail"]
    assert seen_fail
