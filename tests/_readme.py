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
DOCS = README.parent / "docs"


def pages() -> list[Path]:
    """The documentation's Markdown sources: the README and every page of the Sphinx site under docs/."""
    return [README, *sorted(DOCS.glob("*.md"))]


def text() -> str:
    """Every documentation source, concatenated (for checks that a text appears somewhere in it)."""
    return "\n".join(p.read_text() for p in pages())


def section(title: str, page: Path | None = None) -> str:
    """The text of the section whose heading starts with ``title``, in ``page`` or else the README or a docs page.

    The section runs from its heading (``# title`` or ``## title``) to the next heading of the same
    or a higher level: a page's title (``#``) gives the whole page.
    """
    for doc in ([Path(page)] if page is not None else pages()):
        lines = doc.read_text().split("\n")
        fence = False
        for i, line in enumerate(lines):
            if line.startswith("```"):
                fence = not fence
            m = re.match(r"^(#{1,2}) (.*)$", line)
            if fence or not m or not m.group(2).startswith(title):
                continue
            level, end, inner = len(m.group(1)), len(lines), False
            for j in range(i + 1, len(lines)):
                if lines[j].startswith("```"):
                    inner = not inner
                h = re.match(r"^(#+) ", lines[j])
                if h and not inner and len(h.group(1)) <= level:
                    end = j
                    break
            return "\n" + "\n".join(lines[i:end])
    raise KeyError(f"no section {title!r} in README.md or docs/*.md")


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
