"""`smcgen run` writes a self-contained report/report.html: checked by parsing the HTML and decoding
every image, and in headless Chromium through the DevTools protocol (tests/_browser.py): no console
error, every image decoded by the browser, no horizontal overflow at 1280 px, a screenshot kept.
CI (.ci/run) installs Chromium and fails when the browser test is skipped."""
import base64
import json
import re
import struct
from html.parser import HTMLParser

import pytest

import _browser
from smcgen.cli import main

VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


@pytest.fixture(scope="module")
def report(tmp_path_factory, repo_root):
    out = tmp_path_factory.mktemp("report")
    gen = tmp_path_factory.mktemp("generated")
    (gen / "dc_motor").mkdir()
    # the dc_motor law, then the committed resource entries of seed 000's seven laws: a resource table as
    # wide as the bundled report's (one column per law), which is what overflowed the page at 1280 px
    wide = json.loads((repo_root / "generated" / "gtestd" / "resources.json").read_text())["laws"]
    (gen / "dc_motor" / "resources.json").write_text(json.dumps(
        {"case": "dc_motor", "budgets": {"m4f_text": 32768}, "toolchain": {"host": "gcc 12"},
         "laws": {"dc_motor_smc": {"law": "dc_motor_smc", "n_operations": 28, "op_counts": {"add": 9},
                                   "host": {"double_text": 1234, "double_stack": 56}, "m4f": None}, **wide}}))
    model = str(repo_root / "examples" / "dc_motor.py")
    rc = main(["--model", model, "run", "--case", "dc_motor", "--out", str(out), "--generated", str(gen), "--quiet"])
    assert rc == 0
    return out / "report.html"


class _Checker(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.imgs, self.text = [], [], [], []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.imgs.append(dict(attrs))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unbalanced </{tag}> (open: {self.stack[-3:]})")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def _parse(path):
    c = _Checker()
    c.feed(path.read_text(encoding="utf-8"))
    c.close()
    return c


def test_report_is_valid_self_contained_html(report):
    c = _parse(report)
    assert not c.errors and not c.stack, (c.errors, c.stack)
    text = " ".join(c.text)
    for needle in ("DC motor position loop: tracking", "Verification: generated C vs Python reference", "switching law",
                   "G_tilde_max < kappa", "Resource usage of the generated C", "host.double_text",
                   "1234", "m4f_text", "Explicit vs implicit (backward-Euler) switching", "Float32 build, explicit vs implicit"):
        assert needle in text, needle
    assert len(c.imgs) >= 8  # two plots and the rendered equations
    plots = 0
    for img in c.imgs:
        src = img["src"]
        if src.startswith("data:"):
            m = re.fullmatch(r"data:image/png;base64,([A-Za-z0-9+/=]+)", src)
            assert m, src[:60]
            png = base64.b64decode(m.group(1), validate=True)
            assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 100
            plots += img.get("alt", "").startswith("dc_motor_")
        else:  # a referenced file must exist beside the report
            assert (report.parent / src).is_file(), src
    assert plots == 2
    assert "http://" not in report.read_text() and "https://" not in report.read_text()  # nothing fetched


def test_report_is_deterministic(report, tmp_path, repo_root):
    out = tmp_path / "again"
    assert main(["--model", str(repo_root / "examples" / "dc_motor.py"), "run", "--case", "dc_motor", "--out", str(out),
                 "--generated", str(tmp_path), "--quiet"]) == 0
    strip = lambda s: re.sub(r"wall time [0-9.]+ s", "", s)  # noqa: E731 - the only varying figure
    # the second run has no resources.json: the resource section (up to the next section) is left out of both
    no_res = lambda s: re.sub(r"<h3>Resource usage.*?(?=<h2 |</body>)", "", s, flags=re.S)  # noqa: E731
    a = no_res(strip(report.read_text()))
    b = no_res(strip((out / "report.html").read_text()))
    assert "Explicit vs implicit (backward-Euler) switching" in b
    assert a == b


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


@pytest.mark.skipif(_browser.chromium() is None, reason="chromium is not installed (apt-get install chromium; .ci/run installs it)")
def test_report_in_headless_chromium(report, tmp_path):
    shot = tmp_path / "report_1280.png"
    r = _browser.open_page(report.as_uri(), width=1280, height=900, screenshot=shot)
    assert r["console"] == [], r["console"]
    assert r["images"]["n"] >= 8 and r["images"]["decoded"] == r["images"]["n"], r["images"]  # every image decodes
    lay = r["layout"]
    assert lay["inner"] == 1280 and lay["scroll"] <= 1280, f"the page overflows at 1280 px: {lay}"
    assert shot.stat().st_size > 10000 and _png_size(shot) == (1280, 900)
    print(f"screenshot: {shot}")


def test_browser_check_sees_overflow_and_broken_images(tmp_path):
    """The browser check is not vacuous: a page that is too wide, has a broken image and logs an error fails it."""
    if _browser.chromium() is None:
        pytest.skip("chromium is not installed")
    bad = tmp_path / "bad.html"
    bad.write_text('<!DOCTYPE html><html><body><div style="width:2000px">wide</div>'
                   '<img src="data:image/png;base64,iVBORw0KGgo=" alt="broken">'
                   "<script>console.error('boom')</script></body></html>")
    r = _browser.open_page(bad.as_uri(), width=1280)
    assert r["layout"]["scroll"] > 1280 and r["images"] == {"n": 1, "decoded": 0}
    assert any("boom" in c for c in r["console"]), r["console"]
