"""The shape of a case study: its plants, laws, scenarios, result tables and plots.

A case study module in :mod:`smcgen.cases` defines one :class:`CaseStudy` subclass and exposes an
instance as ``CASE``.  The CLI (``smcgen list / inspect / simulate / generate / verify / run``)
works on any registered case study through this interface only.
"""
from __future__ import annotations

import functools
import json
import re
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

from smcgen.core.benchmark import CaseBenchmark
from smcgen.core.law import CheckResult, Law
from smcgen.core.params import SmcgenError
from smcgen.core.plant import Plant
from smcgen.core.tables import Table
from smcgen.core.simulate import ClosedLoop, SimResult
from smcgen.core.util import c_identifier, did_you_mean

__all__ = ["LawEntry", "law_factory", "Scenario", "TuningSetup", "CaseStudy"]


@dataclass
class LawEntry:
    """A law as the case study configures it (the paper's settings)."""

    key: str  # the law's global name (unique over every registered case study)
    label: str  # the paper's name
    factory: Callable[..., Law]  # factory(**options) -> Law with the case defaults
    proposed: bool = False
    generate: bool = True  # emitted into generated/
    # generated although a required condition fails (the header says UNVERIFIED): only for a paper's
    # own parameter set kept for comparison when it breaks a condition
    allow_unverified: bool = False


def law_factory(cls, Ts: float, name: str | None = None, title: str | None = None, **fixed) -> Callable[..., Law]:
    """A :class:`LawEntry` factory: ``make(Ts=Ts, **options)`` builds ``cls`` with the case's sample time,
    the ``fixed`` structural options (overridable per scene) and, for a variant, its own name and title."""

    def make(Ts=Ts, **options):
        law = cls(Ts, **{**fixed, **options})
        if name:
            law.name, law.title = name, title
        return law

    return make


@dataclass
class Scenario:
    """A simulated scene: horizon, signals, and the laws it compares.

    ``make(law)`` builds the scene's :class:`~smcgen.core.simulate.ClosedLoop` for one law; ``laws``
    names the case study's laws (:class:`LawEntry` keys) the scene runs.

    Examples
    --------
    >>> import numpy as np
    >>> from smcgen.core import ClosedLoop, Law, Plant, Scenario, Signal
    >>> class Lag(Plant):
    ...     states, x0, inputs, outputs = (Signal("y"),), (0.0,), (Signal("u"),), (Signal("y"),)
    ...     def dynamics(self, x, u, d, th):
    ...         return -x.y + u.u
    >>> class Gain(Law):
    ...     inputs, outputs = (Signal("y"), Signal("r")), (Signal("u"),)
    ...     def define(self, b):
    ...         b.output("u", 4.0 * (b.inp.r - b.inp.y))
    >>> def unit_step(law):
    ...     N = int(round(2.0 / law.Ts))
    ...     return ClosedLoop(law, Lag(), N, {"r": np.ones(N)})
    >>> scene = Scenario("step", "unit step, 2 s", laws=["gain"], make=unit_step)
    >>> scene.make(Gain(Ts=0.01)).N
    200

    A key names files and ``CASE:SCENE`` on the command line, so it is checked:

    >>> Scenario("unit step", "unit step", laws=["gain"], make=unit_step)
    Traceback (most recent call last):
    ...
    smcgen.core.params.SmcgenError: Scenario key = 'unit step' violates key letters, digits, '_', '.', '+', '-' (it names files and CASE:SCENE on the command line); use 'unit_step'
    """

    key: str
    title: str
    laws: list[str]  # LawEntry keys
    make: Callable[[Law], ClosedLoop]  # builds the closed loop for one law
    law_options: dict = field(default_factory=dict)  # per-law structural options for this scene {key: {...}}
    law_params: dict = field(default_factory=dict)  # per-law parameter overrides {key: {...}}
    verify: bool = True  # part of `smcgen verify`

    def __post_init__(self) -> None:
        key = self.key
        if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z0-9_.+-]+", key):
            raise SmcgenError(f"Scenario key = {key!r} violates key letters, digits, '_', '.', '+', '-' (it names files and "
                              f"CASE:SCENE on the command line); use {c_identifier(str(key)) if key else 'scene'!r}")
        if not isinstance(self.title, str):
            raise SmcgenError(f"Scenario {key}: title = {self.title!r} violates title a string")
        laws = self.laws
        if isinstance(laws, str) or not isinstance(laws, (list, tuple)) or not all(isinstance(k, str) for k in laws):
            raise SmcgenError(f"Scenario {key}: laws = {laws!r} violates laws a list of law names")
        self.laws = list(laws)
        if not callable(self.make):
            raise SmcgenError(f"Scenario {key}: make = {self.make!r} violates make a function law -> ClosedLoop")
        for what in ("law_options", "law_params"):
            v = getattr(self, what)
            if not isinstance(v, dict) or not all(isinstance(x, dict) for x in v.values()):
                raise SmcgenError(f"Scenario {key}: {what} = {v!r} violates {what} = {{law name: {{name: value}}}}")
        if not isinstance(self.verify, bool):
            raise SmcgenError(f"Scenario {key}: verify = {self.verify!r} violates verify True or False")

    def closed_loop(self, case: "CaseStudy", law_key: str) -> ClosedLoop:
        law = case.law(law_key, **self.law_options.get(law_key, {}))
        cl = self.make(law)
        if law_key in self.law_params:
            cl = cl.replace(law_params=self.law_params[law_key])
        return cl


