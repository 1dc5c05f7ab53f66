"""Readable math for ``smcgen inspect`` and the HTML report.

A law lists its equations with :meth:`smcgen.core.law.Law.math` as ``(name, expression, reference)``
entries: the expression is a SymPy expression or relation (``sympy.Eq(u, ...)``) or a LaTeX string.
This module turns them into

* terminal text: ``sympy.pretty`` (Unicode when the terminal's encoding can show it, else ASCII);
* LaTeX: ``sympy.latex``;
* self-contained images: LaTeX rendered by matplotlib's mathtext to PNG data URIs (no MathJax, no
  network), with the LaTeX source as the fallback for constructs mathtext does not know.

:func:`derived_math` is the default of ``Law.math``: the step's outputs read off the CasADi graph
(converted to SymPy instruction by instruction), when the graph is small enough to be readable.
"""
from __future__ import annotations

import base64
import functools
import io
import math
import re
import sys
from dataclasses import dataclass

import sympy as sp
from sympy.printing.pretty.pretty import PrettyPrinter
from sympy.printing.pretty.pretty_symbology import modifier_dict, pretty_use_unicode
from sympy.printing.pretty.stringpict import prettyForm
from smcgen.core.translate import casadi_to_sympy
from smcgen.core.diskcache import cached, key_digest, source_digest

__all__ = ["MathItem", "pretty_text", "items", "derived_math", "short_float", "readable_numbers", "docstring_math",
           "latex_png", "data_uri"]

MAX_DERIVED_INSTRUCTIONS = 300


@dataclass
class MathItem:
    """One readable equation of a law: its name, a SymPy object or LaTeX (plain text when ``is_text``)
    and the equation it implements.
    """

    name: str
    expr: object  # SymPy object or LaTeX string (plain text when is_text)
    eq: str = ""
    is_text: bool = False  # an equation as the law's documentation writes it (no LaTeX)

    @property
    def latex(self) -> str:
        if self.is_text:
            return ""
        return self.expr if isinstance(self.expr, str) else sp.latex(self.expr)

    def text(self, unicode: bool | None = None) -> str:
        if isinstance(self.expr, str):
            return self.expr
        if unicode is None:
            unicode = _terminal_unicode()
        return pretty_text(self.expr, unicode)

    def plain(self) -> str:
        return self.expr if isinstance(self.expr, str) else sp.sstr(self.expr)

    def as_dict(self) -> dict:
        return {"name": self.name, "eq": self.eq, "text": self.plain(), "latex": self.latex, "is_text": self.is_text}


def _accent_subscript(name: str) -> bool:
    """True when SymPy's pretty printer would read a subscript of ``name`` as an accent.

    SymPy prints ``x1_ref_ddot`` as ``x_1_ref_ḋ``: the subscript ``ddot`` ends with the accent word
    ``dot``, so its ``d`` gets a dot.  Such names are printed as written instead.
    """
    parts = name.split("_")[1:]
    return any(p.lower().endswith(k) and len(p) > len(k) for p in parts for k in modifier_dict)


class _NamePrinter(PrettyPrinter):
    """SymPy's pretty printer, except that a symbol whose subscripts would turn into accents
    (:func:`_accent_subscript`) is printed as written: its first part as SymPy shows it (a Greek
    letter), the rest verbatim (``theta_ref_ddot`` -> ``θ_ref_ddot``, ``x1_ref_ddot`` as written)."""

    def _print_Symbol(self, e, bold_name=False):
        if not _accent_subscript(e.name):
            return super()._print_Symbol(e, bold_name)
        head, rest = e.name.split("_", 1)
        first = str(super()._print_Symbol(sp.Symbol(head), bold_name)) if head.isalpha() else head
        return prettyForm(first + "_" + rest)


def pretty_text(expr, unicode: bool = True) -> str:
    """``expr`` as terminal text (``sympy.pretty``), signal names kept readable.

    Parameters
    ----------
    expr : sympy.Basic
        The expression or relation.
    unicode : bool, optional
        Unicode (Greek letters, subscripts) or plain ASCII.

    Returns
    -------
    str
        The text; a name such as ``x1_ref_ddot`` stays ``x1_ref_ddot``, never ``x_1_ref_ḋ``.
    """
    flag = pretty_use_unicode(unicode)  # as sympy.pretty does: the symbol tables follow the flag
    try:
        return _NamePrinter({"use_unicode": unicode, "wrap_line": False}).doprint(expr)
    finally:
        pretty_use_unicode(flag)


def _terminal_unicode() -> bool:
    enc = (getattr(sys.stdout, "encoding", None) or "ascii").lower()
    return "utf" in enc


def items(law) -> list[MathItem]:
    """The law's :meth:`math` entries as :class:`MathItem` objects."""
    out = []
    for entry in law.math() or []:
        if isinstance(entry, MathItem):
            out.append(entry)
        else:
            name, expr, *rest = entry
            out.append(MathItem(str(name), expr, str(rest[0]) if rest else ""))
    return out


