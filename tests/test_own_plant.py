"""The README's section "Adding your own plant", run verbatim: its file block and its shell commands.

The install block (``pip install ...``) is not re-run: the test session already runs an installed
smcgen.  Every other shell line runs as written in a fresh folder, with the exit code a trailing
``# exit N`` comment states (0 otherwise).
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import _readme


class _Section:
    """The section "Adding your own plant" (docs/own-plant.md, tests/_readme.py finds it)."""

    def read_text(self):
        return _readme.section("Adding your own plant")


DOC = _Section()


def blocks(text):
    """[(marker, language, body)] of the fenced code blocks; marker is the HTML comment just before."""
    out = []
    for m in re.finditer(r"(?:<!--\s*(.*?)\s*-->\s*\n)?```(\w+)\n(.*?)```", text, re.S):
        out.append((m.group(1) or "", m.group(2), m.group(3)))
    return out


def test_doc_file_block_is_the_example(repo_root):
    files = [(mk, body) for mk, lang, body in blocks(DOC.read_text()) if mk.startswith("file:")]
    assert [mk for mk, _ in files] == ["file: dc_motor.py"]
    assert files[0][1] == (repo_root / "examples" / "dc_motor.py").read_text(), "the README section and examples/dc_motor.py differ"


def test_own_plant_section_verbatim(tmp_path):
    text = DOC.read_text()
    bs = blocks(text)
    for mk, lang, body in bs:
        if mk.startswith("file:"):
            (tmp_path / mk.split(":", 1)[1].strip()).write_text(body)
    assert (tmp_path / "dc_motor.py").exists()
    commands = [line for mk, lang, body in bs if mk == "run" and lang == "sh" for line in body.splitlines() if line.strip()]
    assert len(commands) >= 6 and any(" generate " in c for c in commands) and any(" verify " in c for c in commands)
    assert any("pip install" in body for mk, lang, body in bs if lang == "sh" and mk != "run"), "the install step is shown"
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    outputs = {}
    for cmd in commands:
        m = re.search(r"#\s*exit\s+(\d+)", cmd)
        expected = int(m.group(1)) if m else 0
        r = subprocess.run(cmd, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
        assert r.returncode == expected, f"{cmd!r} exited {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        outputs[cmd] = r
    gen = tmp_path / "generated" / "dc_motor"
    assert (gen / "dc_motor_smc.c").stat().st_size > 1000 and (gen / "dc_motor_smc.h").exists()
    ver = next(r for c, r in outputs.items() if " verify " in c)
    lines = [ln for ln in ver.stdout.splitlines() if ln.strip()]
    assert len(lines) == 2 and all(ln.startswith("PASS") and "bit-identical True" in ln for ln in lines), ver.stdout
    assert (tmp_path / "sim" / "step_dc_motor_smc.csv").exists() and (tmp_path / "sim" / "dc_motor_step.png").exists()
    html = (tmp_path / "report" / "report.html").read_text()
    assert "DC motor position loop" in html and html.count("<img") >= 4
    insp = next(r for c, r in outputs.items() if c.endswith("inspect dc_motor_smc"))
    assert "switching law" in insp.stdout and "[PASS] G_tilde_max < kappa" in insp.stdout
    bad = next(r for c, r in outputs.items() if "inspect" in c and "kappa=40" in c)
    assert "[FAIL] G_tilde_max < kappa" in bad.stdout and "margin = -10" in bad.stdout
    refused = next(r for c, r in outputs.items() if "generate" in c and "kappa=40" in c and "allow" not in c)
    assert "refusing to generate" in refused.stderr and "--allow-unverified" in refused.stderr
    hdr = (tmp_path / "unverified" / "dc_motor" / "dc_motor_smc.h").read_text()
    assert "UNVERIFIED" in hdr and "kappa = 40.0" in hdr