@functools.lru_cache(maxsize=64)
def _read_json(path: str, mtime_ns: int):
    """A JSON file's contents, read once per modification time (the scenes are listed often)."""
    return json.loads(Path(path).read_text())


@dataclass(frozen=True)
class TuningSetup:
    """How a case study's comparison is tuned: every law alike (``smcgen tune --comparison CASE``).

    Attributes
    ----------
    laws : tuple of str
        The laws of the comparison (LawEntry keys); each is tuned with the same tuner, cost, budget
        and limits.
    scenes : tuple of str
        Scene keys of the case the cost is measured on (the mean over them).
    cost : str
        The metric (a name of ``smcgen.tune.METRICS``), applied to every tracking error of the law.
    budget : int
        Closed-loop evaluations (admissible parameter sets) per law.
    seed : int
        Seed of the optimiser.
    horizon : float or None
        Tune on the first ``horizon`` seconds of each scene (None: the whole scene); the tables
        evaluate the tuned gains on the whole scenes.
    peak : tuple of (str, float)
        Hard limits on the peak ``|u|`` of control outputs, ``((name, limit), ...)``.
    evaluate : tuple of str
        Scene keys whose copies ``<key>_tuned`` run the committed tuned gains (:meth:`CaseStudy.tuned_copies`).
    note : str
        Why these choices (shown under the tables).
    """

    laws: tuple[str, ...]
    scenes: tuple[str, ...]
    cost: str
    budget: int
    seed: int = 0
    horizon: float | None = None
    peak: tuple[tuple[str, float], ...] = ()
    evaluate: tuple[str, ...] = ()
    note: str = ""


