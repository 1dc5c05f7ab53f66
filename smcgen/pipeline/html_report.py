"""The self-contained HTML report of ``smcgen run`` (``report/report.html``).

One file, no network: plots are inlined as base64 PNG data URIs, equations are rendered to PNG by
matplotlib's mathtext (their LaTeX source beside them, and instead of them where mathtext cannot
parse it), tables are HTML tables.  Per case study: result tables (beside the papers' numbers),
plots, each law's equations and conditions (status, value, bound, margin for the case's
parameters), the C-vs-reference verification, and the generated code's resource usage when
``<generated>/<case>/resources.json`` exists.  Every user-supplied text is HTML-escaped.  The
content is deterministic (no timestamps); the wall time of the run is the only varying figure.
"""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from smcgen import __version__
from smcgen.core.diskcache import write_atomic
from smcgen.core.tables import fmt
from smcgen.core.mathview import latex_png
from smcgen.core.mathview import items

from .inspect import applies_text, origin_text

__all__ = ["law_section", "law_sections", "case_section", "extra_section", "render", "write_html_report"]

CSS = """
body { font-family: -apple-system, 'Segoe UI', Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1100px;
       color: #222; line-height: 1.4; padding: 0 1em; }
h1 { border-bottom: 2px solid #446; } h2 { border-bottom: 1px solid #aab; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0 1em 0; font-size: 0.88em; }
th, td { border: 1px solid #ccd; padding: 3px 7px; text-align: right; vertical-align: top; }
th { background: #eef; } td.l, th.l { text-align: left; }
.pass { color: #063; font-weight: bold; } .fail { color: #a00; font-weight: bold; } .note { color: #666; }
.eq { margin: 0.3em 0 0.8em 1em; } .eq img { vertical-align: middle; } code { font-size: 0.85em; color: #335; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
nav a { margin-right: 1em; } p.notes { font-size: 0.85em; color: #444; }
.tw, .eq, pre { max-width: 100%; overflow-x: auto; } .tw table { margin: 0; } .tw { margin: 0.6em 0 1em 0; }
td { overflow-wrap: break-word; } td:not(.l) { white-space: nowrap; } code { overflow-wrap: anywhere; }
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _img(png: bytes, alt: str, cls: str = "") -> str:
    uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return f'<img src="{uri}" alt="{_e(alt)}"{f" class={chr(34)}{cls}{chr(34)}" if cls else ""}>'


def _table(columns, rows, left=(0,)) -> str:
    """An HTML table in a ``div.tw`` that scrolls sideways when the table is wider than the page
    (a resource table of many laws), so the page itself never overflows."""
    out = ['<div class="tw"><table>', "<tr>" + "".join(f'<th class="{"l" if i in left else ""}">{_e(c)}</th>' for i, c in enumerate(columns)) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f'<td class="{"l" if i in left or isinstance(v, str) else ""}">'
                                    f'{v if isinstance(v, _Raw) else _e(fmt(v))}</td>' for i, v in enumerate(r)) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)


class _Raw(str):
    """Already-escaped HTML for a table cell."""


def _equation(latex: str, alt: str) -> str:
    png = latex_png(latex) if latex else None
    src = f"<code>{_e(latex)}</code>"
    return (_img(png, alt) + " &nbsp; " + src) if png else src


def _status(c: dict) -> _Raw:
    if c.get("applies") is False:
        return _Raw('<span class="fail">DOES NOT APPLY</span>')
    if c["passed"]:
        return _Raw('<span class="pass">PASS</span>')
    return _Raw('<span class="fail">FAIL</span>' if c["required"] else '<span class="note">NOTE</span>')


def _law_section(case, entry) -> list[str]:
    out = []
    law = case.with_plant(entry.factory())
    out.append(f"<h4>{_e(entry.label)} <code>{_e(entry.key)}</code></h4>")
    out.append(f"<p class=\"notes\">{_e(law.source)}; Ts = {_e(fmt(law.Ts))} s</p>")
    try:
        eqs = items(law)
    except Exception as exc:  # noqa: BLE001 - a law's math() must not break the report
        eqs = []
        out.append(f"<p class=\"note\">equations unavailable: {_e(type(exc).__name__)}: {_e(exc)}</p>")
    for m in eqs:
        shown = f"<code>{_e(m.plain())}</code>" if m.is_text else _equation(m.latex, m.name)
        out.append(f'<div class="eq"><b>{_e(m.name)}</b>{f" ({_e(m.eq)})" if m.eq else ""}<br>{shown}</div>')
    try:
        checks = [c.as_dict() for c in law.conditions(law.resolve())]
    except Exception as exc:  # noqa: BLE001
        checks = []
        out.append(f"<p class=\"fail\">conditions could not be evaluated: {_e(exc)}</p>")
    if checks:
        rows = []
        for c in checks:
            rows.append([_status(c), c["statement"], c["eq"], c["value"], c["bound"], c["margin"],
                         _Raw(_equation(c["latex"], c["name"]) if c["latex"] else ""), c["detail"], origin_text(c),
                         applies_text(c), (c["paper"] + (f" -- {c['paper_relation']}" if c["paper_relation"] else "")) if c["paper"] else ""])
        out.append(_table(["status", "condition", "equation", "value", "bound", "margin", "math", "detail", "origin", "applies",
                           "paper"], rows, left=(0, 1, 2, 6, 7, 8, 9, 10)))
    else:
        out.append('<p class="note">no stability or gain conditions declared</p>')
    return out


def _flat(d: dict) -> dict:
    """Scalars of ``d`` and of its small nested dicts (``host.double_text``); tallies (``op_counts``) are left out."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            if not k.endswith("counts") and len(v) <= 10 and all(not isinstance(x, (dict, list)) for x in v.values()):
                out.update({f"{k}.{kk}": vv for kk, vv in v.items()})
        elif not isinstance(v, list):
            out[k] = v
    return out


