"""docs/equations.md is the project's own equations document: every citation of it resolves, no
citation points outside the repository, and its anchors are unique."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "equations.md"
ANCHOR = re.compile(r'<a id="([a-z0-9][a-z0-9-]*)"></a>')
CITE = re.compile(r"docs/equations\.md#([A-Za-z0-9_-]+)")
LOCAL = re.compile(r"\]\(#([A-Za-z0-9_-]+)\)")
OUTSIDE = re.compile(r"(?<![/\w])EQUATIONS\.md|(?<![\w.#-])P[012]\.\d+(?:\.\d+)?(?![\w])")


def _tracked_texts():
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, check=True).stdout
    for rel in sorted(p for p in out.decode().split("\0") if p):
        p = ROOT / rel
        try:
            yield p, p.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError, IsADirectoryError):
            continue


def test_anchors_are_unique():
    ids = ANCHOR.findall(DOC.read_text())
    assert len(ids) > 50 and len(ids) == len(set(ids))


def test_every_citation_resolves():
    ids = set(ANCHOR.findall(DOC.read_text()))
    missing = []
    for p, text in _tracked_texts():
        for m in CITE.finditer(text):
            if m.group(1) not in ids:
                missing.append(f"{p.relative_to(ROOT)}: #{m.group(1)}")
    for m in LOCAL.finditer(DOC.read_text()):
        if m.group(1) not in ids:
            missing.append(f"docs/equations.md: link #{m.group(1)}")
    assert missing == []


def test_no_citation_of_documents_outside_the_repository():
    hits = []
    for p, text in _tracked_texts():
        if p.name == "test_docs.py" or p.name == "test_architecture.py":
            continue
        for i, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line):
                hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()[:120]}")
    assert hits == []


def test_checks_can_fail(tmp_path):
    assert CITE.findall("see docs/equations.md" + "#no-such-anchor") == ["no-such-anchor"]
    assert OUTSIDE.search("as " + "EQUATIONS" + ".md P0.6 says")  # built, so the file cites nothing itself and OUTSIDE.search("the P1.9 model")
    assert not OUTSIDE.search("docs/equations.md#s001-plant-values")
