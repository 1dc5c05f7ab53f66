"""Rich display of laws, conditions, decoupling analyses and simulation results (notebooks).

The objects a user looks at in a notebook show themselves through the IPython display protocol:
:class:`~smcgen.core.law.Law`, :class:`~smcgen.core.law.CheckResult`,
:class:`~smcgen.core.plant.Plant` (its decoupling analysis),
:class:`~smcgen.core.decoupling.DecouplingResult` and :class:`~smcgen.core.simulate.SimResult`
define ``_repr_html_`` and ``_repr_markdown_`` (and ``_repr_latex_`` where a LaTeX form exists) by
calling the functions here.  They read the objects' own fields (duck-typed, so this module imports
none of those classes); every text from a user's model file is HTML-escaped.
"""
from __future__ import annotations

import html
import math

import numpy as np

from smcgen.core.mathview import data_uri, items, latex_png

__all__ = ["STYLE", "number", "table_html", "table_markdown", "condition_tag", "origin_text", "applies_text",
           "condition_row", "conditions_html", "condition_html", "condition_markdown", "law_tables", "law_html",
           "law_markdown", "decoupling_html", "decoupling_markdown", "plant_html", "result_rows", "result_summary",
           "result_html", "result_markdown", "plot_result"]

# left-aligned cells also under JupyterLab's and nbconvert's table styles (which right-align them)
STYLE = ("<style>.smcgen table{border-collapse:collapse;margin:.3em 0}.smcgen td,.smcgen th{border:1px solid #ccc;"
         "padding:2px 6px;text-align:left!important;vertical-align:top}.smcgen .pass{color:#060}.smcgen .fail{color:#a00}</style>")


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def number(v) -> str:
    """A number as ``smcgen inspect`` prints it (6 significant digits), ``-`` for None.

    Parameters
    ----------
    v : float or None
        The number.
    """
    if v is None:
        return "-"
    v = float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.6g}"


def table_html(head: list[str], rows: list[list[str]], escape: bool = True) -> str:
    """An HTML table (``escape=False``: the cells are HTML already).

    Parameters
    ----------
    head : list of str
        Column titles.
    rows : list of list
        Cells.
    escape : bool, optional
        Escape the cells.
    """
    f = _e if escape else str
    out = ["<table><tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{f(c)}</td>" for c in r) + "</tr>")
    return "".join(out) + "</table>"


def table_markdown(head: list[str], rows: list[list[str]]) -> str:
    """A Markdown table (``|`` in a cell escaped).

    Parameters
    ----------
    head : list of str
        Column titles.
    rows : list of list
        Cells.
    """
    def cell(c):
        return str(c).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


# --- conditions ----------------------------------------------------------------------------------
def condition_tag(c) -> str:
    """``PASS``, ``FAIL``, ``NOTE`` (an informative condition that fails) or ``NO-APPLY``.

    Parameters
    ----------
    c : CheckResult
        The condition's result.
    """
    if c.applies is False:
        return "NO-APPLY"
    return "PASS" if c.passed else ("FAIL" if c.required else "NOTE")


def origin_text(c: dict) -> str:
    """One line: where a condition comes from (``CheckResult.as_dict()``; see :class:`smcgen.core.law.CheckResult`).

    Parameters
    ----------
    c : dict
        ``CheckResult.as_dict()``.
    """
    o = c.get("origin")
    if not o:
        return ""
    words = {"derived": "derived", "assumption": "assumption", "paper": "as printed in the paper"}[o]
    extra = c.get("origin_detail") or ""
    if o == "paper" and c.get("eq"):
        words += f" ({c['eq']})"
    if c.get("assumed"):
        extra += ("; " if extra else "") + "assumed " + ", ".join(f"{k} = {v:g}" for k, v in c["assumed"].items())
    if c.get("checked_along"):
        extra += f"; checked along the simulation: {c['checked_along']}"
    return words + (f": {extra}" if extra else "")


def applies_text(c: dict) -> str:
    """``yes (symbolic)``, ``yes (sampled: N points, max deviation x)`` or ``NO (which term differs)``.

    Parameters
    ----------
    c : dict
        ``CheckResult.as_dict()``.
    """
    ev = c.get("evidence") or []
    if not ev:
        return ""
    bad = [e for e in ev if not e["applies"]]
    if bad:
        e = bad[0]
        return f"NO ({e['what']}: {e['differs'] or e['detail']})"
    sampled = [e for e in ev if e["how"] == "sampled"]
    if sampled:
        n = max(e["points"] for e in sampled)
        dev = max(e["max_deviation"] or 0.0 for e in sampled)
        return f"yes (sampled: {n} points, max deviation {dev:.3g}; {len(ev) - len(sampled)} symbolic/structural)"
    return "yes (symbolic)" if all(e["how"] == "symbolic" for e in ev) else "yes (symbolic and structural)"


CONDITION_HEAD = ["", "condition", "from", "value", "bound", "margin", "origin", "applies to the law as implemented"]