def _resources(generated_dir: Path, key: str) -> list[str]:
    p = Path(generated_dir) / key / "resources.json"
    if not p.is_file():
        return []
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        return [f"<h3>Resource usage</h3><p class=\"fail\">{_e(p)} is not valid JSON: {_e(exc)}</p>"]
    out = ["<h3>Resource usage of the generated C</h3>", f'<p class="notes">from {_e(p.as_posix())}</p>']
    laws = data.get("laws") if isinstance(data, dict) else None
    if isinstance(laws, dict) and laws and all(isinstance(v, dict) for v in laws.values()):
        flat = {k: _flat(v) for k, v in laws.items()}
        metrics = list(dict.fromkeys(m for v in flat.values() for m in v if m != "law"))
        out.append(_table(["quantity"] + list(flat), [[m] + [flat[k].get(m) for k in flat] for m in metrics]))
        for name in ("budgets", "toolchain"):
            extra = data.get(name)
            if isinstance(extra, dict) and extra:
                fx = _flat(extra)
                out.append(f"<h4>{_e(name)}</h4>")
                out.append(_table([name[:-1] if name.endswith("s") else name, "value"], [[k, v] for k, v in fx.items()]))
    else:
        out.append(f"<pre>{_e(json.dumps(data, indent=2))}</pre>")
    return out


def law_section(case, entry) -> str:
    """The HTML of one law of ``case`` (a :class:`~smcgen.core.case.LawEntry`): equations and conditions."""
    return "\n".join(_law_section(case, entry))


def law_sections(case) -> str:
    """The HTML of every law of ``case``: equations and conditions (the costly part of a case's
    section: SymPy and the equation images; rendered in a worker process by ``smcgen run``)."""
    body = []
    for entry in case.law_entries():
        body += _law_section(case, entry)
    return "\n".join(body)


