"""The README's section "Tuning gains", run verbatim on examples/dc_motor.py (as tests/test_own_plant.py
runs "Adding your own plant"): every line of its ``<!-- run -->`` blocks, in a fresh folder."""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import _readme
from smcgen.core.tables import fmt
from test_own_plant import blocks

def section() -> str:
    return _readme.section("Tuning gains")


def test_tuning_section_verbatim(tmp_path, repo_root):
    (tmp_path / "dc_motor.py").write_text((repo_root / "examples" / "dc_motor.py").read_text())
    bs = blocks(section())
    commands = [ln for mk, lang, body in bs if mk == "run" and lang == "sh" for ln in body.splitlines() if ln.strip()]
    assert any(" tune " in c for c in commands) and any("--params" in c and " generate " in c for c in commands)
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    out = {}
    for cmd in commands:
        m = re.search(r"#\s*exit\s+(\d+)", cmd)
        r = subprocess.run(cmd, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == (int(m.group(1)) if m else 0), f"{cmd!r} exited {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        out[cmd] = r
    doc = json.loads((tmp_path / "tuned" / "tuned.json").read_text())
    t = doc["tuning"]
    assert t["law"] == "dc_motor_smc" and t["scenes"] == ["dc_motor:step", "dc_motor:sine"] and t["evaluations"] == t["budget"]
    assert t["status"] == "ok" and t["cost"] <= t["initial"]["cost"]
    assert (tmp_path / "tuned" / "convergence.png").stat().st_size > 1000
    hdr = (tmp_path / "generated" / "dc_motor" / "dc_motor_smc.h").read_text()
    assert "Parameter defaults from a tuning run (tuned.json)" in hdr and "seed 0" in hdr
    insp = next(r for c, r in out.items() if " inspect " in c)
    assert "[FAIL]" not in insp.stdout and f"kappa = {fmt(doc['parameters']['kappa'])}" in insp.stdout
