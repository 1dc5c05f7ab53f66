"""Parameter files: a law's parameter values and assumptions from a TOML or JSON file (``--params FILE``).

Two layouts, TOML (``.toml``, read with :mod:`tomllib`) or JSON (``.json``)::

    # flat: every entry is a parameter or an assumption of the law
    lam = 25.0
    kappa = 180.0

    # nested: a "parameters" table, and optional other top-level keys
    law = "dc_motor_smc"          # optional: the file is refused for any other law
    [parameters]                  # parameters (or assumptions, as with --set)
    lam = 25.0
    [assumptions]                 # optional: assumptions only
    G_tilde_max = 40.0
    [tuning]                      # optional: the file came from a tuning run
    cost = 0.0123
    scenes = ["dc_motor:step", "dc_motor:sine"]
    seed = 0
    budget = 200

Other top-level keys of the nested layout are kept in :attr:`ParamFile.provenance` and otherwise
ignored.  Every value must be a finite number; every name must be a parameter or an assumption of the
law (an unknown name is refused with a suggestion); every parameter is checked against its
conditions and the law's relations (:meth:`smcgen.core.params.ParamSet.resolve`), every assumption
against its own.  ``--params FILE`` and ``--set name=value`` compose, ``--set`` winning
(:func:`law_overrides`).

When the file carries ``tuning``, the generated header records that the defaults came from a tuning
run (cost, scenes, seed, budget): :meth:`ParamFile.header_notes`.

API::

    pf = load_params("tuned.json", law)     # -> ParamFile(values, assumptions, provenance)
    ov = law_overrides(law, "tuned.json", {"lam": 30.0})   # file, then --set
    ov.values, ov.assumptions                # parameter and assumption overrides
"""
from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from smcgen.core.law import Law
from smcgen.core.params import SmcgenError
from smcgen.core.tables import fmt
from smcgen.core.util import did_you_mean

TUNING_KEYS = ("cost", "scenes", "seed", "budget")


class ParamFileError(SmcgenError):
    """A parameter file that is missing, malformed, or names what the law does not have (exit code 2)."""

    exit_code = 2


@dataclass(frozen=True)
class ParamFile:
    """The validated contents of a parameter file for one law.

    Attributes
    ----------
    values : dict
        The parameters the file sets, ``{name: value}`` (only those it names), each checked against
        its conditions together with the law's other defaults.
    assumptions : dict
        The assumptions the file sets (quantities only the stability conditions use).
    provenance : dict
        ``{"file": file name, "format": "toml" | "json", "law": the file's law or None,
        "tuning": the tuning record or None, "extra": other top-level keys}``.
    path : pathlib.Path
        Where the file was read.
    """

    values: dict
    assumptions: dict
    provenance: dict
    path: Path = field(compare=False, default=Path("."))

    @property
    def tuning(self) -> dict | None:
        """The file's ``tuning`` record (cost, scenes, seed, budget, ...), or None."""
        return self.provenance.get("tuning")

    def header_notes(self) -> list[str]:
        """Lines for the generated header: where the defaults came from."""
        name = self.provenance["file"]
        if self.tuning is None:
            return [f"Parameter defaults from the parameter file {name}."]
        t = self.tuning
        parts = []
        if "cost" in t:
            parts.append((f"{t['metric']} " if isinstance(t.get("metric"), str) else "") + f"cost {fmt(t['cost'])}")
        if "scenes" in t:
            scenes = t["scenes"] if isinstance(t["scenes"], list) else [t["scenes"]]
            parts.append(("scenes " if len(scenes) != 1 else "scene ") + ", ".join(str(s) for s in scenes))
        if "seed" in t:
            parts.append(f"seed {t['seed']}")
        if "budget" in t:
            parts.append(f"budget {fmt(t['budget'])}")
        return [f"Parameter defaults from a tuning run ({name}): " + (", ".join(parts) if parts else "no record of cost or scenes") + "."]

    def defaults_doc(self) -> str:
        """What ``<law>_params_default`` fills in, for the generated header."""
        return (f"the tuned parameter values of {self.provenance['file']}" if self.tuning is not None
                else f"the parameter values of {self.provenance['file']}")