def case_section(c: dict, generated_dir: Path = Path("generated"), laws_html: str | None = None) -> str:
    """The HTML of one case study: ``c`` = {"case": CaseStudy, "tables": [Table], "plots": [Path],
    "verification": [dict]}; ``laws_html`` is :func:`law_sections` when already rendered."""
    case = c["case"]
    body = [f'<h2 id="{_e(case.key)}">{_e(case.title)}</h2>']
    body.append(f"<p>Paper: {_e(case.paper)}</p>")
    body.append("<h3>Results</h3>")
    body += _tables_html(c["tables"])
    if c["plots"]:
        body.append("<h3>Plots</h3>")
    for p in c["plots"]:
        p = Path(p)
        body.append(f"<figure>{_img(p.read_bytes(), p.stem)}<figcaption>{_e(p.name)}</figcaption></figure>")
    body.append("<h3>Laws: equations and conditions</h3>")
    body.append(law_sections(case) if laws_html is None else laws_html)
    body.append("<h3>Verification: generated C vs Python reference</h3>")
    rows = [[v["scenario"], v["law"], v["samples"], v["max_rel_dx"], v["max_rel_du"], v["bit_identical"],
             _Raw('<span class="pass">PASS</span>' if v["passed"] else '<span class="fail">FAIL</span>')]
            for v in c["verification"]]
    body.append(_table(["scene", "law", "samples", "max rel |dx|", "max rel |du|", "bit-identical", "result"], rows, left=(0, 1)))
    body += _resources(generated_dir, case.key)
    return "\n".join(body)


def _tables_html(tables) -> list[str]:
    body = []
    for t in tables:
        body.append(f"<h4>{_e(t.title)}</h4>")
        body.append(_table(t.columns, t.rows))
        for n in t.notes:
            body.append(f'<p class="notes">{_e(n)}</p>')
    return body


def extra_section(anchor: str, title: str, tables) -> str:
    """The HTML of a report section that belongs to no case study (the explicit-vs-implicit switching
    tables): a heading with the id ``anchor`` and each :class:`~smcgen.core.tables.Table` with its notes."""
    return "\n".join([f'<h2 id="{_e(anchor)}">{_e(title)}</h2>'] + _tables_html(tables))


def render(cases: list[dict], generated_dir: Path = Path("generated"), wall_s: float | None = None, extra=()) -> str:
    """``cases``: [{"case": CaseStudy, "tables": [Table], "plots": [Path], "verification": [dict], "wall_s": float}],
    each optionally with its ``"html"`` already rendered by :func:`case_section`; ``extra``: sections after the
    case studies, as ``(anchor, title, [Table])`` (:func:`extra_section`)."""
    extra = list(extra)
    body = [f"<h1>smcgen report</h1><p>smcgen {_e(__version__)}"
            + (f"; wall time {wall_s:.1f} s" if wall_s is not None else "") + "</p>"]
    body.append("<nav>" + "".join(f'<a href="#{_e(c["case"].key)}">{_e(c["case"].key)}</a>' for c in cases)
                + "".join(f'<a href="#{_e(a)}">{_e(a)}</a>' for a, _, _ in extra) + "</nav>")
    for c in cases:
        body.append(c["html"] if c.get("html") is not None else case_section(c, generated_dir))
    for anchor, title, tables in extra:
        body.append(extra_section(anchor, title, tables))
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>smcgen report</title>\n"
            f"<style>{CSS}</style>\n</head>\n<body>\n" + "\n".join(body) + "\n</body>\n</html>\n")


def write_html_report(path: Path, cases: list[dict], generated_dir: Path = Path("generated"), wall_s: float | None = None,
                      extra=()) -> Path:
    """Write :func:`render` of ``cases`` and ``extra`` to ``path`` (its folder created, the file atomically); returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, render(cases, generated_dir, wall_s, extra).encode("utf-8"))
    return path