def derived_math(law, max_instructions: int = MAX_DERIVED_INSTRUCTIONS) -> list[MathItem]:
    """Outputs (and, when small, state updates) of the law's step, from its CasADi graph."""
    f = law.step_function
    n = f.n_instructions()
    if n > max_instructions:
        doc = docstring_math(law)
        note = MathItem("step", f"{n} CasADi instructions: too large to print term by term; the law declares no math()"
                        + ("; its documented equations:" if doc else ""), "", is_text=True)
        return [note] + doc
    z = []
    for s in law.slots:
        z += [sp.Symbol(s.name, real=True)] if s.size == 1 else [sp.Symbol(f"{s.name}_{i}", real=True) for i in range(s.size)]
    w = []
    for s in law.inputs:
        w += [sp.Symbol(s.name, real=True)] if s.size == 1 else [sp.Symbol(f"{s.name}_{i}", real=True) for i in range(s.size)]
    p = [sp.Symbol(name, real=True) for name in law.params.names]
    out, zn = casadi_to_sympy(f, [z, w, p])
    out, zn = [readable_numbers(v) for v in out], [readable_numbers(v) for v in zn]
    # no sympy.simplify: its cost explodes on trigonometric laws (minutes for a 90-operation step)
    res = [MathItem(f"output {s.name}", sp.Eq(sp.Symbol(s.name), v, evaluate=False), "step") for s, v in zip(law.outputs, out)]
    if n <= max_instructions // 3:
        res += [MathItem(f"next {sym}", sp.Eq(sp.Symbol(f"{sym}^+"), v), "state update") for sym, v in zip(z, zn)]
    return res


def short_float(v: float) -> sp.Float:
    """``v`` as a SymPy Float printed with the digits of its shortest round-trip decimal (``repr``).

    ``0.05`` prints as ``0.05`` (not ``1/20`` nor ``0.0500000000000000``), ``1/3`` as
    ``0.3333333333333333``: the number the parameter or the C literal holds, at double precision.
    """
    r = repr(float(v))
    mant = r.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    digits = len(mant.rstrip("0")) if "e" not in r else len(mant)
    return sp.Float(r, max(2, digits))


def readable_numbers(expr):
    """``expr`` with every non-integer rational constant shown as a float (:func:`short_float`).

    The symbolic analysis converts CasADi's double constants to exact rationals; folded products of
    them (``Ts`` times a gain, say) become fractions of 20 to 90 digits, which say nothing to a reader.
    """
    if not isinstance(expr, sp.Basic):
        return expr
    nums = [a for a in expr.atoms(sp.Rational) if not a.is_Integer] + list(expr.atoms(sp.Float))
    return expr.xreplace({a: short_float(_display_value(a)) for a in nums}) if nums else expr


def _display_value(a) -> float:
    """A translated constant as shown: a 17-digit float (a folded product, or ``1/3`` as a double) reads
    as the nearby short rational when one lies within 1e-15 relative (``0.06999999999999999`` -> 0.07)."""
    v = float(a)
    if isinstance(a, sp.Float) and v != 0 and math.isfinite(v):
        r = sp.nsimplify(v, rational=True)
        if abs(float(r) - v) <= 1e-15 * abs(v):
            return float(r)
    return v


def docstring_math(law) -> list[MathItem]:
    """The equations of the law's module docstring: its first ``::`` literal block, one item per equation."""
    mod = sys.modules.get(type(law).__module__)
    doc = (getattr(mod, "__doc__", None) or type(law).__doc__ or "")
    if "::" not in doc:
        return []
    lines = doc.split("::", 1)[1].split("\n")[1:]
    block, indent = [], None
    for ln in lines:
        if not ln.strip():
            if block:
                break
            continue
        ind = len(ln) - len(ln.lstrip())
        if indent is None:
            indent = ind
        if ind < indent or indent == 0:
            break
        if ind > indent and block:
            block[-1] += " " + ln.strip()
        else:
            block.append(ln.strip())
    out = []
    for eq in block:
        m = re.search(r"\s{2,}(\([^()]*\))\s*$", eq)
        ref = m.group(1).strip("()") if m else ""
        body = eq[: m.start()].strip() if m else eq
        out.append(MathItem("documented equation", " ".join(body.split()), f"Eq. {ref}" if ref and ref[0].isdigit() else ref,
                            is_text=True))
    return out


# --- images --------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def latex_png(latex: str, fontsize: int = 13) -> bytes | None:
    """PNG of ``$latex$`` rendered by matplotlib mathtext, or None if mathtext cannot parse it.

    Each distinct equation is rendered once per process and kept in the on-disk cache
    (:func:`smcgen.core.diskcache.cached`, keyed by the LaTeX, the font size, matplotlib's version
    and this module's source).
    """
    import matplotlib

    key = key_digest("latex_png", latex, fontsize, matplotlib.__version__, source_digest(sys.modules[__name__]))
    return cached("equations", key, lambda: _render_png(latex, fontsize))


def _render_png(latex: str, fontsize: int) -> bytes | None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    # the figure's dpi is the output's, so the tight bounding box and the image parse the text once
    fig = Figure(figsize=(0.01, 0.01), dpi=110)
    fig.text(0, 0, f"${_mathtext(latex)}$", fontsize=fontsize)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", pad_inches=0.04, transparent=False,
                    facecolor="white", metadata={"Software": None})
    except (ValueError, RuntimeError):
        return None
    return buf.getvalue()


def _mathtext(latex: str) -> str:
    """LaTeX spellings mathtext lacks, mapped to the ones it has (same rendering)."""
    t = latex.replace("\\limits", "")
    t = re.sub(r"\\(le|ge)(?![A-Za-z])", lambda m: "\\" + m.group(1) + "q", t)
    return re.sub(r"\\sqrt(\d)", r"\\sqrt{\1}", t)


def data_uri(png: bytes) -> str:
    """A PNG image as a ``data:`` URI (an ``<img>`` of a self-contained HTML page)."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
