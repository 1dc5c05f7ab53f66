"""FMI 2.0 co-simulation units of a law: ``modelDescription.xml`` and the FMI C API around the generated C.

The unit is rendered from the law's own metadata (:class:`~smcgen.core.law.Law`: its inputs, outputs,
parameters with units, defaults, conditions and equations, input ranges, structural options) and
its generated ``<prefix>.h`` / ``<prefix>.c``; nothing about the law is written twice:

* :func:`fmu_spec` -- the :class:`FmuSpec` both templates receive (variables with value references,
  causality, variability, start values, ranges, the C field each one reads or writes, and the C test
  of a parameter's conditions);
* :func:`fmu_sources` -- ``{archive path: text}``: ``modelDescription.xml`` (template
  ``templates/fmu/modelDescription.xml.jinja``) and ``sources/`` with the law's C and
  ``<prefix>_fmi2.c`` (template ``templates/fmu/fmi2.c.jinja``, the FMI 2.0 C API);
* :func:`fmu_archive` -- the ``.fmu`` (a zip) of those files and the binary, byte-identical for
  identical inputs (fixed time stamps, sorted entries).

FMI 2.0, not 3.0: it is the version Simulink's FMU Import block, OpenModelica, Dymola and FMPy all
import, and a co-simulation unit of a sampled law needs nothing FMI 3.0 adds (clocks, arrays,
binary variables).  The communication step is the law's ``Ts`` (``canHandleVariableCommunicationStepSize``
is false; ``fmi2DoStep`` with another step size returns ``fmi2Error``).  Status mapping of the
law's step: 0 (OK) -> ``fmi2OK``; 1 (a NaN/Inf input) and 2 (a NaN/Inf result) -> ``fmi2Error``;
3 (an input outside its accepted range) -> ``fmi2Warning``; every non-OK step is logged through the
importer's logger, leaves the law memory unchanged and holds the last outputs (the law's guard).
"""
from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import jinja2

from smcgen import __version__
from smcgen.core.law import Law

from smcgen.codegen.spec import law_prefix

TEMPLATES = Path(__file__).parent / "templates" / "fmu"
FMI_VERSION = "2.0"
PLATFORM = "linux64"  # the binary built with the host compiler
STEP_TOLERANCE = 1e-9  # relative: a communication step h is accepted when |h - Ts| <= 1e-9 Ts
STATUS_TEXT = {
    0: "OK",
    1: "an input was NaN or +/-Inf",
    2: "an output or a value of the next state came out NaN or +/-Inf",
    3: "an input was outside its accepted range",
}
STATUS_FMI = {0: "fmi2OK", 1: "fmi2Error", 2: "fmi2Error", 3: "fmi2Warning"}