class CaseStudy:
    """A paper's (or a user's) plants, laws, scenes, result tables and plots.

    Attributes
    ----------
    key : str
        The case's name in commands (``CASE:SCENE``) and in ``generated/<key>/``.
    title, paper : str
        Shown in listings and reports.
    order : int
        Listing order of the registered case studies (lower first, then by key).
    tuning_cost : str
        Default metric of ``smcgen tune`` on this case's scenes (the metric its paper reports).
    tuned_dir : Path or None
        Folder of the committed tuning results ``<law key>.json`` (:meth:`tuned_parameters`).
    benchmark : CaseBenchmark or None
        The paper's figures and the performance goals ``smcgen bench`` sets the case's laws against
        (:mod:`smcgen.core.benchmark`; None: none).
    """

    key: str = ""
    title: str = ""
    paper: str = ""
    order: int = 100
    tuning_cost: str = "mae"
    tuned_dir: Path | None = None
    benchmark: CaseBenchmark | None = None

    # --- to be written by a case study --------------------------------------------------------
    def plants(self) -> list[Plant]:
        raise NotImplementedError

    def law_entries(self) -> list[LawEntry]:
        raise NotImplementedError

    def scenarios(self) -> list[Scenario]:
        raise NotImplementedError

    def tables(self, runs: dict[tuple[str, str], SimResult]) -> list[Table]:
        """Result tables (beside the paper's numbers) from the runs of every scenario."""
        return []

    def plots(self, runs: dict[tuple[str, str], SimResult], out_dir: Path) -> list[Path]:
        return []

    def extra(self, out_dir: Path, quick: bool = False) -> tuple[list[Table], list[Path]]:
        """Case-specific studies that are not closed loops of one law (e.g. reaching-law simulations)."""
        return [], []

    def analyses(self) -> list[Callable[[], object]]:
        """Independent symbolic analyses the case's tables or extra studies need (each a callable whose
        result is cached on disk, e.g. a decoupling analysis of one plant); ``smcgen run`` runs them
        first, in parallel worker processes, so the studies that use them find them computed."""
        return []

    def conditions(self, law_key: str, values: dict) -> list[CheckResult]:
        return self.law(law_key).conditions(values)

    def tuning_setup(self) -> TuningSetup | None:
        """The comparison's tuning setup (None: the case declares none)."""
        return None

    def source_files(self) -> list[Path]:
        """The files the case's tables, plots and extra studies are computed from, beside its laws and the
        pipeline's code (part of the content key of those results in ``smcgen run``): the package folder
        of the module that defines the case (its code, committed results and tuned gains), or that
        module's file alone when it is not in a package."""
        mod = sys.modules.get(type(self).__module__)
        path = getattr(mod, "__file__", None)
        if not path:
            return []
        path = Path(path).resolve()
        if getattr(mod, "__package__", None) and (path.parent / "__init__.py").is_file():
            return [path.parent]
        return [path]

    # --- committed tuning results -------------------------------------------------------------
    def tuned_document(self, law_key: str) -> dict | None:
        """The committed tuning result of ``law_key`` (``tuned_dir/<law_key>.json``), or None."""
        if self.tuned_dir is None:
            return None
        path = Path(self.tuned_dir) / f"{law_key}.json"
        if not path.is_file():
            return None
        doc = _read_json(str(path), path.stat().st_mtime_ns)
        if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), dict):
            raise SmcgenError(f"{self.key}: tuning result {path.name} has no 'parameters' object")
        return doc

    def tuned_parameters(self, law_key: str) -> dict | None:
        """The committed tuned parameter values of ``law_key``, checked against its conditions, or None."""
        doc = self.tuned_document(law_key)
        if doc is None:
            return None
        law = self.law(law_key)
        return law.params.resolve(f"{law.title} (tuned {law_key}.json)", doc["parameters"])

    def tuned_copies(self, scenes: list[Scenario]) -> list[Scenario]:
        """Copies ``<key>_tuned`` of the scenes named by ``tuning_setup().evaluate``, running every
        comparison law that has a committed result with its tuned values.

        They are not verified again (``verify=False``): each law's C is verified on the original
        scene; the copy differs only in parameter values.
        """
        setup = self.tuning_setup()
        if setup is None:
            return []
        tuned = {k: v for k in setup.laws if (v := self.tuned_parameters(k)) is not None}
        out = []
        for sc in scenes:
            if sc.key not in setup.evaluate:
                continue
            laws = [k for k in sc.laws if k in tuned]
            if laws:
                out.append(replace(sc, key=sc.key + "_tuned", title=sc.title + " (tuned gains)", laws=laws,
                                   law_params={k: tuned[k] for k in laws}, verify=False))
        return out
    def design_plant(self, law: Law) -> Plant | None:
        """The plant model a law's analysis reasons about: the law's own (``law.plant``), else the first
        plant of the case study whose outputs are all measured inputs of the law."""
        if getattr(law, "plant", None) is not None:
            return law.plant
        names = {s.name for s in law.inputs}
        for p in self.plants():
            outs = {s.name for s in p.outputs}
            if outs and outs <= names:
                return p
        return None

    def with_plant(self, law: Law) -> Law:
        """``law`` with :attr:`~smcgen.core.law.Law.plant` set to :meth:`design_plant` (when it has none)."""
        if getattr(law, "plant", None) is None:
            law.plant = self.design_plant(law)
        return law

    # --- lookup -------------------------------------------------------------------------------
    def entry(self, key: str) -> LawEntry:
        for e in self.law_entries():
            if e.key == key:
                return e
        raise SmcgenError(f"{self.key}: unknown law {key!r}{did_you_mean(key, [e.key for e in self.law_entries()])}")

    def law(self, key: str, **options) -> Law:
        """The law ``key`` with the case's settings (and ``options``), its analysis plant attached."""
        return self.with_plant(self.entry(key).factory(**options))

    def scenario(self, key: str) -> Scenario:
        for s in self.scenarios():
            if s.key == key:
                return s
        raise SmcgenError(f"{self.key}: unknown scenario {key!r}{did_you_mean(key, [s.key for s in self.scenarios()])}")
