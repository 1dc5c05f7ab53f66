"""Run a README section verbatim: its file blocks written and its shell blocks run, in order.

``<!-- file: NAME -->`` before a fenced block writes the block to ``NAME`` in the folder when the
block is reached; ``<!-- run -->`` before a ``sh`` block runs each of its lines there, expecting the
exit code a trailing ``# exit N`` comment states (0 otherwise).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def section(title: str, page: Path = README) -> str:
    """The text of ``page`` (default the README; a page under docs/ too) from ``## title`` up to the next ``## `` heading."""
    text = Path(page).read_text()
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 5)
    return text[start : end if end > 0 else len(text)]


def blocks(text: str) -> list[tuple[str, str, str]]:
    """``[(marker, language, body)]`` of the fenced code blocks; marker is the HTML comment just before."""
    return [(m.group(1) or "", m.group(2), m.group(3))
            for m in re.finditer(r"(?:<!--\s*(.*?)\s*-->\s*\n)?```(\w+)\n(.*?)```", text, re.S)]


def environment() -> dict:
    """This interpreter's scripts first on PATH; no pytest settings of the calling session."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def run_section(text: str, folder: Path, timeout: float = 600) -> dict[str, subprocess.CompletedProcess]:
    """Write and run every block of ``text`` in ``folder``, in order; ``{command: result}``."""
    env = environment()
    out = {}
    for mk, lang, body in blocks(text):
        if mk.startswith("file:"):
            (folder / mk.split(":", 1)[1].strip()).write_text(body)
        elif mk == "run" and lang == "sh":
            for cmd in (ln for ln in body.splitlines() if ln.strip()):
                m = re.search(r"#\s*exit\s+(\d+)", cmd)
                expected = int(m.group(1)) if m else 0
                r = subprocess.run(cmd, shell=True, cwd=folder, env=env, capture_output=True, text=True, timeout=timeout)
                assert r.returncode == expected, f"{cmd!r} exited {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr[-2000:]}"
                out[cmd] = r
    return out