@functools.lru_cache(maxsize=None)
def environment(xml: bool) -> jinja2.Environment:
    """The Jinja2 environment of the FMU templates (``xml``: values escaped for XML attributes)."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=xml,
    )


@dataclass(frozen=True)
class FmuVariable:
    """One scalar variable of the unit.

    Attributes
    ----------
    name : str
        Variable name (flat naming: ``theta``, ``in_min.theta``, ``s[0]``).
    vr : int
        Value reference (unique per base type).
    kind : str
        ``"input"``, ``"output"``, ``"parameter"``, ``"in_min"``, ``"in_max"`` or ``"status"``.
    causality, variability : str
        FMI 2.0 attributes.
    initial : str
        FMI 2.0 ``initial`` attribute, empty when not given.
    start : str
        Start value (exact, ``repr`` of the float; ``INF``/``-INF`` as in XML Schema), empty when none.
    unit : str
        Unit (empty for a dimensionless ``-``).
    description : str
        Words, equation, conditions and provenance.
    min, max : str
        Range attributes, empty when none.
    c_ref : str
        The C lvalue behind it (``c->in.theta``, ``c->p.lam``).
    check : str
        C test of a settable value ``v`` (finite, and the parameter's conditions); empty: any value.
    check_text : str
        The same test in words, for the logged message.
    """

    name: str
    vr: int
    kind: str
    causality: str
    variability: str
    initial: str
    start: str
    unit: str
    description: str
    min: str
    max: str
    c_ref: str
    check: str
    check_text: str


@dataclass(frozen=True)
class FmuSpec:
    """What both FMU templates receive.

    Attributes
    ----------
    prefix : str
        The law's C prefix, also the FMI ``modelIdentifier`` (``<law>`` or ``<law>_f32``).
    macro : str
        The prefix in capitals (the C header's macros).
    real : str
        ``double`` or ``float``.
    precision : str
        ``double`` or ``float``.
    name, title, source : str
        The law's name, title and source.
    ts : str
        ``Ts`` exactly (``repr``).
    guid : str
        Derived from the law's C and the variable list (same law, same GUID).
    reals, integers : tuple of FmuVariable
        The variables by base type, in value-reference order.
    units : tuple of str
        Every unit used (sorted).
    options : tuple of (str, str, str)
        Structural options that apply: name, value in words, description.
    notes : tuple of str
        Header notes of the generated C (overridden defaults, parameter file, UNVERIFIED).
    sources : tuple of str
        The C files under ``sources/`` to compile.
    unchecked : tuple of str
        Parameter conditions the unit cannot test in C (checked only at generation).
    """

    prefix: str
    macro: str
    real: str
    precision: str
    name: str
    title: str
    source: str
    ts: str
    guid: str
    reals: tuple[FmuVariable, ...]
    integers: tuple[FmuVariable, ...]
    units: tuple[str, ...]
    options: tuple[tuple[str, str, str], ...]
    notes: tuple[str, ...]
    sources: tuple[str, ...]
    unchecked: tuple[str, ...]
    version: str = __version__
    fmi_version: str = FMI_VERSION
    step_tolerance: str = repr(STEP_TOLERANCE)

    @property
    def variables(self) -> tuple[FmuVariable, ...]:
        """Every variable in ``ModelVariables`` order (reals, then integers)."""
        return self.reals + self.integers

    @property
    def outputs(self) -> list[int]:
        """1-based ``ModelVariables`` indices of the outputs (``ModelStructure``)."""
        return [i + 1 for i, v in enumerate(self.variables) if v.causality == "output"]


def _xml_real(v: float) -> str:
    if math.isinf(v):
        return "INF" if v > 0 else "-INF"
    return repr(float(v))


def condition_c(text: str) -> tuple[str, str, str] | None:
    """``(C test of v, min attribute, max attribute)`` of a parameter condition's text, or None.

    Handles the texts of :mod:`smcgen.core.params` (``"> 0"``, ``">= 1"``, ``"!= 0"``,
    ``"in 0.5 <= x < 1.0"``, ``"positive integer"``, ``"positive odd integer"``); a condition given
    by other words is not translated (the unit then cannot test it).  ``min`` / ``max`` are set only
    for closed ends (FMI ranges are inclusive).

    Parameters
    ----------
    text : str
        :attr:`smcgen.core.params.Condition.text`.
    """
    t = text.strip()
    m = re.fullmatch(r"(>=|<=|>|<|!=)\s*(\S+)", t)
    try:
        if m:
            op, num = m.group(1), float(m.group(2))
            if not math.isfinite(num):
                return None
            return (f"v {op} {num!r}", repr(num) if op == ">=" else "", repr(num) if op == "<=" else "")
        m = re.fullmatch(r"in\s+(\S+)\s+(<=|<)\s+x\s+(<=|<)\s+(\S+)", t)
        if m:
            lo, a, b, hi = float(m.group(1)), m.group(2), m.group(3), float(m.group(4))
            if not (math.isfinite(lo) and math.isfinite(hi)):
                return None
            return (f"{lo!r} {a} v && v {b} {hi!r}", repr(lo) if a == "<=" else "", repr(hi) if b == "<=" else "")
    except ValueError:
        return None
    if t == "positive integer":
        return ("v > 0.0 && v == floor(v)", "", "")
    if t == "positive odd integer":
        return ("v > 0.0 && v == floor(v) && fmod(v, 2.0) == 1.0", "", "")
    return None


def _unit(u: str) -> str:
    return "" if u.strip() in ("", "-") else u


def _scalars(sig) -> list[tuple[str, str]]:
    """``(variable name, C member)`` of each scalar of a signal."""
    if sig.size == 1:
        return [(sig.name, sig.name)]
    return [(f"{sig.name}[{i}]", f"{sig.name}[{i}]") for i in range(sig.size)]


def fmu_spec(law: Law, law_files: Mapping[str, str], precision: str = "double",
             values: Mapping[str, float] | None = None, notes: list[str] | tuple[str, ...] = ()) -> FmuSpec:
    """The :class:`FmuSpec` of ``law``'s unit.

    Parameters
    ----------
    law : Law
        The law.
    law_files : mapping
        Its generated ``<prefix>.h`` / ``<prefix>.c`` in ``precision`` (the GUID is derived from them).
    precision : {"double", "float"}
        Real type of the law's C.
    values : mapping, optional
        Parameter values of the unit's start values (default: the law's defaults); they must be the
        defaults the C was generated with.
    notes : sequence of str, optional
        Header notes of the generated C, recorded in the model description.
    """
    prefix = law_prefix(law, precision)
    real = "double" if precision == "double" else "float"
    vals = law.resolve(values)
    ranges = law.input_ranges
    reals: list[FmuVariable] = []

    def add(**kw):
        reals.append(FmuVariable(vr=len(reals), **kw))

    for s in law.inputs:
        lo, hi = ranges[s.name]
        start = min(max(0.0, lo), hi)
        for name, member in _scalars(s):
            rng = f"accepted {_xml_real(lo)} .. {_xml_real(hi)}" + (f" {s.unit}" if _unit(s.unit) else "")
            add(name=name, kind="input", causality="input", variability="continuous", initial="", start=repr(start),
                unit=_unit(s.unit), description=f"{s.doc}; {rng} (outside: the step is rejected, status 3)".lstrip("; "),
                min=_xml_real(lo) if math.isfinite(lo) else "", max=_xml_real(hi) if math.isfinite(hi) else "",
                c_ref=f"c->in.{member}", check="", check_text="")
    for i, s in enumerate(law.outputs):
        role = "control signal" if i < law.n_control else "output"
        add(name=s.name, kind="output", causality="output", variability="discrete", initial="exact", start="0.0",
            unit=_unit(s.unit), description=f"{s.doc} ({role}, held between steps)".lstrip(), min="", max="",
            c_ref=f"c->out.{s.name}", check="", check_text="")
    unchecked = []
    for p in law.params:
        tests, texts, lo, hi = ["isfinite(v)"], ["finite"], "", ""
        for cond in p.conditions:
            c = condition_c(cond.text)
            if c is None:
                unchecked.append(f"{p.name} {cond.text}")
                continue
            tests.append(f"({c[0]})")
            texts.append(f"{p.name} {cond.text}")
            lo, hi = c[1] or lo, c[2] or hi
        origin = "" if p.source in ("paper", "user") else f" ({p.source})"
        cond_text = " and ".join(f"{p.name} {c.text}" for c in p.conditions)
        desc = "; ".join(x for x in (p.doc + origin, p.eq, cond_text) if x)
        add(name=p.name, kind="parameter", causality="parameter", variability="tunable", initial="exact",
            start=repr(float(vals[p.name])), unit=_unit(p.unit), description=desc, min=lo, max=hi,
            c_ref=f"c->p.{p.name}", check=" && ".join(tests), check_text=", ".join(texts))
    for side, k in (("in_min", 0), ("in_max", 1)):
        for s in law.inputs:
            bound = ranges[s.name][k]
            for name, member in _scalars(s):
                add(name=f"{side}.{name}", kind=side, causality="parameter", variability="tunable", initial="exact",
                    start=_xml_real(bound), unit=_unit(s.unit),
                    description=f"{'lowest' if k == 0 else 'highest'} accepted value of input {name} "
                                f"({law.input_range_reason(s.name)})",
                    min="", max="", c_ref=f"c->p.{side}.{member}", check="!isnan(v)", check_text="not NaN")
    integers = (FmuVariable(name="status", vr=0, kind="status", causality="output", variability="discrete", initial="exact",
                            start="0", unit="", description="status of the last step: " + "; ".join(
                                f"{k} {v}" for k, v in STATUS_TEXT.items()),
                            min="", max="", c_ref="c->status", check="", check_text=""),)
    units = tuple(sorted({v.unit for v in reals if v.unit}))
    h = hashlib.sha256()
    for fn in sorted(law_files):
        h.update(fn.encode() + b"\0" + law_files[fn].encode() + b"\0")
    h.update(json.dumps([v.__dict__ for v in reals + list(integers)], sort_keys=True).encode())
    d = h.hexdigest()
    guid = "{" + f"{d[0:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}" + "}"
    return FmuSpec(prefix=prefix, macro=prefix.upper(), real=real, precision=precision, name=law.name, title=law.title,
                   source=law.source, ts=repr(law.Ts), guid=guid, reals=tuple(reals), integers=integers, units=units,
                   options=tuple(law.option_descriptions()), notes=tuple(notes),
                   sources=(f"{prefix}.c", f"{prefix}_fmi2.c"), unchecked=tuple(unchecked))


def fmu_sources(law: Law, law_files: Mapping[str, str], precision: str = "double",
                values: Mapping[str, float] | None = None, notes: list[str] | tuple[str, ...] = ()) -> dict[str, str]:
    """``{path inside the unit: text}``: ``modelDescription.xml`` and ``sources/`` (the law's C and the FMI wrapper).

    Parameters
    ----------
    law : Law
        The law.
    law_files : mapping
        Its generated ``<prefix>.h`` / ``<prefix>.c`` in ``precision``.
    precision : {"double", "float"}
        Real type of the law's C.
    values : mapping, optional
        The parameter values the C carries as defaults (the unit's start values).
    notes : sequence of str, optional
        Header notes of the generated C.
    """
    spec = fmu_spec(law, law_files, precision, values, notes)
    files = {f"sources/{fn}": text for fn, text in law_files.items()}
    files[f"sources/{spec.prefix}_fmi2.c"] = environment(False).get_template("fmi2.c.jinja").render(fmu=spec)
    files["modelDescription.xml"] = environment(True).get_template("modelDescription.xml.jinja").render(fmu=spec)
    return files


def binary_path(prefix: str) -> str:
    """Path of the linux64 shared library inside the unit.

    Parameters
    ----------
    prefix : str
        The FMI ``modelIdentifier``.
    """
    return f"binaries/{PLATFORM}/{prefix}.so"


def fmu_archive(files: Mapping[str, str | bytes]) -> bytes:
    """The ``.fmu`` zip of ``{path: text or bytes}``: entries sorted (``modelDescription.xml`` first),
    time stamps fixed, so equal inputs give equal bytes.

    Parameters
    ----------
    files : mapping
        Paths inside the unit and their content.
    """
    buf = io.BytesIO()
    names = sorted(files, key=lambda n: (n != "modelDescription.xml", n))
    with zipfile.ZipFile(buf, "w") as zf:
        for name in names:
            data = files[name]
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            info.create_system = 3
            zf.writestr(info, data if isinstance(data, bytes) else data.encode("utf-8"))
    return buf.getvalue()