@dataclass(frozen=True)
class RawParamFile:
    """A parsed parameter file before it is checked against a law (see :func:`read_param_file`)."""

    path: Path
    format: str
    entries: dict  # the "parameters" table (or every entry of a flat file)
    assumptions: dict  # the "assumptions" table of a nested file
    law: str | None
    tuning: dict | None
    extra: dict


def _number(path: Path, where: str, name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ParamFileError(f"parameter file {path.name}: {where}{name} = {v!r} is not a number"
                             + ("; a flat file holds only name = number entries (put other keys beside a [parameters] table)"
                                if not where else ""))
    v = float(v)
    if not math.isfinite(v):
        raise ParamFileError(f"parameter file {path.name}: {where}{name} = {v!r} violates {name} finite")
    return v


def read_param_file(path: str | Path) -> RawParamFile:
    """Parse a TOML or JSON parameter file (see the module docstring); every failure is one clear line."""
    p = Path(path).expanduser()
    if not p.is_file():
        raise ParamFileError(f"parameter file {str(path)!r} does not exist; give a .toml or .json file of name = value entries")
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ParamFileError(f"parameter file {p.name}: unknown format {p.suffix or '(no suffix)'!r}; use .toml or .json")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamFileError(f"parameter file {p.name} cannot be read: {exc}") from None
    if suffix == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParamFileError(f"parameter file {p.name}: TOML syntax error: {exc}") from None
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ParamFileError(f"parameter file {p.name}: JSON syntax error at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
        if not isinstance(data, dict):
            raise ParamFileError(f"parameter file {p.name}: the top level is a {type(data).__name__}, not an object of name: value entries")
    fmt_name = suffix[1:]
    if "parameters" in data:
        entries = data["parameters"]
        if not isinstance(entries, dict):
            raise ParamFileError(f"parameter file {p.name}: 'parameters' is a {type(entries).__name__}, not a table of name = value")
        assumptions = data.get("assumptions", {})
        if not isinstance(assumptions, dict):
            raise ParamFileError(f"parameter file {p.name}: 'assumptions' is a {type(assumptions).__name__}, not a table of name = value")
        law = data.get("law")
        if law is not None and not isinstance(law, str):
            raise ParamFileError(f"parameter file {p.name}: 'law' = {law!r} is not a law name")
        tuning = data.get("tuning")
        if tuning is not None:
            tuning = _check_tuning(p, tuning)
        extra = {k: v for k, v in data.items() if k not in ("parameters", "assumptions", "law", "tuning")}
        entries = {k: _number(p, "parameters.", k, v) for k, v in entries.items()}
        assumptions = {k: _number(p, "assumptions.", k, v) for k, v in assumptions.items()}
        both = sorted(set(entries) & set(assumptions))
        if both:
            raise ParamFileError(f"parameter file {p.name}: {both[0]!r} is set in both 'parameters' and 'assumptions'; keep one")
        return RawParamFile(p, fmt_name, entries, assumptions, law, tuning, extra)
    if "tuning" in data or "assumptions" in data:
        raise ParamFileError(f"parameter file {p.name}: 'tuning' or 'assumptions' needs the nested layout: "
                             "put the values in a 'parameters' table beside it")
    return RawParamFile(p, fmt_name, {k: _number(p, "", k, v) for k, v in data.items()}, {}, None, None, {})


def _check_tuning(p: Path, tuning) -> dict:
    if not isinstance(tuning, dict):
        raise ParamFileError(f"parameter file {p.name}: 'tuning' is a {type(tuning).__name__}, not a table (cost, scenes, seed, budget)")
    t = dict(tuning)
    for k in ("cost", "budget"):
        if k in t and (isinstance(t[k], bool) or not isinstance(t[k], (int, float))):
            raise ParamFileError(f"parameter file {p.name}: tuning.{k} = {t[k]!r} is not a number")
    if "seed" in t and (isinstance(t["seed"], bool) or not isinstance(t["seed"], int)):
        raise ParamFileError(f"parameter file {p.name}: tuning.seed = {t['seed']!r} is not an integer")
    if "scenes" in t:
        sc = t["scenes"]
        if isinstance(sc, str):
            sc = [sc]
        if not isinstance(sc, list) or not all(isinstance(s, str) for s in sc):
            raise ParamFileError(f"parameter file {p.name}: tuning.scenes = {t['scenes']!r} is not a list of scene names")
        t["scenes"] = sc
    return t


def _names(law: Law) -> tuple[set, set]:
    return set(law.params.names), (set(law.assumptions.names) if len(law.assumptions) else set())


def load_params(path: str | Path, law: Law) -> ParamFile:
    """The parameter file ``path`` checked against ``law``.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` or ``.json`` file, flat (``name = value``) or nested (``parameters`` table and
        optional ``assumptions``, ``law``, ``tuning`` and other keys).
    law : Law
        The law the values are for.

    Returns
    -------
    ParamFile
        ``values`` (parameters), ``assumptions``, ``provenance``.

    Raises
    ------
    ParamFileError
        Missing or malformed file, a name the law does not have, a file written for another law.
    ParameterError
        A value that breaks its parameter's conditions (exit code 3).
    """
    raw = read_param_file(path)
    return check_params(raw, law)


def check_params(raw: RawParamFile, law: Law, check_values: bool = True) -> ParamFile:
    """A parsed parameter file (:func:`read_param_file`) checked against ``law``: its names always,
    its values against their conditions unless ``check_values`` is false (the caller checks them
    once composed with ``--set``, :func:`law_overrides`)."""
    p = raw.path
    for where, name in (("law", raw.law), ("tuning.law", (raw.tuning or {}).get("law"))):
        if name is not None and name != law.name:
            raise ParamFileError(f"parameter file {p.name} is for law {name!r} ({where}), not {law.name!r}; "
                                 f"use it with {name} or change its {where!r} entry")
    pnames, anames = _names(law)
    known = pnames | anames
    for k in list(raw.entries) + list(raw.assumptions):
        if k not in known or (k in raw.assumptions and k not in anames):
            what = "assumption" if k in raw.assumptions else "parameter or assumption"
            pool = anames if k in raw.assumptions else known
            raise ParamFileError(f"parameter file {p.name}: unknown {what} {k!r} of law {law.name}{did_you_mean(k, pool)}; "
                                 f"known: {', '.join(sorted(pool)) or 'none'}")
    values = {k: v for k, v in raw.entries.items() if k in pnames}
    assumptions = {**{k: v for k, v in raw.entries.items() if k in anames}, **raw.assumptions}
    owner = f"{law.title} (parameter file {p.name})"
    if check_values:
        law.params.resolve(owner, values)  # conditions of every parameter and the relations between them
        if assumptions:
            law.assumptions.resolve(owner, assumptions)
    prov = {"file": p.name, "format": raw.format, "law": raw.law, "tuning": raw.tuning, "extra": raw.extra}
    return ParamFile(values, assumptions, prov, p)


# --- --set and the composition of both --------------------------------------------------------------
def parse_sets(items) -> dict[str, float]:
    """``["name=value", ...]`` (``--set``) as ``{name: float}``; one-line error on a malformed item."""
    out = {}
    for it in items or []:
        if "=" not in it:
            raise SmcgenError(f"--set {it!r}: expected name=value")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise SmcgenError(f"--set {it!r}: value {v!r} is not a number") from None
    return out


def split_sets(law: Law, sets: Mapping[str, float]) -> tuple[dict, dict]:
    """``sets`` split into (parameter overrides, assumption overrides); unknown names are refused."""
    pnames, anames = _names(law)
    unknown = set(sets) - pnames - anames
    if unknown:
        k = sorted(unknown)[0]
        raise SmcgenError(f"{law.title}: --set {k}: unknown parameter or assumption{did_you_mean(k, pnames | anames)}; "
                          f"known: {', '.join(sorted(pnames | anames))}")
    return {k: v for k, v in sets.items() if k in pnames}, {k: v for k, v in sets.items() if k in anames}


@dataclass(frozen=True)
class Overrides:
    """A law's parameter and assumption overrides from ``--params FILE`` and ``--set`` (``--set`` wins)."""

    values: dict = field(default_factory=dict)
    assumptions: dict = field(default_factory=dict)
    file: ParamFile | None = None

    def __bool__(self) -> bool:
        return bool(self.values or self.assumptions or self.file is not None)


def law_overrides(law: Law, params: str | Path | ParamFile | None = None, sets: Mapping[str, float] | None = None) -> Overrides:
    """Compose a parameter file and ``--set`` values for ``law``: the file first, ``--set`` on top.

    Every name is checked (unknown names refused with a suggestion) and the composed parameters
    against their conditions, so a file value that breaks a condition but is replaced by ``--set``
    passes, and a ``--set`` value that breaks one is refused.
    """
    pf = params if isinstance(params, ParamFile) or params is None else check_params(read_param_file(params), law, False)
    psets, asets = split_sets(law, dict(sets or {}))
    values = {**(pf.values if pf else {}), **psets}
    assumptions = {**(pf.assumptions if pf else {}), **asets}
    owner = law.title + (f" (parameter file {pf.provenance['file']}" + (" and --set)" if sets else ")") if pf else "")
    if values:
        law.params.resolve(owner, values)
    if assumptions:
        law.assumptions.resolve(owner, assumptions)
    return Overrides(values, assumptions, pf)


def file_law(params: str | Path | None) -> str | None:
    """The ``law`` entry (or ``tuning.law``) of a parameter file (None without a file or entry)."""
    if params is None:
        return None
    raw = read_param_file(params)
    return raw.law or (raw.tuning or {}).get("law")


def merged_sets(law: Law, params: str | Path | None, sets: Mapping[str, float] | None) -> tuple[dict, ParamFile | None]:
    """``--params FILE`` then ``--set`` (which wins) as one ``{name: value}`` of parameters and
    assumptions, and the file (None without one); see :func:`law_overrides` for the split form."""
    ov = law_overrides(law, params, sets)
    return {**ov.values, **ov.assumptions}, ov.file




#: help text of --params, shared by every command that reads a parameter file
PARAMS_HELP = ("parameter values (and assumptions) from a TOML or JSON file: name = value entries, or a 'parameters' "
               "table (see docs/parameter-files.md); --set wins over the file")
SET_HELP = "override a parameter (or assumption) of the law, checked against its conditions (repeatable; wins over --params)"


def add_arguments(sp, set_help: str = SET_HELP, with_set: bool = True) -> None:
    """Add ``--params FILE`` (and ``--set NAME=VALUE``) to a command's argument parser."""
    sp.add_argument("--params", metavar="FILE", help=PARAMS_HELP)
    if with_set:
        sp.add_argument("--set", action="append", metavar="NAME=VALUE", help=set_help)


def command_law(law_key: str | None, candidates, params: str | Path | None, what: str) -> str:
    """The one law ``--params`` / ``--set`` apply to in a command over several laws.

    ``law_key`` (``--law``) first, else the parameter file's ``law`` entry, else the only candidate.
    """
    candidates = list(candidates)
    key = law_key or file_law(params)
    if key is None:
        if len(candidates) == 1:
            return candidates[0]
        raise SmcgenError(f"--params/--set apply to one law and {what} has {len(candidates)} "
                          f"({', '.join(candidates)}): choose one with --law")
    if key not in candidates:
        src = "--law" if law_key else f"parameter file {Path(params).name} (law = {key!r})"
        raise SmcgenError(f"{src}: law {key!r} is not part of {what}{did_you_mean(key, candidates)}; laws: {', '.join(candidates)}")
    return key


__all__ = ["ParamFile", "ParamFileError", "Overrides", "RawParamFile", "load_params", "check_params", "read_param_file",
           "law_overrides", "merged_sets", "parse_sets", "split_sets", "file_law", "add_arguments", "command_law", "PARAMS_HELP"]