def condition_row(c) -> list[str]:
    """The cells of one condition (:data:`CONDITION_HEAD`).

    Parameters
    ----------
    c : CheckResult
        The condition's result.
    """
    d = c.as_dict()
    return [condition_tag(c), c.statement, c.eq, number(c.value), number(c.bound), number(c.margin),
            origin_text(d), applies_text(d)]


def conditions_html(checks) -> str:
    """HTML table of condition results (tags coloured).

    Parameters
    ----------
    checks : list of CheckResult
        The results.
    """
    rows = []
    for c in checks:
        cells = [_e(x) for x in condition_row(c)]
        cls = "pass" if cells[0] == "PASS" else "fail"
        cells[0] = f'<b class="{cls}">{cells[0]}</b>'
        if c.detail:
            cells[1] += f"<br><small>{_e(c.detail)}</small>"
        rows.append(cells)
    return table_html(CONDITION_HEAD, rows, escape=False)


def condition_html(c) -> str:
    """One condition result as HTML.

    Parameters
    ----------
    c : CheckResult
        The result.
    """
    return f'<div class="smcgen">{STYLE}{conditions_html([c])}</div>'


def condition_markdown(c) -> str:
    """One condition result as Markdown.

    Parameters
    ----------
    c : CheckResult
        The result.
    """
    return table_markdown(CONDITION_HEAD, [condition_row(c)]) + (f"\n\n{c.detail}" if c.detail else "")


# --- laws ----------------------------------------------------------------------------------------
def _range(lo: float, hi: float) -> str:
    return f"[{number(lo)}, {number(hi)}]"


def law_tables(law) -> dict:
    """``{section: (head, rows)}`` of a law: options, signals, parameters (with provenance).

    Parameters
    ----------
    law : Law
        The law.
    """
    rng = law.input_ranges
    values = law.resolve()
    return {
        "structural options": (["option", "value", "meaning"], [list(r) for r in law.option_descriptions()]),
        "inputs": (["input", "unit", "meaning", "accepted range"],
                   [[s.name, s.unit, s.doc, _range(*rng[s.name])] for s in law.inputs]),
        "outputs": (["output", "unit", "meaning"],
                    [[s.name + (" (control)" if i < law.n_control else ""), s.unit, s.doc] for i, s in enumerate(law.outputs)]),
        "parameters": (["parameter", "value", "unit", "meaning", "from", "conditions", "provenance"],
                       [[p.name, number(values[p.name]), p.unit, p.doc, p.eq,
                         " and ".join(f"{p.name} {c.text}" for c in p.conditions), p.source] for p in law.params]),
    }


def _equation_html(m) -> str:
    png = latex_png(m.latex) if m.latex else None
    if png is not None:
        return f'<img alt="{_e(m.plain())}" src="{data_uri(png)}">'
    return f"<pre>{_e(m.text(unicode=True))}</pre>"


def law_html(law, checks=None) -> str:
    """A law as HTML: identity, options, signals, parameters, equations (rendered), conditions.

    Parameters
    ----------
    law : Law
        The law.
    checks : list of CheckResult, optional
        Its condition results (default: :meth:`Law.conditions` at the default values).
    """
    checks = law.conditions(law.resolve()) if checks is None else checks
    out = [f'<div class="smcgen">{STYLE}<h3>{_e(law.title)} <code>{_e(law.name)}</code></h3>',
           f"<p>{_e(law.source)}; Ts = {_e(repr(law.Ts))} s; {law.nz} reals of memory, "
           f"{law.step_function.n_instructions()} CasADi instructions per step</p>"]
    for title, (head, rows) in law_tables(law).items():
        if rows:
            out.append(f"<h4>{_e(title.capitalize())}</h4>" + table_html(head, rows))
    eqs = items(law)
    if eqs:
        out.append("<h4>Equations</h4>" + table_html(["", "from", "equation"], [
            [_e(m.name), _e(m.eq), _equation_html(m)] for m in eqs], escape=False))
    out.append("<h4>Conditions</h4>" + (conditions_html(checks) if checks else "<p>none declared</p>"))
    return "".join(out) + "</div>"


def law_markdown(law, checks=None) -> str:
    """A law as Markdown (equations as ``$$ LaTeX $$``).

    Parameters
    ----------
    law : Law
        The law.
    checks : list of CheckResult, optional
        Its condition results (default: at the default values).
    """
    checks = law.conditions(law.resolve()) if checks is None else checks
    out = [f"### {law.title} (`{law.name}`)", f"{law.source}; Ts = {law.Ts!r} s"]
    for title, (head, rows) in law_tables(law).items():
        if rows:
            out += [f"#### {title.capitalize()}", table_markdown(head, rows)]
    eqs = items(law)
    if eqs:
        out.append("#### Equations")
        for m in eqs:
            body = f"$$ {m.latex} $$" if m.latex else f"`{m.plain()}`"
            out.append(f"{m.name}" + (f" ({m.eq})" if m.eq else "") + f":\n\n{body}")
    out += ["#### Conditions", table_markdown(CONDITION_HEAD, [condition_row(c) for c in checks]) if checks else "none declared"]
    return "\n\n".join(out)


# --- plants (decoupling analysis) ------------------------------------------------------------------
def decoupling_html(res) -> str:
    """A decoupling analysis as HTML (its text, and the facts in a table).

    Parameters
    ----------
    res : DecouplingResult
        The analysis.
    """
    rows = [["states n", str(res.n)], ["inputs u", ", ".join(res.inputs)], ["outputs y", ", ".join(res.outputs)],
            ["relative degrees", str(res.relative_degrees)], ["rank of D", str(res.rank)],
            ["decouplable", ("yes: " if res.decouplable else "no: ") + res.reason]]
    return (f'<div class="smcgen">{STYLE}<h3>Inverse-system decoupling of {_e(res.plant)}</h3>'
            f"{table_html(['', ''], rows)}<pre>{_e(res.text())}</pre></div>")


def decoupling_markdown(res) -> str:
    """A decoupling analysis as Markdown.

    Parameters
    ----------
    res : DecouplingResult
        The analysis.
    """
    return f"### Inverse-system decoupling of {res.plant}\n\n```\n{res.text()}\n```"


def plant_html(plant, res) -> str:
    """A plant as HTML: its signals and parameters, then its decoupling analysis.

    Parameters
    ----------
    plant : Plant
        The plant.
    res : DecouplingResult
        Its decoupling analysis.
    """
    sig = [[kind, s.name, s.unit, s.doc] for kind, group in (("state", plant.states), ("input", plant.inputs),
                                                            ("disturbance", plant.disturbances), ("output", plant.outputs))
           for s in group]
    par = [[p.name, number(p.default), p.unit, p.doc, p.source] for p in plant.params]
    return (f'<div class="smcgen">{STYLE}<h3>{_e(plant.title)} <code>{_e(plant.name)}</code></h3>'
            + table_html(["", "signal", "unit", "meaning"], sig)
            + (table_html(["parameter", "value", "unit", "meaning", "provenance"], par) if par else "")
            + "</div>" + decoupling_html(res))


# --- simulation results --------------------------------------------------------------------------
def result_rows(r) -> list[list[str]]:
    """``[kind, signal, min, max, last]`` of every signal of a run.

    Parameters
    ----------
    r : SimResult
        The run.
    """
    rows = []
    for kind, names, data in (("law output", r.output_names, r.out), ("measurement", r.measurement_names, r.y),
                              ("state", r.state_names, r.x[:-1])):
        for j, n in enumerate(names):
            col = np.asarray(data[:, j], dtype=float)
            fin = col[np.isfinite(col)]
            rows.append([kind, n, number(fin.min()) if fin.size else "-", number(fin.max()) if fin.size else "-",
                         number(col[-1]) if col.size else "-"])
    return rows


def result_summary(r) -> str:
    """One line: engine, samples, time span, status, diverged.

    Parameters
    ----------
    r : SimResult
        The run.
    """
    span = f"t = {number(r.t[0])} .. {number(r.t[-1])} s" if len(r.t) else "no samples"
    return (f"{r.label or 'run'}: {len(r.t)} samples, {span}, status {r.status}, "
            f"{'DIVERGED' if r.diverged() else 'finite'}, {r.wall_time:.3g} s wall")


def result_html(r) -> str:
    """A simulation result as HTML (summary and signal ranges; ``.plot()`` draws it).

    Parameters
    ----------
    r : SimResult
        The run.
    """
    return (f'<div class="smcgen">{STYLE}<p>{_e(result_summary(r))}</p>'
            + table_html(["", "signal", "min", "max", "last"], result_rows(r)) + "</div>")


def result_markdown(r) -> str:
    """A simulation result as Markdown.

    Parameters
    ----------
    r : SimResult
        The run.
    """
    return result_summary(r) + "\n\n" + table_markdown(["", "signal", "min", "max", "last"], result_rows(r))


def plot_result(r, signals=None, ax=None):
    """Plot signals of a run against time; returns the matplotlib Figure.

    Parameters
    ----------
    r : SimResult
        The run.
    signals : list of str, optional
        Names (law outputs, measurements, states, exogenous signals); default: every law output and
        measurement.
    ax : matplotlib Axes or sequence of Axes, optional
        Where to draw (one per signal); default: a new figure, one row per signal.
    """
    from matplotlib.figure import Figure  # matplotlib is loaded only when a plot is asked for

    names = list(signals) if signals is not None else list(r.output_names) + list(r.measurement_names)
    if ax is None:
        fig = Figure(figsize=(7.0, 1.6 * max(1, len(names))), layout="constrained")
        axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0] if names else []
    else:
        axes = list(np.atleast_1d(ax))
        if len(axes) != len(names):
            raise ValueError(f"plot: {len(names)} signals need {len(names)} axes, got {len(axes)}")
        fig = axes[0].figure
    for a, n in zip(axes, names):
        a.plot(r.t, r[n], lw=0.8)
        a.set_ylabel(n)
        a.grid(True, alpha=0.3)
    if len(axes):
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(r.label or "run")
    return fig
